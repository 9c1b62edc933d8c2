"""Multibeam ranging sonar (paper 002, section II.B) built from MuJoCo site rangefinders.

Beam geometry, in the mounting site's frame (x forward, y port, z up; the vehicle's FLU at the bow):

* beam ``(row, col)`` has azimuth ``az[col]`` (positive towards port) and elevation ``el[row]`` (positive up),
  both uniform in angle: ``az = linspace(+fov_h/2, -fov_h/2, n_h)``, ``el = linspace(+fov_v/2, -fov_v/2, n_v)``,
  so the range image reads like a picture seen from behind the vehicle (row 0 up, column 0 port);
* its direction is ``(cos el cos az, cos el sin az, sin el)``;
* it is the +z axis of site ``<name>_beam_RR_CC``, read by the rangefinder of the same name (``cutoff`` = range).

Beam cone (``cone_rays > 1``): paper 002's beams open 10 deg, but one ray per beam leaves gaps (beams 10 deg apart
are 7 m apart at 40 m: a 2 m sphere passes between them). Each beam then also casts ``cone_rays - 1`` rays on a ring
``beam_opening / 2`` off its axis (sites and rangefinders ``<name>_beam_RR_CC_K``, K = 1..), evenly spaced around
it starting in the beam's vertical plane; the beam reads the nearest echo among its rays.

The echo model (range noise, detection against incidence and range, clutter, quantisation) is
:mod:`auv_mujoco.sensors.echo`; its presets (``"ideal"``, ``"typical"``, ``"harsh"``) are ``Multibeam.of(name)``.

The description is also stored in the model (custom numerics ``<name>_beams``, ``<name>_fov``, ``<name>_range``,
``<name>_noise``, ``<name>_cone`` and ``<name>_echo`` (these two only when not the default) and text ``<name>_mount``),
so any MuJoCo
tool sees the sensor and :class:`MultibeamReader` rebuilds it from a compiled model alone. Names follow
:mod:`auv_mujoco.sensors.naming` (no '/': PyMJCF loads them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from auv_mujoco.hydro.model.params import ParameterError, text
from auv_mujoco.sensors import beam_geometry as geometry
from auv_mujoco.sensors import clearance, echo
from auv_mujoco.sensors.beam_geometry import beam_angles, beam_directions
from auv_mujoco.sensors.limits import check_rays, finite, positive_int
from auv_mujoco.sensors.naming import check_name, check_not_renamed, element_name

#: Site group of the beam sites: hidden in the viewer by default (groups 0-2 are shown), 225 sites would clutter it.
BEAM_SITE_GROUP = 5
#: Beam opening angle (deg, full cone), paper 002 section II.B: "15*15 ranging sonars with an opening angle of 10 deg".
BEAM_OPENING = 10.0


@dataclass(frozen=True)
class Multibeam:
    """A forward-looking multibeam ranging sonar. Defaults: paper 002 (15 x 15 beams, +-70 deg, 40 m, bow).

    n_horizontal, n_vertical: beams across (azimuth) and up-down (elevation), positive integers; with
        ``cone_rays``, at most :data:`~auv_mujoco.sensors.limits.MAX_RAYS` rays in all.
    fov_horizontal, fov_vertical: full fields of view (deg), in (0, 180): every beam points ahead of the mount.
    max_range: sonar range (m); a miss or a hit beyond it reads ``max_range``.
    site: mounting site (its +x is the sonar axis, +y port, +z up); ``None`` creates ``<name>_mount`` on the
        hull axis at the bow of ``body`` (the forward-most point of that body's geoms).
    body: the body carrying the default mount (ignored when ``site`` is given).
    range_noise: standard deviation of the Gaussian range noise as a fraction of the range (dimensionless, >= 0).
    dropout: probability that a beam returns no echo and reads ``max_range`` (in [0, 1]).
    range_sigma (m), incidence_exponent, attenuation (1/m), clutter_rate (false echoes per scan), range_resolution
        (m), multipath (probability), multipath_plane (m, world z): the echo model's further terms
        (:mod:`auv_mujoco.sensors.echo`), all 0 (off) by default.
    name: prefix of every element the sonar adds to the model (``<name>_<suffix>``; no '/').
    cone_rays: rays per beam (positive integer): 1 = the beam axis alone (as released); n >= 4 adds a ring of
        n - 1 rays around the axis and the beam reads the nearest echo (2 and 3 give no ring around the axis).
    beam_opening: full opening angle of each beam (deg, in (0, 90)); the ring lies at half of it from the axis.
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
    cone_rays: int = 1
    beam_opening: float = BEAM_OPENING
    range_sigma: float = 0.0
    incidence_exponent: float = 0.0
    attenuation: float = 0.0
    clutter_rate: float = 0.0
    range_resolution: float = 0.0
    multipath: float = 0.0
    multipath_plane: float = 0.0

    def __post_init__(self):
        positive_int("n_horizontal", self.n_horizontal)
        positive_int("n_vertical", self.n_vertical)
        finite("fov_horizontal (deg)", self.fov_horizontal, 0.0, 180.0, low_open=True, high_open=True)
        finite("fov_vertical (deg)", self.fov_vertical, 0.0, 180.0, low_open=True, high_open=True)
        finite("max_range (m)", self.max_range, 0.0, math.inf, low_open=True, high_open=True)
        finite("range_noise (fraction of range)", self.range_noise, 0.0, math.inf, high_open=True)
        finite("dropout (probability)", self.dropout, 0.0, 1.0)
        check_name(self.name)
        if positive_int("cone_rays (rays per beam)", self.cone_rays) in (2, 3):
            raise ValueError(f"cone_rays (rays per beam) must be 1 (the axis alone) or at least 4 (a ring of 3 or "
                             f"more around the axis), got {self.cone_rays!r}")
        finite("beam_opening (deg)", self.beam_opening, 0.0, 90.0, low_open=True, high_open=True)
        check_rays(self.n_vertical, self.n_horizontal, self.cone_rays)
        echo.check(self)

    @classmethod
    def of(cls, value) -> Multibeam:
        """``value`` as a Multibeam: one already, ``None`` (the defaults), a preset's name (``"typical"``,
        :data:`echo.PRESETS`) or a mapping of its fields (a JSON or YAML ``task_kwargs``: ``{"cone_rays": 7}``), which
        may name a ``"preset"`` that its other fields then change. ValueError naming an unknown field or preset."""
        if value is None or isinstance(value, cls):
            return value or cls()
        if isinstance(value, str):
            value = {"preset": value}
        if not isinstance(value, dict):
            raise ValueError(f"sonar must be a Multibeam, a preset's name or a mapping of its fields, got "
                             f"{type(value).__name__}")
        value = dict(value)
        valid = [f.name for f in fields(cls)]
        if set(value) - set(valid) - {"preset"}:
            raise ValueError(f"unknown sonar field(s) {sorted(set(value) - set(valid) - {'preset'})}; valid: preset, "
                             f"{', '.join(valid)}")
        return cls(**{**(echo.preset(value.pop("preset")) if "preset" in value else {}), **value})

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

    def beam_name(self, row: int, col: int, ray: int = 0) -> str:
        """Name of the site and rangefinder of ray ``ray`` (0 = the axis) of beam ``(row, col)``, e.g.
        ``sonar_beam_07_07`` (the axis) and ``sonar_beam_07_07_3`` (ring ray 3)."""
        return element_name(self.name, f"beam_{row:02d}_{col:02d}" + (f"_{ray}" if ray else ""))

    @property
    def has_default_cone(self) -> bool:
        """True for the released single ray with the default opening: nothing about the cone is stored then."""
        return self.cone_rays == 1 and self.beam_opening == BEAM_OPENING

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
        cone_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, element_name(name, "cone"))
        cone = model.numeric(cone_id).data if cone_id >= 0 else (1, BEAM_OPENING)  # absent: single ray, as released
        return cls(int(nh), int(nv), float(fh), float(fv), float(rng), mount, body, float(noise), float(dropout), name,
                   int(cone[0]), float(cone[1]), *echo.stored(model, element_name(name, "echo")))


