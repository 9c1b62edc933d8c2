"""Numba kernels of the plants' implicit damping, ``plant.damping_diagonal(nu_r, act)`` (FRD; N s/m, N m s), read
from the same packed ``params`` as :mod:`auv_mujoco.hydro.plugin.tau` and held to the Python plants by
``tests/test_implicit_damping.py``."""

from __future__ import annotations

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.model.packed import (
    FIN_SIZE,
    HEALEY_R2CD0,
    KIND,
    KIND_HEALEY,
    N_ACT,
    UUV_D,
    UUV_FINS,
    UUV_LIFT_SLOPE,
    UUV_Q_GAIN,
    UUV_TAN_STALL,
    HEALEY_Kp,
    HEALEY_Muq,
    HEALEY_Nr,
    HEALEY_Yv,
    HEALEY_Zw,
)
from auv_mujoco.hydro.plugin.tau import fin_flow

_JIT = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


@njit(**_JIT)
def _healey_damping(params, nu_r, out):
    """:meth:`HealeyPlant.damping_diagonal` into ``out``."""
    u = nu_r[0]
    out[0] = max(0.0, 2.0 * params[HEALEY_R2CD0] * abs(u))
    out[1] = max(0.0, -params[HEALEY_Yv] * u)
    out[2] = max(0.0, -params[HEALEY_Zw] * u)
    out[3] = max(0.0, -params[HEALEY_Kp] * u)
    out[4] = max(0.0, -params[HEALEY_Muq] * u)
    out[5] = max(0.0, -params[HEALEY_Nr] * u)


@njit(**_JIT)
def _uuvsim_damping(params, nu_r, act, out):
    """:meth:`UUVSimPlant.damping_diagonal` into ``out``."""
    u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    s = abs(u)
    out[0] = -2.0 * s * params[UUV_D]
    for i in range(1, 6):
        out[i] = -s * params[UUV_D + 7 * i]
    g = params[UUV_LIFT_SLOPE] * params[UUV_Q_GAIN]
    for k in range(int(params[N_ACT]) - 1):
        o = UUV_FINS + FIN_SIZE * k
        px, py, pz = params[o], params[o + 1], params[o + 2]
        _, _, _, n0, n1, n2, lx, ly = fin_flow(params, o, act[k], u, v, w, p, q, r)
        if abs(ly) > params[UUV_TAN_STALL] * abs(lx):
            continue
        gk = g * abs(lx)
        w0, w1, w2 = n0, n1, n2
        w3, w4, w5 = py * n2 - pz * n1, pz * n0 - px * n2, px * n1 - py * n0
        out[0] += gk * w0 * w0
        out[1] += gk * w1 * w1
        out[2] += gk * w2 * w2
        out[3] += gk * w3 * w3
        out[4] += gk * w4 * w4
        out[5] += gk * w5 * w5
    for i in range(6):
        if not out[i] > 0.0:
            out[i] = 0.0


@njit(**_JIT)
def damping(params, nu_r, act, out):
    """``plant.damping_diagonal(nu_r, act)`` of the packed plant into ``out`` (6,), FRD. Call after
    :func:`kernels.tau` accepted ``params`` (its kind and layout are not checked again)."""
    if params[KIND] == KIND_HEALEY:
        _healey_damping(params, nu_r, out)
    else:
        _uuvsim_damping(params, nu_r, act, out)
