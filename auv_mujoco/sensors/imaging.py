"""Forward-looking imaging sonar: a fan of beams across bearing, each with an elevation spread, rendered as an
intensity image over range bins x bearings, as a real FLS (Oculus, BlueView, Gemini) shows it.

Geometry, in the mounting site's frame (x forward, y port, z up), as the multibeam's: beam ``b`` has bearing
``linspace(+fov/2, -fov/2, n_beams)[b]`` (column 0 is port); its ``rays_per_beam`` rays sample the elevation
spread ``linspace(+spread/2, -spread/2, rays_per_beam)``; the whole fan is then pitched down by ``tilt`` about
the mount's y axis, as an FLS is mounted to look at the seabed ahead. Every ray is cast from the mount in one
``mj_multiRay`` call, which gives the distance, the geom and the surface normal of its hit. A hit at range ``r`` adds
``reflectivity(geom) cos(theta) exp(-attenuation r) / rays_per_beam`` to range bin ``floor(r / bin)`` of its beam
(``theta`` the incidence angle, ``bin = max_range / n_bins``): the OceanSim intensity model, accumulated as a beam
integrates its elevation spread. With a generator, speckle then multiplies every cell by a unit-mean Rayleigh
draw (scale ``speckle``), a Gaussian gain ``1 + multiplicative_sigma xi`` follows, and an additive Rayleigh floor of
scale ``additive_sigma`` (HoloOcean's MultSigma and AddSigma); results are clipped at 0.

Reflectivity is per geom, from the model: the numeric ``<name>_reflectivity`` holds ``[geom id, value]`` pairs (1 for a
geom it does not name). The description is stored as the numerics ``<name>_fan`` and ``<name>_noise`` and the text
``<name>_mount``, so :class:`ImagingSonarReader` rebuilds it from a compiled model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from auv_mujoco.hydro.model.params import text
from auv_mujoco.sensors.beam_geometry import beam_angles, beam_directions, bow
from auv_mujoco.sensors.limits import MAX_RAYS, finite, positive_int
from auv_mujoco.sensors.naming import check_name, element_name


@dataclass(frozen=True)
class ImagingSonar:
    """An imaging sonar. Defaults: 256 beams over 130 deg, a 20 deg elevation spread of 16 rays, tilted 10 deg down,
    40 m in 200 bins.

    fov_horizontal, elevation_spread (deg, in (0, 180)); tilt (deg down, in [-90, 90]); max_range (m, > 0);
    n_beams, rays_per_beam, n_bins:
    positive integers (``n_beams * rays_per_beam`` at most :data:`~auv_mujoco.sensors.limits.MAX_RAYS`);
    attenuation (1/m, >= 0); speckle, multiplicative_sigma, additive_sigma (>= 0; 0: off); reflectivity: ``{geom
    name: value >= 0}`` (others 1); body: the body whose bow carries the mount; name: prefix of its elements.
    """

    n_beams: int = 256
    fov_horizontal: float = 130.0
    rays_per_beam: int = 16
    elevation_spread: float = 20.0
    max_range: float = 40.0
    n_bins: int = 200
    attenuation: float = 0.05
    tilt: float = 10.0
    speckle: float = 0.0
    multiplicative_sigma: float = 0.0
    additive_sigma: float = 0.0
    reflectivity: tuple = ()
    body: str = "hull"
    name: str = "fls"

    def __post_init__(self):
        positive_int("n_beams", self.n_beams)
        positive_int("rays_per_beam", self.rays_per_beam)
        positive_int("n_bins", self.n_bins)
        if self.n_beams * self.rays_per_beam > MAX_RAYS:
            raise ValueError(f"an imaging sonar casts at most {MAX_RAYS} rays, got {self.n_beams} x "
                             f"{self.rays_per_beam}")
        finite("fov_horizontal (deg)", self.fov_horizontal, 0.0, 180.0, low_open=True, high_open=True)
        finite("elevation_spread (deg)", self.elevation_spread, 0.0, 180.0, low_open=True, high_open=True)
        finite("max_range (m)", self.max_range, 0.0, math.inf, low_open=True, high_open=True)
        finite("tilt (deg down)", self.tilt, -90.0, 90.0)
        for label in ("attenuation", "speckle", "multiplicative_sigma", "additive_sigma"):
            finite(label, getattr(self, label), 0.0, math.inf, high_open=True)
        object.__setattr__(self, "reflectivity", tuple(sorted(dict(self.reflectivity).items())))
        for geom, value in self.reflectivity:
            finite(f"reflectivity of geom '{geom}'", value, 0.0, math.inf, high_open=True)
        check_name(self.name)

    @property
    def bin_size(self) -> float:
        """Range bin (m)."""
        return self.max_range / self.n_bins

    @property
    def bearings(self) -> np.ndarray:
        """Bearing of each beam (deg, + towards port), beam 0 first."""
        return beam_angles(self.n_beams, self.fov_horizontal)

    def directions(self) -> np.ndarray:
        """Unit ray directions ``(rays_per_beam, n_beams, 3)`` in the mount frame."""
        t = math.radians(self.tilt)
        pitch = np.array([[math.cos(t), 0.0, math.sin(t)], [0.0, 1.0, 0.0], [-math.sin(t), 0.0, math.cos(t)]])
        return beam_directions(self.bearings, beam_angles(self.rays_per_beam, self.elevation_spread)) @ pitch.T

    @property
    def noisy(self) -> bool:
        return self.speckle > 0.0 or self.multiplicative_sigma > 0.0 or self.additive_sigma > 0.0


def add_imaging_sonar(spec: mujoco.MjSpec, sonar: ImagingSonar | None = None) -> mujoco.MjSpec:
    """The sonar's mount site at the bow of ``sonar.body`` and its stored description, into ``spec`` (returned)."""
    sonar = sonar or ImagingSonar()
    if spec.numeric(element_name(sonar.name, "fan")) is not None:
        raise ValueError(f"the model already has an imaging sonar named '{sonar.name}'")
    if spec.body(sonar.body) is None:
        raise ValueError(f"unknown body '{sonar.body}' for the imaging sonar's mount")
    compiled = spec.copy().compile()
    geoms = {compiled.geom(i).name: i for i in range(compiled.ngeom) if compiled.geom(i).name}
    unknown = [g for g, _ in sonar.reflectivity if g not in geoms]
    if unknown:
        raise ValueError(f"reflectivity names geoms the model does not have: {unknown}")
    mount = element_name(sonar.name, "mount")
    spec.body(sonar.body).add_site(name=mount, pos=[bow(compiled, compiled.body(sonar.body).id), 0.0, 0.0],
                                   size=[0.02, 0, 0], group=5)
    spec.add_numeric(name=element_name(sonar.name, "fan"), data=[
        sonar.n_beams, sonar.fov_horizontal, sonar.rays_per_beam, sonar.elevation_spread, sonar.max_range,
        sonar.n_bins, sonar.attenuation, sonar.tilt])
    spec.add_numeric(name=element_name(sonar.name, "noise"),
                     data=[sonar.speckle, sonar.multiplicative_sigma, sonar.additive_sigma])
    if sonar.reflectivity:
        spec.add_numeric(name=element_name(sonar.name, "reflectivity"),
                         data=[x for g, v in sonar.reflectivity for x in (geoms[g], v)])
    spec.add_text(name=element_name(sonar.name, "mount"), data=mount)
    return spec


