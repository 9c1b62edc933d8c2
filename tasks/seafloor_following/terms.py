"""Paper 001's seafloor following, its MDP written once: constants, the seafloor, the observation, the reward terms,
the crash and the criterion's bands, as functions over arrays with a leading world axis.

Every function takes ``xp``, the array namespace (``numpy`` or ``torch``; numpy 2 and torch share the names used
here), and the hull's state as :class:`Hull` arrays. The single dm_control task calls them on one world
(:mod:`~auv_mujoco.tasks.seafloor_following.task`), the CPU batched env on N worlds in numpy
(:mod:`~auv_mujoco.tasks.batch_env`) and the MuJoCo Warp env on N worlds in torch
(:mod:`~auv_mujoco.tasks.seafloor_following.batch_warp`).
"""

from __future__ import annotations

import math

from auv_mujoco.hydro.model.fossen import euler, wrap_angle
from auv_mujoco.tasks.hull import Hull

ALTITUDE = 10.0  # m
HULL_RADIUS = 0.6444  # m: the hull touches the seafloor (or breaks the surface) at this distance of CO
CRUISE_RPM = 1000.0
EPISODE_S = 600.0
SEAFLOOR_K = 0.0209  # rad/m: wavenumber of paper 001's seafloor (a 300.6 m wavelength)
SEAFLOOR_MEAN = -40.0  # m: paper 001's mean seafloor depth, also the random terrain's
CRASH = -10000.0  # the paper's B: hitting the seafloor or breaking the surface
START_SPEED = 1.2566  # m/s ahead at the start, the propeller at cruise
FIXED_CONTROLS = {"propeller": CRUISE_RPM, "rudder": 0.0, "bow_plane_port": 0.0, "bow_plane_starboard": 0.0}
#: the observation, in this order (the paper's 10 values)
OBS_NAMES = ("dz", "sin_dtheta", "cos_dtheta", "dtheta_rate", "sin_theta_ref", "cos_theta_ref", "w", "q", "sin_theta",
             "cos_theta")
#: our criterion, from the paper's bonus bands: a fraction of at least 0.9 of the last 300 s within 0.1 m and 4 deg
CRITERION_WINDOW_S, CRITERION_DZ, CRITERION_PITCH, CRITERION_FRACTION = 300.0, 0.1, 0.06981317, 0.9
#: the paper's bonus bands, on squared errors (m^2, rad^2)
ALTITUDE_BAND, PITCH_BAND = 0.01, 0.00524
TERMS = ("altitude", "pitch", "pitch_rate", "control_change", "altitude_bonus", "pitch_bonus", "crash")


def paper_seafloor(x, xp=math):
    """``(S(x), dS/dx)`` of paper 001's seafloor; ``xp``: ``math`` for a number, ``numpy`` or ``torch`` for arrays."""
    phase = SEAFLOOR_K * x + math.pi / 2
    return 2.0 * xp.sin(phase) + SEAFLOOR_MEAN, 2.0 * SEAFLOOR_K * xp.cos(phase)


def sines_seafloor(x, amp, k, phase, xp):
    """``(S(x), dS/dx)`` of the random terrain: the mean depth plus sines of amplitudes ``amp`` (m), wavenumbers ``k``
    (rad/m) and phases (rad), each (..., 3), at ``x`` (...)."""
    arg = k * x[..., None] + phase
    return SEAFLOOR_MEAN + (amp * xp.sin(arg)).sum(-1), (amp * k * xp.cos(arg)).sum(-1)


def start_pose(seafloor, depth_offset, pitch_offset, xp=math):
    """An episode's start: CO's height ``z0`` (m) at ``ALTITUDE`` over the seafloor at x = 0 plus ``depth_offset``, and
    the pitch (rad, bow-up) of the seafloor's slope there plus ``pitch_offset`` (each a draw of the episode);
    ``seafloor``: ``x -> (S(x), dS/dx)`` in the namespace ``xp``."""
    s, slope = seafloor(0.0 * depth_offset)  # x = 0, in the draws' shape
    return s + ALTITUDE + depth_offset, xp.atan(slope) + pitch_offset


def errors(hull: Hull, seafloor, xp):
    """``(dz, dtheta, theta, theta_ref)``: altitude error (m), pitch error, pitch and reference pitch (rad), (N,)."""
    theta = euler(hull.R, xp)[1]
    s, slope = seafloor(hull.pos[..., 0])
    theta_ref = xp.atan(slope)
    return s + ALTITUDE - hull.pos[..., 2], wrap_angle(theta_ref - theta), theta, theta_ref


def observation(hull: Hull, seafloor, xp, errs=None):
    """(N, 10) in :data:`OBS_NAMES` order; ``w`` and ``q`` in Fossen's FRD sign (w down, q bow-up). ``errs``: the
    state's :func:`errors`, where the caller has them."""
    dz, dtheta, theta, theta_ref = errors(hull, seafloor, xp) if errs is None else errs
    w_body = (hull.R[..., :, 2] * hull.vel).sum(-1)  # (R^T v)_z, FLU: up
    q_up = -hull.omega[..., 1]  # FLU q is about port: bow-up rate is -q
    # d(dtheta)/dt = dtheta_ref/dt - q_up; the reference changes as the vehicle moves along the slope.
    x = hull.pos[..., 0]
    dref = (xp.atan(seafloor(x + 0.5)[1]) - xp.atan(seafloor(x - 0.5)[1])) * hull.vel[..., 0]
    return xp.stack([dz, xp.sin(dtheta), xp.cos(dtheta), dref - q_up, xp.sin(theta_ref), xp.cos(theta_ref), -w_body,
                     q_up, xp.sin(theta), xp.cos(theta)], axis=-1)


def crashed(hull: Hull, seafloor):
    """The hull within its radius of the seafloor, or breaking the surface, (N,) bool."""
    z = hull.pos[..., 2]
    return (z - seafloor(hull.pos[..., 0])[0] <= HULL_RADIUS) | (z >= -HULL_RADIUS)


def reward_terms(dz, dtheta, q, planes, previous_planes, c, crash):
    """The paper's terms (:data:`TERMS`), (N,) each: ``q`` the FLU pitch rate (rad/s), ``planes`` and
    ``previous_planes`` the stern-plane commands of this and the last step (rad), ``c`` = (c1..c4), ``crash`` bool."""
    c1, c2, c3, c4 = c
    dn = planes - previous_planes
    return {"altitude": -c1 * dz * dz, "pitch": -c2 * dtheta * dtheta, "pitch_rate": -c3 * q * q,
            "control_change": -c4 * dn * dn, "altitude_bonus": (dz * dz <= ALTITUDE_BAND) * 1.0,
            "pitch_bonus": (dtheta * dtheta <= PITCH_BAND) * 1.0, "crash": crash * CRASH}


def diverged_terms() -> dict:
    """The terms of a diverged step on every engine: the crash, all else 0."""
    return {**dict.fromkeys(TERMS, 0.0), "crash": CRASH}


def in_bands(dz, dtheta):
    """Within our criterion's bands: |dz| <= 0.1 m and |dtheta| <= 4 deg of the reference, (N,) bool."""
    return (abs(dz) <= CRITERION_DZ) & (abs(dtheta) <= CRITERION_PITCH)
