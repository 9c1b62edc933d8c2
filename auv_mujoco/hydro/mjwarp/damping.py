"""The plants' implicit damping, ``plant.damping_diagonal(nu_r, act)`` (FRD), as a Warp function in float64: a port of
:mod:`auv_mujoco.hydro.plugin.damping` read from the same packed ``params`` (``tests/test_warp_plant.py``)."""

from __future__ import annotations

import warp as wp

from auv_mujoco.hydro.mjwarp.tau import KIND_HEALEY_D, f64, fin_flow, vec6d, vec8d
from auv_mujoco.hydro.model.packed import (
    FIN_SIZE,
    HEALEY_R2CD0,
    KIND,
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


@wp.func
def damping(p: wp.array2d(dtype=f64), v: int, nu_r: vec6d, act: vec8d):
    """``plant.damping_diagonal(nu_r, act)`` (FRD), as :func:`auv_mujoco.hydro.plugin.damping.damping`."""
    u = nu_r[0]
    out = vec6d()
    if p[v, KIND] == KIND_HEALEY_D:
        out[0] = wp.max(f64(0.0), f64(2.0) * p[v, HEALEY_R2CD0] * wp.abs(u))
        out[1] = wp.max(f64(0.0), -p[v, HEALEY_Yv] * u)
        out[2] = wp.max(f64(0.0), -p[v, HEALEY_Zw] * u)
        out[3] = wp.max(f64(0.0), -p[v, HEALEY_Kp] * u)
        out[4] = wp.max(f64(0.0), -p[v, HEALEY_Muq] * u)
        out[5] = wp.max(f64(0.0), -p[v, HEALEY_Nr] * u)
        return out
    s = wp.abs(u)
    out[0] = f64(-2.0) * s * p[v, UUV_D]
    for i in range(1, 6):
        out[i] = -s * p[v, UUV_D + 7 * i]
    g = p[v, UUV_LIFT_SLOPE] * p[v, UUV_Q_GAIN]
    for k in range(int(p[v, N_ACT]) - 1):
        o = UUV_FINS + FIN_SIZE * k
        px, py, pz = p[v, o], p[v, o + 1], p[v, o + 2]
        f = fin_flow(p, v, o, act[k], nu_r)
        n0, n1, n2, lx, ly = f[3], f[4], f[5], f[6], f[7]
        if wp.abs(ly) > p[v, UUV_TAN_STALL] * wp.abs(lx):
            continue
        gk = g * wp.abs(lx)
        w3, w4, w5 = py * n2 - pz * n1, pz * n0 - px * n2, px * n1 - py * n0
        out[0] += gk * n0 * n0
        out[1] += gk * n1 * n1
        out[2] += gk * n2 * n2
        out[3] += gk * w3 * w3
        out[4] += gk * w4 * w4
        out[5] += gk * w5 * w5
    for i in range(6):
        if not out[i] > f64(0.0):
            out[i] = f64(0.0)
    return out