def _site_names(spec: mujoco.MjSpec) -> list[str]:
    return sorted(s.name for s in spec.sites if s.name)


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
        pos, quat = np.array([geometry.bow(compiled, body_id), 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0])
    body = spec.body(compiled.body(body_id).name)
    if sonar.site is None:
        body.add_site(name=sonar.mount_name, pos=pos, quat=quat, size=[0.02, 0, 0], group=BEAM_SITE_GROUP)
    dirs = sonar.directions()
    dataspec = [sum(1 << int(getattr(mujoco.mjtRayDataField, f"mjRAYDATA_{f}")) for f in echo.ray_fields(sonar)), 0, 0]
    offsets = geometry.cone_offsets(sonar.cone_rays, sonar.beam_opening)
    R_beam = np.zeros(9)
    for r in range(sonar.n_vertical):
        for c in range(sonar.n_horizontal):
            q_beam = geometry.beam_frame_quat(dirs[r, c])
            mujoco.mju_quat2Mat(R_beam, q_beam)
            for k, offset in enumerate(offsets):
                # The axis keeps the single-ray frame exactly (k = 0): the released sonar is unchanged.
                ring = q_beam if k == 0 else geometry.beam_frame_quat(R_beam.reshape(3, 3) @ offset)
                q = geometry.mount_quat(quat, ring)
                name = sonar.beam_name(r, c, k)
                body.add_site(name=name, pos=pos, quat=q, size=[0.005, 0, 0], group=BEAM_SITE_GROUP)
                spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                                objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name, cutoff=sonar.max_range,
                                intprm=dataspec)
    spec.add_numeric(name=element_name(sonar.name, "beams"), data=[sonar.n_horizontal, sonar.n_vertical])
    spec.add_numeric(name=element_name(sonar.name, "fov"), data=[sonar.fov_horizontal, sonar.fov_vertical])
    spec.add_numeric(name=element_name(sonar.name, "range"), data=[sonar.max_range])
    spec.add_numeric(name=element_name(sonar.name, "noise"), data=[sonar.range_noise, sonar.dropout])
    if not sonar.has_default_cone:  # written only when set, so the released single-ray model stays as it was
        spec.add_numeric(name=element_name(sonar.name, "cone"), data=[sonar.cone_rays, sonar.beam_opening])
    if echo.is_set(sonar):
        spec.add_numeric(name=element_name(sonar.name, "echo"), data=echo.values(sonar))
    spec.add_text(name=element_name(sonar.name, "mount"), data=sonar.mount_name)
    return spec


