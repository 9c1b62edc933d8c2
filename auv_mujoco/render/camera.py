"""Cameras for videos: a smooth chase camera that follows the vehicle, or any camera of the model by name.

``--camera chase`` is :class:`ChaseCamera`; any other name (``side``, ``bow``, ``top``, ...) is the model's fixed
camera of that name, and ``model:<name>`` always selects the model's camera (``model:chase`` is the vehicle's
fixed-offset ``track`` camera, which keeps its world orientation when the vehicle turns).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from auv_mujoco.hydro.model.fossen import wrap_angle

SMOOTH = "chase"
MODEL_PREFIX = "model:"


class ChaseCamera:
    """A free ``mujoco.MjvCamera`` behind the vehicle, following its position and heading smoothly.

    ``lookat`` tracks the hull origin through a first-order filter of time constant ``tau`` (s, simulated time)
    with velocity feed-forward (target ``p + v tau``, exactly the discrete filter's lag): no lag at constant
    velocity, while changes of velocity are smoothed. ``azimuth`` tracks the heading (the body x axis projected on
    the horizontal) plus ``azimuth_offset`` (deg; 25: from the starboard quarter, so the hull shows its length)
    through the same filter, so turns swing the view round gently; ``elevation`` and ``distance`` stay fixed, so
    pitch does not shake the view. Defaults: 0.7 times the distance of the model's ``chase`` camera from the hull
    and its elevation; without one, 3.5 bounding radii of the hull's geoms and -15 deg.
    """

    def __init__(self, model: mujoco.MjModel, body_id: int, tau: float = 1.0, distance: float | None = None,
                 elevation: float | None = None, azimuth_offset: float = 25.0):
        if not tau > 0:
            raise ValueError(f"tau must be > 0 s, got {tau!r}")
        self.body_id, self.tau, self.azimuth_offset = body_id, float(tau), float(azimuth_offset)
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "chase")
        if cid >= 0 and model.cam_bodyid[cid] == body_id:
            x, _, z = model.cam_pos[cid]
            d0, e0 = 0.7 * float(np.linalg.norm(model.cam_pos[cid])), -math.degrees(math.atan2(z, -x))
        else:
            geoms = np.flatnonzero(model.geom_bodyid == body_id)
            d0, e0 = 3.5 * float(model.geom_rbound[geoms].max() if geoms.size else 1.0), -15.0
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.cam.distance = d0 if distance is None else float(distance)
        self.cam.elevation = e0 if elevation is None else float(elevation)
        self._lookat = None
        self._azimuth = 0.0

    @staticmethod
    def heading(xmat) -> float:
        """Heading (rad, counter-clockwise from world +x) of a body's x axis."""
        R = np.asarray(xmat).reshape(3, 3)
        return math.atan2(R[1, 0], R[0, 0])

    def reset(self) -> None:
        """Forget the filter state: the next :meth:`update` jumps to the vehicle (new episode)."""
        self._lookat = None

    def update(self, data: mujoco.MjData, velocity, dt: float) -> mujoco.MjvCamera:
        """Advance the filter by ``dt`` (s) towards the vehicle in ``data`` (poses) moving at ``velocity`` (m/s,
        world); returns the camera to render with."""
        p = np.asarray(data.xpos[self.body_id], float)
        heading = self.heading(data.xmat[self.body_id])
        a = 1.0 - math.exp(-max(dt, 1e-12) / self.tau)
        if self._lookat is None:
            self._lookat, self._azimuth = p.copy(), heading
        else:  # lead dt (1 - a) / a (-> tau for small dt): the discrete filter's exact lag on a ramp
            self._lookat += a * (p + dt * (1.0 - a) / a * np.asarray(velocity, float) - self._lookat)
            self._azimuth += a * wrap_angle(heading - self._azimuth)
        self.cam.lookat[:] = self._lookat
        self.cam.azimuth = math.degrees(self._azimuth) + self.azimuth_offset
        return self.cam


class FixedCamera:
    """A camera of the model (``mjCAMERA_FIXED``), with the :class:`ChaseCamera` interface."""

    def __init__(self, model: mujoco.MjModel, name: str):
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cid < 0:
            raise ValueError(f"unknown camera '{name}'; valid cameras: {', '.join(camera_names(model))}")
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = cid

    def reset(self) -> None:
        pass

    def update(self, data, velocity, dt) -> mujoco.MjvCamera:
        return self.cam


def camera_names(model: mujoco.MjModel) -> list[str]:
    """``chase`` (smooth) and every named camera of the model."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    return [SMOOTH] + [n for n in names if n and n != SMOOTH] + [MODEL_PREFIX + n for n in names if n == SMOOTH]


def make_camera(model: mujoco.MjModel, name: str, body_id: int, tau: float = 1.0):
    """The camera ``name``: ``chase`` -> :class:`ChaseCamera`, ``model:<name>`` or ``<name>`` -> the model's."""
    if name == SMOOTH:
        return ChaseCamera(model, body_id, tau)
    return FixedCamera(model, name[len(MODEL_PREFIX):] if name.startswith(MODEL_PREFIX) else name)
