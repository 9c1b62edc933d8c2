"""Paper 000's ECA A9 posture, position and trajectory tasks, their MDP written once: the common observations and
terms, each task's errors and shaping, as functions over arrays with a leading world axis (the trajectory's path
geometry: :func:`~auv_mujoco.tasks.eca_a9.paths.path_frame`).

``xp`` is the array namespace (``numpy`` or ``torch``); the hull's state comes as
:class:`~auv_mujoco.tasks.hull.Hull` arrays. The single tasks (:mod:`~auv_mujoco.tasks.eca_a9.task`)
call these on one world, the CPU batched env on N worlds in numpy, the MuJoCo Warp env on N worlds in torch
(:mod:`~auv_mujoco.tasks.eca_a9.batch_warp`).
"""

from __future__ import annotations

import math

from auv_mujoco.hydro.model.fossen import euler, wrap_angle

HALF_LENGTH = 0.99  # m: CO this close to the surface or the seafloor and the nose or tail touches it
SEAFLOOR_Z = -100.0  # m, the eca_a9 scene


def to_body(R, v):
    """World vectors (N, 3) in the body frame: ``R^T v``."""
    return (R * v[:, :, None]).sum(1)


def common_observation(hull, act, xp):
    """The observations every task shares, (N, 15): the world's down direction, body velocity and rates, depth, the
    four fin angles and the rotor speed (``act``: (N, 5) actuator states in the control order)."""
    return xp.concat([-hull.R[:, 2, :], to_body(hull.R, hull.vel), hull.omega, -hull.pos[:, 2:3], act[:, :4],
                      act[:, 4:5]], axis=-1)


def failed(pos, region_radius: float):
    """Nose or tail at the surface or the seafloor, or CO beyond ``region_radius`` (m) of the start axis, (N,)."""
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    return (z > -HALF_LENGTH) | (z < SEAFLOOR_Z + HALF_LENGTH) | (x * x + y * y > region_radius ** 2)


def common_shaping(omega, action, previous, span, failure, xp) -> dict:
    """Unweighted ``rates`` (body rates, capped), ``control`` (the action's change over its span) and ``failure``."""
    return {"rates": -xp.clip((omega * omega).sum(-1), None, 1.0),
            "control": -(((action - previous) / span) ** 2).mean(-1), "failure": failure * -1.0}


def weighted(weights: dict, shaped: dict) -> dict:
    """The reward terms: each shaped value times its weight, in ``weights``' order."""
    return {k: weights[k] * shaped[k] for k in weights}


def diverged_terms(weights: dict) -> dict:
    """The terms of a diverged step on every engine: the failure, all else 0."""
    return {**dict.fromkeys(weights, 0.0), "failure": -weights["failure"]}


# -- posture ---------------------------------------------------------------------------------------------------------
def posture_error(R, target, xp):
    """``wrap(target - (roll, pitch, yaw))`` (N, 3), rad."""
    return wrap_angle(target - xp.stack(euler(R, xp), axis=-1))


def posture_observation(e, xp):
    return xp.concat([xp.sin(e), xp.cos(e)], axis=-1)


def posture_shaping(task, e, u, last_l1, xp) -> dict:
    """Posture's own terms, unweighted, of errors ``e`` (N, 3), surge ``u`` (N,) and the last step's error norm
    ``last_l1`` (N,) (the task's ``cruise_speed``, ``precision_scale`` and ``progress_gain``)."""
    l1 = abs(e).sum(-1)
    return {"attitude": 1.0 - abs(e).mean(-1) / math.pi,
            "precision": xp.exp(-(e * e).sum(-1) / task.precision_scale ** 2),
            "speed": -xp.clip(abs(u - task.cruise_speed) / task.cruise_speed, None, 1.0),
            "progress": xp.clip(task.progress_gain * (last_l1 - l1), -1.0, 1.0)}


def posture_signals(e, xp) -> dict:
    return {"roll_error": e[:, 0], "pitch_error": e[:, 1], "yaw_error": e[:, 2],
            "attitude_error": xp.linalg.norm(e, axis=-1)}


# -- position --------------------------------------------------------------------------------------------------------
def relative(pos, target, xp):
    """Unit direction (N, 3) and distance (N,) from CO to the target."""
    delta = target - pos
    d = xp.linalg.norm(delta, axis=-1)
    return delta / xp.clip(d, 1e-9, None)[:, None], d


def position_observation(R, n, d, xp):
    return xp.concat([to_body(R, n), d[:, None]], axis=-1)


def position_shaping(task, hull, n, d, xp) -> dict:
    """Position's own terms, unweighted (the task's ``approach_speed``, ``proximity_scale``, ``success_radius``)."""
    return {"approach": xp.clip((hull.vel * n).sum(-1) / task.approach_speed, -1.0, 1.0),
            "heading": 0.5 * (1.0 + (hull.R[:, :, 0] * n).sum(-1)),
            "proximity": xp.exp(-d / task.proximity_scale), "roll": -abs(euler(hull.R, xp)[0]) / math.pi,
            "success": (d < task.success_radius) * 1.0}


# -- trajectory ------------------------------------------------------------------------------------------------------
def path_error(pos, point, xp):
    """Distance (m) from CO to the reference point, (N,)."""
    return xp.linalg.norm(point - pos, axis=-1)


def trajectory_observation(R, pos, point, tangent, tangent_ahead, xp):
    """The reference point relative to CO, the path's tangent there and ``lookahead`` further, body frame, (N, 9)."""
    return xp.concat([to_body(R, point - pos), to_body(R, tangent), to_body(R, tangent_ahead)], axis=-1)


def trajectory_shaping(task, hull, point, tangent, xp) -> dict:
    """Trajectory's own terms, unweighted (the task's ``tracking_scale``, ``max_path_error``)."""
    e = path_error(hull.pos, point, xp)
    return {"tracking": xp.exp(-e / task.tracking_scale), "progress": xp.clip(1.0 - e / task.max_path_error, 0.0, None),
            "alignment": 0.5 * (1.0 + (hull.R[:, :, 0] * tangent).sum(-1)),
            "roll": -abs(euler(hull.R, xp)[0]) / math.pi}


def trajectory_signals(hull, point, tangent, xp) -> dict:
    """Distance to the reference point (m) and the heading error to the path's tangent (rad)."""
    return {"path_error": path_error(hull.pos, point, xp),
            "heading_error": xp.acos(xp.clip((hull.R[:, :, 0] * tangent).sum(-1), -1.0, 1.0))}


def lost(pos, point, max_path_error: float, xp):
    """The reference point farther than ``max_path_error`` (m): the trajectory task fails, (N,)."""
    return path_error(pos, point, xp) > max_path_error