class MultibeamReader:
    """Reads the sonar ``name`` of a compiled model. Addresses are resolved once, here.

    ``data`` (optional) gives the configuration at which the beams are checked against the vehicle's own geoms
    (default: keyframe 0, else ``qpos0``); a ray that could hit one raises ``ValueError``. ``sensor_adr`` and
    ``site_ids`` are the beam axes ``(n_beams,)``; ``ray_adr`` every ray ``(n_beams, cone_rays)``, axis first.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None, name: str = "sonar"):
        self.model = model
        self.sonar = Multibeam.from_model(model, name)
        nv, nh = self.sonar.shape
        k = self.sonar.cone_rays
        names = [self.sonar.beam_name(r, c, i) for r in range(nv) for c in range(nh) for i in range(k)]
        self.ray_adr = np.array([model.sensor(n).adr[0] for n in names]).reshape(nv * nh, k)
        ray_sites = np.array([model.site(n).id for n in names])
        self.sensor_adr, self.site_ids = self.ray_adr[:, 0].copy(), ray_sites.reshape(nv * nh, k)[:, 0].copy()
        if model.sensor_dim[model.sensor(names[0]).id] != echo.ray_offsets(self.sonar)["dim"]:
            raise ValueError(f"sonar '{name}': its rangefinders report other fields than its echo model reads "
                             f"({', '.join(echo.ray_fields(self.sonar))}): rebuild the model")
        self._vector_index = echo.vector_index(self.sonar, self.ray_adr, np)
        if data is None:
            data = clearance.reference_data(model)
        clearance.check(model, data, ray_sites, np.full(len(names), self.sonar.max_range), names)

    @property
    def shape(self) -> tuple[int, int]:
        return self.sonar.shape

    @property
    def max_range(self) -> float:
        return self.sonar.max_range

    def ranges(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> np.ndarray:
        """Range image ``(n_vertical, n_horizontal)`` in metres from ``data.sensordata``; misses read ``max_range``.

        The sensors must have been computed for this state (see :mod:`auv_mujoco.sensors.schedule`). With noise in
        the description (:mod:`auv_mujoco.sensors.echo`), ``rng`` is required and is the only source of randomness.
        """
        s = self.sonar
        if not echo.is_noisy(s):
            return self.echo_ranges(data)
        d = echo.draw(s, rng, self.shape)
        return echo.apply(s, self.echoes(data.sensordata[None]), echo.stack([d]))[0]

    def echoes(self, sensordata: np.ndarray) -> echo.Echoes:
        """:func:`echo.read` of worlds' ``sensordata`` (N, nsensordata): each (N, n_vertical, n_horizontal), every
        beam's nearest echo among its rays (misses at ``max_range``), its incidence cosine and its multipath ghost
        (None where the description needs none)."""
        return echo.read(self.sonar, sensordata, self.ray_adr, self.shape, np, self._vector_index)

    def echo_ranges(self, data: mujoco.MjData) -> np.ndarray:
        """Noise-free range image ``(n_vertical, n_horizontal)`` (m): each beam's nearest echo among its rays."""
        return self.echoes(data.sensordata[None]).ranges[0]

    def rays(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World origins and unit directions of the beam axes, each ``(n_vertical * n_horizontal, 3)``, row-major."""
        return data.site_xpos[self.site_ids].copy(), data.site_xmat[self.site_ids].reshape(-1, 3, 3)[:, :, 2].copy()
