"""Navigation sensors: depth (pressure), altimeter, DVL, IMU (gyro, accelerometer) and heading.

Every sensor is an MJCF element named ``<name>_<suffix>`` (default ``nav_depth``, ``nav_dvl``, ...; see
:mod:`auv_mujoco.sensors.naming`), its noise standard deviation kept in the sensor's ``noise`` attribute (MuJoCo
stores it and never applies it) and its range in ``cutoff``, so :class:`NavigationReader` needs only the compiled
model. Frames: world ENU with z up and the sea surface at z = 0; body FLU. Noise is white Gaussian, off by default,
drawn only from the generator passed to ``read``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from auv_mujoco.hydro.model.fossen import euler, quaternion_rotation, wrap_angle
from auv_mujoco.sensors import clearance
from auv_mujoco.sensors.limits import finite
from auv_mujoco.sensors.multibeam import _site_names
from auv_mujoco.sensors.naming import check_name, check_not_renamed, element_name

_DOWN = [0.0, 1.0, 0.0, 0.0]  # site frame turned 180 deg about x: its +z (the rangefinder ray) is the body's -z
_SITE_GROUP = 5


@dataclass(frozen=True)
class NavigationSensors:
    """Where the navigation sensors sit and how noisy they are (every noise is a standard deviation, >= 0).

    body: vehicle body carrying the altimeter and the DVL.
    depth_site: site of the pressure port; depth_noise (m).
    altimeter_pos: altimeter position (m, body FLU), looking straight down; altimeter_range (m); altimeter_noise (m).
    dvl_pos: DVL position (m, body FLU), axes along the body's; dvl_range: bottom-lock altitude limit (m, about
        75 m for a common 500 kHz DVL); beyond it the DVL reports water-track velocity; dvl_noise (m/s per axis).
    imu_site: site of the IMU and of the heading reference; gyro_noise (rad/s), accelerometer_noise (m/s^2),
        heading_noise (rad).
    """

    body: str = "hull"
    depth_site: str = "pressure_port"
    depth_noise: float = 0.0
    altimeter_pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    altimeter_range: float = 100.0
    altimeter_noise: float = 0.0
    dvl_pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dvl_range: float = 75.0
    dvl_noise: float = 0.0
    imu_site: str = "imu"
    gyro_noise: float = 0.0
    accelerometer_noise: float = 0.0
    heading_noise: float = 0.0
    name: str = "nav"

    def __post_init__(self):
        for f in ("depth_noise", "altimeter_noise", "dvl_noise", "gyro_noise", "accelerometer_noise", "heading_noise"):
            finite(f, getattr(self, f), 0.0, math.inf, high_open=True)
        for f in ("altimeter_range", "dvl_range"):
            finite(f"{f} (m)", getattr(self, f), 0.0, math.inf, low_open=True, high_open=True)
        for f in ("altimeter_pos", "dvl_pos"):
            v = np.asarray(getattr(self, f), dtype=float)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise ValueError(f"{f} must be 3 finite numbers (m, body FLU), got {getattr(self, f)!r}")
        check_name(self.name)


def add_navigation_sensors(spec: mujoco.MjSpec, nav: NavigationSensors | None = None) -> mujoco.MjSpec:
    """Add the navigation sites and sensors to ``spec`` (edited in place and returned)."""
    nav = nav or NavigationSensors()
    n = nav.name
    if spec.sensor(element_name(n, "depth")) is not None:
        raise ValueError(f"the model already has navigation sensors named '{n}'")
    for site in (nav.depth_site, nav.imu_site):
        if spec.site(site) is None:
            raise ValueError(f"unknown site '{site}'; sites: {', '.join(_site_names(spec))}")
    body = spec.body(nav.body)
    if body is None:
        bodies = ", ".join(sorted(b.name for b in spec.bodies if b.name))
        raise ValueError(f"unknown body '{nav.body}'; bodies: {bodies}")
    S = mujoco.mjtSensor
    dist = [1 << int(mujoco.mjtRayDataField.mjRAYDATA_DIST), 0, 0]

    def sensor(kind, suffix, site, **kw):
        spec.add_sensor(name=element_name(n, suffix), type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site, **kw)

    sensor(S.mjSENS_FRAMEPOS, "depth", nav.depth_site, noise=nav.depth_noise)
    altimeter, dvl, dvl_beam = (element_name(n, s) for s in ("altimeter", "dvl", "dvl_beam"))
    body.add_site(name=altimeter, pos=nav.altimeter_pos, quat=_DOWN, size=[0.01, 0, 0], group=_SITE_GROUP)
    sensor(S.mjSENS_RANGEFINDER, "altimeter", altimeter, cutoff=nav.altimeter_range, noise=nav.altimeter_noise,
           intprm=dist)
    body.add_site(name=dvl, pos=nav.dvl_pos, size=[0.01, 0, 0], group=_SITE_GROUP)
    body.add_site(name=dvl_beam, pos=nav.dvl_pos, quat=_DOWN, size=[0.01, 0, 0], group=_SITE_GROUP)
    sensor(S.mjSENS_VELOCIMETER, "dvl", dvl, noise=nav.dvl_noise)
    sensor(S.mjSENS_RANGEFINDER, "dvl_range", dvl_beam, cutoff=nav.dvl_range, intprm=dist)
    sensor(S.mjSENS_GYRO, "gyro", nav.imu_site, noise=nav.gyro_noise)
    sensor(S.mjSENS_ACCELEROMETER, "accelerometer", nav.imu_site, noise=nav.accelerometer_noise)
    sensor(S.mjSENS_FRAMEQUAT, "orientation", nav.imu_site, noise=nav.heading_noise)
    return spec


@dataclass(frozen=True)
class NavReading:
    """One reading of the navigation sensors, physical units.

    depth: depth of the pressure port below the surface (m, + down).
    altitude: altimeter range to the seafloor (m); NaN when no bottom within ``altimeter_range``.
    dvl_velocity: DVL velocity (m/s, body FLU): over ground with bottom lock, else relative to the water.
    bottom_lock: whether the DVL saw the bottom within ``dvl_range``.
    gyro: angular velocity (rad/s, body FLU). accelerometer: specific force (m/s^2, body FLU; +9.81 z at rest).
    heading: yaw of the body x-axis from world +x (east), counter-clockwise about +z (up), rad in (-pi, pi].
    """

    depth: float
    altitude: float
    dvl_velocity: np.ndarray
    bottom_lock: bool
    gyro: np.ndarray
    accelerometer: np.ndarray
    heading: float


class NavigationReader:
    """Reads the navigation sensors ``name`` of a compiled model (addresses resolved once, here).

    ``data`` (optional) is the configuration at which the altimeter and DVL rays are checked against the
    vehicle's own geoms (default keyframe 0, else ``qpos0``). A model saved with the old ``<name>/depth`` names
    raises :class:`~auv_mujoco.hydro.ParameterError` naming the rename.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None, name: str = "nav"):
        self.model, self.name = model, name
        try:
            s = {k: model.sensor(element_name(name, k)) for k in
                 ("depth", "altimeter", "dvl", "dvl_range", "gyro", "accelerometer", "orientation")}
        except KeyError:
            check_not_renamed(model, mujoco.mjtObj.mjOBJ_SENSOR, name, "depth", "navigation sensors")
            raise ValueError(f"the model has no navigation sensors named '{name}' (add_navigation_sensors)") from None
        self._adr = {k: int(v.adr[0]) for k, v in s.items()}
        self.noise = {k: float(model.sensor_noise[v.id]) for k, v in s.items()}
        self.altimeter_range = float(model.sensor_cutoff[s["altimeter"].id])
        self.dvl_range = float(model.sensor_cutoff[s["dvl_range"].id])
        self._dvl_site = model.site(element_name(name, "dvl")).id
        sites = [model.site(element_name(name, k)).id for k in ("altimeter", "dvl_beam")]
        labels = [element_name(name, k) for k in ("altimeter", "dvl_range")]
        clearance.check(model, data if data is not None else clearance.reference_data(model), sites,
                        [self.altimeter_range, self.dvl_range], labels)

    def read(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> NavReading:
        """The sensors as last computed in ``data.sensordata``; noise (where the model has any) from ``rng``."""
        sd, a, sigma = data.sensordata, self._adr, self.noise
        noisy = any(v > 0.0 for k, v in sigma.items() if k != "dvl_range")
        if noisy and not isinstance(rng, np.random.Generator):
            raise ValueError(f"navigation sensors '{self.name}' have noise; pass a numpy.random.Generator, got {rng!r}")

        def noise(key, n=None):
            return rng.normal(0.0, sigma[key], n) if sigma[key] > 0.0 else (0.0 if n is None else np.zeros(n))

        depth = -sd[a["depth"] + 2] + noise("depth")
        alt = sd[a["altimeter"]]
        altitude = alt + noise("altimeter") if 0.0 <= alt < self.altimeter_range else math.nan
        dvl_range = sd[a["dvl_range"]]
        lock = bool(0.0 <= dvl_range < self.dvl_range)
        v = sd[a["dvl"]:a["dvl"] + 3].copy()
        if not lock:  # water track: the hydrodynamics write the current (world, m/s) into opt.wind
            v -= data.site_xmat[self._dvl_site].reshape(3, 3).T @ self.model.opt.wind
        v += noise("dvl", 3)
        gyro = sd[a["gyro"]:a["gyro"] + 3] + noise("gyro", 3)
        acc = sd[a["accelerometer"]:a["accelerometer"] + 3] + noise("accelerometer", 3)
        quat = sd[None, a["orientation"]:a["orientation"] + 4]
        yaw = float(euler(quaternion_rotation(quat))[2][0]) + noise("orientation")
        heading = 0.0 - wrap_angle(-yaw)  # into (-pi, pi]: +pi, not -pi (0.0 - keeps a zero heading +0.0)
        return NavReading(float(depth), float(altitude), v, lock, np.asarray(gyro, float), np.asarray(acc, float),
                          heading)
