"""Multibeam ranging sonar (paper 002, section II.B) built from MuJoCo site rangefinders.

Beam geometry, in the mounting site's frame (x forward, y port, z up; the vehicle's FLU at the bow):

* beam ``(row, col)`` has azimuth ``az[col]`` (positive towards port) and elevation ``el[row]`` (positive up),
  both uniform in angle: ``az = linspace(+fov_h/2, -fov_h/2, n_h)``, ``el = linspace(+fov_v/2, -fov_v/2, n_v)``,
  so the range image reads like a picture seen from behind the vehicle (row 0 up, column 0 port);
* its direction is ``(cos el cos az, cos el sin az, sin el)``;
* it is the +z axis of site ``<name>_beam_RR_CC``, read by the rangefinder of the same name (``cutoff`` = range).

The description is also stored in the model (custom numerics ``<name>_beams``, ``<name>_fov``, ``<name>_range``,
``<name>_noise`` and text ``<name>_mount``), so any MuJoCo tool sees the sensor and :class:`MultibeamReader`
rebuilds it from a compiled model alone. Names follow :mod:`auv_mujoco.sensors.naming` (no '/': PyMJCF loads them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from auv_mujoco.hydro.params import ParameterError, text
from auv_mujoco.sensors import clearance
from auv_mujoco.sensors.naming import check_name, check_not_renamed, element_name
from auv_mujoco.sensors.processing import add_range_noise

#: Site group of the beam sites: hidden in the viewer by default (groups 0-2 are shown), 225 sites would clutter it.
BEAM_SITE_GROUP = 5


def _positive_int(label: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
        raise ValueError(f"{label} must be a positive integer, got {value!r}")
    return int(value)


def _finite(label: str, value, low: float, high: float, low_open=False, high_open=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{label} must be a number, got {value!r}") from None
    bad_low = v <= low if low_open else v < low
    bad_high = v >= high if high_open else v > high
    if not math.isfinite(v) or bad_low or bad_high:
        lo, hi = ("(" if low_open else "["), (")" if high_open else "]")
        raise ValueError(f"{label} must lie in {lo}{low:g}, {high:g}{hi}, got {value!r}")
    return v


def beam_angles(n: int, fov_deg: float) -> np.ndarray:
    """Beam angles (deg), uniform over ``[+fov/2, -fov/2]``; a single beam looks straight ahead."""
    if n == 1:
        return np.zeros(1)
    return np.linspace(fov_deg / 2, -fov_deg / 2, n)


def beam_directions(azimuths_deg, elevations_deg) -> np.ndarray:
    """Unit directions ``(n_v, n_h, 3)``, mount frame (x forward, y port, z up), of an azimuth x elevation grid."""
    az = np.radians(np.asarray(azimuths_deg, float))[None, :]
    el = np.radians(np.asarray(elevations_deg, float))[:, None]
    return np.stack(np.broadcast_arrays(np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)), axis=-1)


def _beam_frame_quat(direction) -> np.ndarray:
    """Quaternion of a frame whose +z is ``direction`` and whose y stays horizontal (unit, w first)."""
    z = np.asarray(direction, float)
    y = np.array([-z[1], z[0], 0.0])
    n = np.linalg.norm(y)
    y = y / n if n > 1e-12 else np.array([0.0, 1.0, 0.0])  # straight up/down: any horizontal y works
    x = np.cross(y, z)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).ravel())
    return q


@dataclass(frozen=True)
class Multibeam:
    """A forward-looking multibeam ranging sonar. Defaults: paper 002 (15 x 15 beams, +-70 deg, 40 m, bow).

    n_horizontal, n_vertical: beams across (azimuth) and up-down (elevation), positive integers.
    fov_horizontal, fov_vertical: full fields of view (deg), in (0, 180): every beam points ahead of the mount.
    max_range: sonar range (m); a miss or a hit beyond it reads ``max_range``.
    site: mounting site (its +x is the sonar axis, +y port, +z up); ``None`` creates ``<name>_mount`` on the
        hull axis at the bow of ``body`` (the forward-most point of that body's geoms).
    body: the body carrying the default mount (ignored when ``site`` is given).
    range_noise: standard deviation of the Gaussian range noise as a fraction of the range (dimensionless, >= 0).
    dropout: probability that a beam returns no echo and reads ``max_range`` (in [0, 1]).
    name: prefix of every element the sonar adds to the model (``<name>_<suffix>``; no '/').
    """

    n_horizontal: int = 15
    n_vertical: int = 15
    fov_horizontal: float = 140.0
    fov_vertical: float = 140.0
    max_range: float = 40.0
    site: str | None = None
    body: str = "hull"
    range_noise: float = 0.0
    dropout: float = 0.0
    name: str = "sonar"

    def __post_init__(self):
        _positive_int("n_horizontal", self.n_horizontal)
        _positive_int("n_vertical", self.n_vertical)
        _finite("fov_horizontal (deg)", self.fov_horizontal, 0.0, 180.0, low_open=True, high_open=True)
        _finite("fov_vertical (deg)", self.fov_vertical, 0.0, 180.0, low_open=True, high_open=True)
        _finite("max_range (m)", self.max_range, 0.0, math.inf, low_open=True, high_open=True)
        _finite("range_noise (fraction of range)", self.range_noise, 0.0, math.inf, high_open=True)
        _finite("dropout (probability)", self.dropout, 0.0, 1.0)
        check_name(self.name)

    # -- geometry ----------------------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """Range-image shape ``(n_vertical, n_horizontal)``."""
        return (self.n_vertical, self.n_horizontal)

    @property
    def azimuths(self) -> np.ndarray:
        """Azimuth of each column (deg, + towards port), column 0 first."""
        return beam_angles(self.n_horizontal, self.fov_horizontal)

    @property
    def elevations(self) -> np.ndarray:
        """Elevation of each row (deg, + up), row 0 first."""
        return beam_angles(self.n_vertical, self.fov_vertical)

    def directions(self) -> np.ndarray:
        """Unit beam directions ``(n_v, n_h, 3)`` in the mount frame."""
        return beam_directions(self.azimuths, self.elevations)

    def beam_name(self, row: int, col: int) -> str:
        """Name of the site and rangefinder of beam ``(row, col)``, e.g. ``sonar_beam_07_07``."""
        return element_name(self.name, f"beam_{row:02d}_{col:02d}")

    @property
    def mount_name(self) -> str:
        return self.site if self.site is not None else element_name(self.name, "mount")

    # -- from a compiled model ---------------------------------------------------------------------------------
    @classmethod
    def from_model(cls, model: mujoco.MjModel, name: str = "sonar") -> Multibeam:
        """The description that :func:`add_multibeam` stored in ``model`` under ``name``; a model saved with the
        old ``<name>/beams`` names raises :class:`~auv_mujoco.hydro.ParameterError` naming the rename."""
        try:
            nh, nv = model.numeric(element_name(name, "beams")).data
            fh, fv = model.numeric(element_name(name, "fov")).data
            (rng,) = model.numeric(element_name(name, "range")).data
            noise, dropout = model.numeric(element_name(name, "noise")).data
            mount = text(model, element_name(name, "mount"))
        except (KeyError, ParameterError):
            check_not_renamed(model, mujoco.mjtObj.mjOBJ_NUMERIC, name, "beams", "multibeam sonar")
            raise ValueError(f"the model has no multibeam sonar named '{name}' (add one with add_multibeam)") from None
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, mount)
        if sid < 0:
            raise ValueError(f"sonar '{name}' is mounted on site '{mount}', which the model does not have")
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.site_bodyid[sid]))
        return cls(int(nh), int(nv), float(fh), float(fv), float(rng), mount, body, float(noise), float(dropout), name)


def _site_names(spec: mujoco.MjSpec) -> list[str]:
    return sorted(s.name for s in spec.sites if s.name)


def _bow(model: mujoco.MjModel, body_id: int) -> float:
    """Forward-most x (m, body frame) of the body's geoms, from their axis-aligned boxes in the geom frame."""
    xs = []
    for g in np.flatnonzero(model.geom_bodyid == body_id):
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        row = R.reshape(3, 3)[0]
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        xs.append(model.geom_pos[g, 0] + row @ centre + np.abs(row) @ half)
    if not xs:
        raise ValueError(f"body '{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id)}' has no geoms to find "
                         "its bow; give the sonar a mounting site")
    return float(max(xs))


def add_multibeam(spec: mujoco.MjSpec, sonar: Multibeam | None = None) -> mujoco.MjSpec:
    """Add the sonar's sites, rangefinders and stored description to ``spec`` (edited in place and returned).

    All beam sites sit at the mount site's position, on its body, so the rangefinders ignore that body's geoms
    (MuJoCo excludes the site's own body); :class:`MultibeamReader` checks that no other vehicle geom is in a path.
    """
    sonar = sonar or Multibeam()
    if spec.numeric(element_name(sonar.name, "beams")) is not None:
        raise ValueError(f"the model already has a sonar named '{sonar.name}'")
    compiled = spec.copy().compile()  # resolves the mount's pose whatever orientation form the MJCF used
    if sonar.site is not None:
        if spec.site(sonar.site) is None:
            raise ValueError(f"unknown mounting site '{sonar.site}'; sites: {', '.join(_site_names(spec))}")
        sid = compiled.site(sonar.site).id
        body_id = int(compiled.site_bodyid[sid])
        pos, quat = compiled.site_pos[sid].copy(), compiled.site_quat[sid].copy()
    else:
        if spec.body(sonar.body) is None:
            raise ValueError(f"unknown body '{sonar.body}' for the sonar mount; bodies: "
                             f"{', '.join(sorted(b.name for b in spec.bodies if b.name))}")
        body_id = compiled.body(sonar.body).id
        pos, quat = np.array([_bow(compiled, body_id), 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0])
    body = spec.body(compiled.body(body_id).name)
    if sonar.site is None:
        body.add_site(name=sonar.mount_name, pos=pos, quat=quat, size=[0.02, 0, 0], group=BEAM_SITE_GROUP)
    dirs = sonar.directions()
    dist_only = [1 << int(mujoco.mjtRayDataField.mjRAYDATA_DIST), 0, 0]  # rangefinder output: distance alone
    q = np.zeros(4)
    for r in range(sonar.n_vertical):
        for c in range(sonar.n_horizontal):
            mujoco.mju_mulQuat(q, quat, _beam_frame_quat(dirs[r, c]))
            name = sonar.beam_name(r, c)
            body.add_site(name=name, pos=pos, quat=q.copy(), size=[0.005, 0, 0], group=BEAM_SITE_GROUP)
            spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_RANGEFINDER, objtype=mujoco.mjtObj.mjOBJ_SITE,
                            objname=name, cutoff=sonar.max_range, intprm=dist_only)
    spec.add_numeric(name=element_name(sonar.name, "beams"), data=[sonar.n_horizontal, sonar.n_vertical])
    spec.add_numeric(name=element_name(sonar.name, "fov"), data=[sonar.fov_horizontal, sonar.fov_vertical])
    spec.add_numeric(name=element_name(sonar.name, "range"), data=[sonar.max_range])
    spec.add_numeric(name=element_name(sonar.name, "noise"), data=[sonar.range_noise, sonar.dropout])
    spec.add_text(name=element_name(sonar.name, "mount"), data=sonar.mount_name)
    return spec


