"""Paper 002's obstacle course, its MDP written once: the sonar's processing, the hull clearance, the observation, the
reward terms and the ends, as functions over arrays with a leading world axis.

``xp`` is the array namespace (``numpy`` or ``torch``). The single task (:mod:`~auv_mujoco.tasks.obstacle_course.task`)
calls these on one world, the CPU batched env on N worlds in numpy, the MuJoCo Warp env on N worlds in torch
(:mod:`~auv_mujoco.tasks.obstacle_course.batch_warp`).
"""

from __future__ import annotations

import math

from auv_mujoco.hydro.model.fossen import euler, wrap_angle
from auv_mujoco.sensors import echo, processing

HULL_RADIUS, HULL_HALF_AXIS = 0.115, 0.99 - 0.115  # m: capsule containing the hull ellipsoid 0.99 x 0.115
EPISODE_S = 400.0
TARGET, COLLISION = 100.0, -100.0  # reaching the target; a hull clearance of 0 or less
TERMS = ("obstacle", "speed", "distance", "target", "collision")
FIN_MAX = math.radians(30.0)  # rudder, elevator and each fin (Table VI)


def echo_ranges(raw, max_range: float, shape, xp):
    """Each beam's nearest echo among its rays (m), misses at ``max_range``: ``raw`` (N, beams, rays) rangefinder
    readings (a miss reads -1) -> (N, *shape)."""
    return echo.nearest(raw, max_range, xp).reshape(-1, *shape)


def clearance(pos, axis, centres, radii, xp):
    """Smallest distance (m) between each hull capsule (centre ``pos``, unit ``axis``, (N, 3)) and a sphere surface
    (``centres`` (N, k, 3), ``radii`` (N, k)); <= 0 is a collision, inf without spheres."""
    if radii.shape[-1] == 0:
        return pos[:, 0] * 0.0 + math.inf
    rel = centres - pos[:, None]
    s = xp.clip((rel * axis[:, None]).sum(-1), -HULL_HALF_AXIS, HULL_HALF_AXIS)
    gap = xp.linalg.norm(rel - s[..., None] * axis[:, None], axis=-1) - radii
    return xp.amin(gap, axis=-1) - HULL_RADIUS


def angle_errors(pos, R, target, xp):
    """(target azimuth - yaw, target elevation - pitch), rad, (N,) each: + = target to port, above the bow."""
    _, pitch, yaw = euler(R, xp)
    d = target - pos
    return (wrap_angle(xp.atan2(d[:, 1], d[:, 0]) - yaw),
            xp.atan2(d[:, 2], xp.hypot(d[:, 0], d[:, 1])) - pitch)


def relative_velocity(R, vel, current):
    """``nu_r``'s linear part (N, 3): the hull's velocity through the water in the body frame (FLU)."""
    return (R * (vel - current)[:, :, None]).sum(1)  # R^T (v - v_c)


def observation(nu_r, omega, errors, normalised, xp):
    """(N, 8 + pooled cells): velocity through the water, body rates, angle errors and the max-pooled sonar."""
    pooled = processing.pooled(normalised, xp).reshape(len(nu_r), -1)
    return xp.concat([nu_r, omega, errors[0][:, None], errors[1][:, None], pooled], axis=-1)


def reward_terms(task, weights, normalised, speed, d_last, d_now, gap, xp):
    """The paper's terms (:data:`TERMS`), (N,) each, of the task's constants (``r1..r3``, ``v_cruise``, ``v_max``,
    ``dt``, ``target_radius``): ``weights`` the beams' Eq. 7 weights, ``speed`` through the water (m/s), the distances
    to the target before and after the step (m) and the hull clearance (m)."""
    progress = (d_last - d_now) / (task.v_cruise * task.dt)
    return {"obstacle": task.r1 * (weights * normalised).sum((-1, -2)),
            "speed": task.r2 * xp.clip(abs(speed - task.v_cruise) / task.v_max, None, 1.0),
            "distance": task.r3 * xp.clip(progress, -1.0, 1.0),
            "target": (d_now <= task.target_radius) * TARGET,
            "collision": (gap <= 0.0) * COLLISION}


def ended(task, d_now, gap, episode_return):
    """Target reached, collision, a return below ``min_reward`` or beyond ``max_distance``, (N,) bool."""
    return ((d_now <= task.target_radius) | (gap <= 0.0) | (episode_return < task.min_reward)
            | (d_now > task.max_distance))


def diverged_terms() -> dict:
    """The terms of a diverged step on every engine: the collision, all else 0."""
    return {**dict.fromkeys(TERMS, 0.0), "collision": COLLISION}
