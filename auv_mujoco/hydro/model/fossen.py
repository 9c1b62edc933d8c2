"""Fossen (2021) rigid-body and hydrodynamic building blocks, as pure functions.

Notation follows Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control* (2nd ed., 2021):
``eta`` position/attitude, ``nu = [u, v, w, p, q, r]`` body velocities, ``nu_r = nu - nu_c`` velocities relative
to the current, ``M_A`` added mass, ``C_A`` added-mass Coriolis, ``D`` damping, ``g_eta`` restoring forces.

Frames: Fossen's equations are written in a z-down world frame ("NED") and a body frame FRD (x forward,
y starboard, z down). MuJoCo uses z-up and our models use a body frame FLU (x forward, y port, z up).
The two differ by ``T3 = diag(1, -1, -1)`` on every 3-vector, so a 6-vector converts with
``T6 = diag(1, -1, -1, 1, -1, -1)`` and a matrix ``A`` with ``T6 A T6``. ``T6`` is its own inverse.
"""

from __future__ import annotations

import math

import numpy as np

T3 = np.diag([1.0, -1.0, -1.0])
T6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


def skew(a) -> np.ndarray:
    """Cross-product matrix ``S(a)`` with ``S(a) b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def wrap_angle(a):
    """Angle (rad, a float or an array) into [-pi, pi): Fossen's smallest signed angle ``ssa``."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def euler(R, xp=np):
    """(roll, pitch, yaw) (rad, ZYX; pitch bow-up positive) of body-to-world rotations ``R`` (..., 3, 3) of a FLU body
    in a z-up world; ``xp``: the array namespace (numpy or torch)."""
    return (xp.atan2(R[..., 2, 1], R[..., 2, 2]), xp.asin(xp.clip(R[..., 2, 0], -1.0, 1.0)),
            xp.atan2(R[..., 1, 0], R[..., 0, 0]))


def attitude_quaternion(roll, pitch, yaw, xp=math):
    """MuJoCo quaternion ``(w, x, y, z)`` of a FLU body at ZYX ``(roll, pitch, yaw)`` (rad, pitch bow-up positive) in
    a z-up world: ``R = Rz(yaw) Ry(-pitch) Rx(roll)``, bow-up pitch being a negative rotation about +y (port).
    ``xp``: ``math`` for numbers, ``numpy`` or ``torch`` for arrays; a tuple of four."""
    cr, sr = xp.cos(roll / 2), xp.sin(roll / 2)
    cp, sp = xp.cos(-pitch / 2), xp.sin(-pitch / 2)
    cy, sy = xp.cos(yaw / 2), xp.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def quaternion_rotation(quat, xp=np):
    """Rotation matrices (N, 3, 3) of unit MuJoCo quaternions (N, 4) ``(w, x, y, z)``, as ``mju_quat2Mat``: for an
    engine whose state holds the quaternion and no current ``xmat`` (MuJoCo Warp after a step)."""
    w, x, y, z = (quat[..., k] for k in range(4))
    return xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1).reshape(-1, 3, 3)


def body_velocity(R, qvel, v_current=None) -> np.ndarray:
    """``nu`` = (u, v, w, p, q, r) of a free joint, in its body frame (FLU, m/s and rad/s), from its body-to-world
    rotation ``R`` (3x3) and its ``qvel`` (world linear velocity, then body angular velocity). With
    ``v_current`` (world, m/s), ``nu_r``: the velocity relative to the water."""
    v = qvel[:3] if v_current is None else qvel[:3] - v_current
    return np.concatenate([R.T @ v, qvel[3:6]])


def flu_to_frd(vec6):
    """Body 6-vector FLU <-> FRD (the map is an involution)."""
    return T6 @ np.asarray(vec6, dtype=float)


def coriolis_added_mass(M_A, nu_r) -> np.ndarray:
    """``C_A(nu_r)`` for a symmetric 6x6 added-mass matrix (Fossen 2021, eq. 6.43)."""
    M_A = np.asarray(M_A, dtype=float)
    nu_r = np.asarray(nu_r, dtype=float)
    a = M_A[:3, :3] @ nu_r[:3] + M_A[:3, 3:] @ nu_r[3:]
    b = M_A[3:, :3] @ nu_r[:3] + M_A[3:, 3:] @ nu_r[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(a)
    C[3:, :3] = -skew(a)
    C[3:, 3:] = -skew(b)
    return C


def coriolis_rigid_body(m, r_bg, I_o, nu) -> np.ndarray:
    """``C_RB(nu)`` about CO, linear-velocity-independent form (Fossen 2021, eq. 3.63)."""
    w = np.asarray(nu, dtype=float)[3:]
    S_w = skew(w)
    S_r = skew(r_bg)
    C = np.zeros((6, 6))
    C[:3, :3] = m * S_w
    C[:3, 3:] = -m * S_w @ S_r
    C[3:, :3] = m * S_r @ S_w
    C[3:, 3:] = -skew(np.asarray(I_o) @ w)
    return C


def mass_rigid_body(m, r_bg, I_o) -> np.ndarray:
    """``M_RB`` about CO with the centre of gravity at ``r_bg`` and inertia ``I_o`` about CO."""
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * skew(r_bg)
    M[3:, :3] = m * skew(r_bg)
    M[3:, 3:] = I_o
    return M


def g_eta(R_nb, W, B, r_bg, r_bb) -> np.ndarray:
    """Restoring forces ``g(eta)`` in FRD for weight ``W`` at ``r_bg`` and buoyancy ``B`` at ``r_bb``.

    ``R_nb`` rotates body FRD vectors into the z-down world frame. ``tau = -g(eta)``.
    """
    R_nb = np.asarray(R_nb, dtype=float)
    f_g = R_nb.T @ np.array([0.0, 0.0, W])
    f_b = -(R_nb.T @ np.array([0.0, 0.0, B]))
    return -np.concatenate([f_g + f_b, np.cross(r_bg, f_g) + np.cross(r_bb, f_b)])


def added_mass_frame_bias(M_A, omega, v_r, dVc_body=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Force from ``-M_A nu_r_dot`` that a mass-matrix term ``J^T M_A J`` in MuJoCo's coordinates misses.

    MuJoCo's free-joint acceleration is the world acceleration of the body origin, so
    ``nu_r_dot = J qacc - [omega x v_r + R^T dV_c/dt; 0]``. Moving ``-M_A nu_r_dot`` to the right-hand side leaves
    ``+M_A [omega x v_r + R^T dV_c/dt; 0]`` as a force (any consistent body frame).
    """
    a = np.cross(omega, v_r) + np.asarray(dVc_body, dtype=float)
    return np.asarray(M_A, dtype=float)[:, :3] @ a


def kinetic_energy(M, nu) -> float:
    """``1/2 nu^T M nu``."""
    nu = np.asarray(nu, dtype=float)
    return 0.5 * float(nu @ np.asarray(M) @ nu)