class MultibeamReader:
    """Reads the sonar ``name`` of a compiled model. Addresses are resolved once, here.

    ``data`` (optional) gives the configuration at which the beams are checked against the vehicle's own geoms
    (default: keyframe 0, else ``qpos0``); a beam that could hit one raises ``ValueError``.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None, name: str = "sonar"):
        self.model = model
        self.sonar = Multibeam.from_model(model, name)
        nv, nh = self.sonar.shape
        names = [self.sonar.beam_name(r, c) for r in range(nv) for c in range(nh)]
        sensors = [model.sensor(n) for n in names]
        self.sensor_adr = np.array([s.adr[0] for s in sensors])
        self.site_ids = np.array([model.site(n).id for n in names])
        if data is None:
            data = clearance.reference_data(model)
        clearance.check(model, data, self.site_ids, np.full(len(names), self.sonar.max_range), names)

    @property
    def shape(self) -> tuple[int, int]:
        return self.sonar.shape

    @property
    def max_range(self) -> float:
        return self.sonar.max_range

    def ranges(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> np.ndarray:
        """Range image ``(n_vertical, n_horizontal)`` in metres from ``data.sensordata``; misses read ``max_range``.

        The sensors must have been computed for this state (see :mod:`auv_mujoco.sensors.schedule`). With noise in
        the description, ``rng`` is required and is the only source of randomness.
        """
        raw = data.sensordata[self.sensor_adr]
        r = np.where(raw < 0.0, self.sonar.max_range, np.minimum(raw, self.sonar.max_range)).reshape(self.shape)
        if self.sonar.range_noise > 0.0 or self.sonar.dropout > 0.0:
            if not isinstance(rng, np.random.Generator):
                raise ValueError(f"sonar '{self.sonar.name}' has noise; pass a numpy.random.Generator, got {rng!r}")
            r = add_range_noise(r, self.sonar.max_range, self.sonar.range_noise, self.sonar.dropout, rng)
        return r

    def rays(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World origins and unit directions of the beams, each ``(n_vertical * n_horizontal, 3)``, row-major."""
        return data.site_xpos[self.site_ids].copy(), data.site_xmat[self.site_ids].reshape(-1, 3, 3)[:, :, 2].copy()
