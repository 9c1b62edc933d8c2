"""Geometry of the multibeam sonar's beams and rays (:mod:`auv_mujoco.sensors.multibeam`): beam angles and
directions in the mount frame (x forward, y port, z up), the cone of rays around a beam's axis, and the frames of
the sites that cast them."""

from __future__ import annotations

import math

import mujoco
import numpy as np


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


def cone_offsets(cone_rays: int, opening_deg: float) -> np.ndarray:
    """Ray directions ``(cone_rays, 3)`` in a beam's frame (+z its axis): the axis, then ``cone_rays - 1`` rays at
    ``opening / 2`` from it, evenly spaced around it from the frame's +x (in the beam's vertical plane, y being
    horizontal: :func:`beam_frame_quat`)."""
    half = math.radians(opening_deg) / 2
    phi = 2 * np.pi * np.arange(cone_rays - 1) / max(cone_rays - 1, 1)
    ring = np.column_stack([math.sin(half) * np.cos(phi), math.sin(half) * np.sin(phi),
                            np.full(phi.shape, math.cos(half))])
    return np.vstack([[0.0, 0.0, 1.0], ring])


def beam_frame_quat(direction) -> np.ndarray:
    """Quaternion of a frame whose +z is ``direction`` and whose y stays horizontal (unit, w first)."""
    z = np.asarray(direction, float)
    y = np.array([-z[1], z[0], 0.0])
    n = np.linalg.norm(y)
    y = y / n if n > 1e-12 else np.array([0.0, 1.0, 0.0])  # straight up/down: any horizontal y works
    x = np.cross(y, z)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).ravel())
    return q


def mount_quat(mount, frame_quat) -> np.ndarray:
    """Site quaternion (body frame) of a ray frame given in the mount frame."""
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, mount, frame_quat)
    return q


def bow(model: mujoco.MjModel, body_id: int) -> float:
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