class ImagingSonarReader:
    """The imaging sonar ``name`` of a compiled model: :meth:`image` renders a frame for a data's state."""

    def __init__(self, model: mujoco.MjModel, name: str = "fls"):
        try:
            fan = model.numeric(element_name(name, "fan")).data
            noise = model.numeric(element_name(name, "noise")).data
            mount = text(model, element_name(name, "mount"))
        except (KeyError, ValueError):
            raise ValueError(f"the model has no imaging sonar named '{name}' (add one with add_imaging_sonar)") \
                from None
        where = f"imaging sonar '{name}'"
        if len(fan) != 8 or len(noise) != 3:
            raise ValueError(f"{where}: numerics '{element_name(name, 'fan')}' and '{element_name(name, 'noise')}' "
                             f"hold {len(fan)} and {len(noise)} values, expected 8 and 3")
        for i in (0, 2, 5):  # n_beams, rays_per_beam, n_bins: whole numbers (the description checks their range)
            if not float(fan[i]).is_integer():
                raise ValueError(f"{where}: entry {i} of '{element_name(name, 'fan')}' must be an integer, "
                                 f"got {fan[i]!r}")
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, mount)
        if self.site < 0:
            raise ValueError(f"{where} is mounted on site '{mount}', which the model does not have")
        self.model = model
        rid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, element_name(name, "reflectivity"))
        data = model.numeric(rid).data if rid >= 0 else np.zeros(0)
        pairs = data.reshape(-1, 2) if data.size % 2 == 0 else None
        ids = None if pairs is None else pairs[:, 0]
        if ids is None or not (np.isfinite(ids).all() and (ids == np.round(ids)).all() and (ids >= 0).all()
                               and (ids < model.ngeom).all()):
            raise ValueError(f"{where}: '{element_name(name, 'reflectivity')}' must hold [geom id, value] pairs with "
                             f"ids in [0, {model.ngeom}), got {data.tolist()}")
        self.reflectivity = np.ones(model.ngeom)
        self.reflectivity[ids.astype(int)] = pairs[:, 1]
        self.sonar = ImagingSonar(int(fan[0]), float(fan[1]), int(fan[2]), float(fan[3]), float(fan[4]), int(fan[5]),
                                  float(fan[6]), float(fan[7]), *map(float, noise),
                                  tuple((model.geom(int(g)).name or f"geom {int(g)}", float(v)) for g, v in pairs),
                                  model.body(int(model.site_bodyid[self.site])).name, name)
        self._local = self.sonar.directions().reshape(-1, 3)
        n = len(self._local)
        self._geom, self._dist, self._normal = np.zeros(n, np.int32), np.zeros(n), np.zeros(3 * n)
        self._body = int(model.site_bodyid[self.site])

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape ``(n_bins, n_beams)``: range bin 0 (nearest) first, beam 0 (port) first."""
        return (self.sonar.n_bins, self.sonar.n_beams)

    def cast(self, data: mujoco.MjData):
        """``(dist, geom, cos)`` of every ray ``(rays_per_beam * n_beams,)``, ray-major: distance (m; -1 a miss), the
        geom hit and the cosine of the incidence angle (0 for a miss). Needs the data's kinematics."""
        R = data.site_xmat[self.site].reshape(3, 3)
        world = self._local @ R.T
        mujoco.mj_multiRay(self.model, data, data.site_xpos[self.site], world.ravel(), None, 1, self._body,
                           self._geom, self._dist, self._normal, len(world), self.sonar.max_range)
        cos = np.abs((world * self._normal.reshape(-1, 3)).sum(1))
        return self._dist.copy(), self._geom.copy(), np.where(self._dist >= 0, cos, 0.0)

    def image(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> np.ndarray:
        """The intensity image ``(n_bins, n_beams)`` (dimensionless, reflectivity 1 at normal incidence and 0 m is 1
        per beam); with noise in the description ``rng`` is required and is its only source of randomness."""
        s = self.sonar
        dist, geom, cos = self.cast(data)
        hit = (dist >= 0) & (dist < s.max_range)
        intensity = self.reflectivity[geom[hit]] * cos[hit] * np.exp(-s.attenuation * dist[hit]) / s.rays_per_beam
        beam = np.tile(np.arange(s.n_beams), s.rays_per_beam)[hit]
        cell = np.minimum((dist[hit] / s.bin_size).astype(int), s.n_bins - 1) * s.n_beams + beam
        img = np.bincount(cell, intensity, s.n_bins * s.n_beams).reshape(self.shape)
        if not s.noisy:
            return img
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"imaging sonar '{s.name}' has noise; pass a numpy.random.Generator, got {rng!r}")
        if s.speckle > 0.0:  # unit-mean Rayleigh: scale sqrt(2 / pi), mixed with 1 by ``speckle``
            img = img * (1.0 + s.speckle * (rng.rayleigh(math.sqrt(2.0 / math.pi), img.shape) - 1.0))
        if s.multiplicative_sigma > 0.0:
            img = img * (1.0 + s.multiplicative_sigma * rng.standard_normal(img.shape))
        if s.additive_sigma > 0.0:
            img = img + rng.rayleigh(s.additive_sigma, img.shape)
        return np.clip(img, 0.0, None)
