"""The plants' ``tau`` as Warp functions, in float64, for the MuJoCo Warp backend (the damping: :mod:`damping`):
ports of :mod:`auv_mujoco.hydro.plugin.tau`, operation for operation and in the same grouping, reading the packed
``params`` (:mod:`auv_mujoco.hydro.model.packed`, by its named indices), one row per vehicle: ``p[v, :]``. They
compute in float64 whatever the state's precision (MuJoCo Warp's ``Data`` is float32), so the port is held to the
numba kernels to rounding (``tests/test_warp_plant.py``); only the state fed to them is float32. Warp literals are
float32: every constant here is wrapped in ``f64`` or is a float64 ``wp.constant``.
"""

from __future__ import annotations

import math

import warp as wp

from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.healey import U_MIN
from auv_mujoco.hydro.model.packed import (
    FIN_SIZE,
    HEALEY_CF,
    HEALEY_CF_DRAG,
    HEALEY_CT_GAIN,
    HEALEY_EPS_DEN,
    HEALEY_N_STRIPS,
    HEALEY_PROP_RATIO,
    HEALEY_R2CD0,
    HEALEY_R_BG,
    HEALEY_RB,
    HEALEY_STRIPS,
    KIND,
    KIND_HEALEY,
    M_A,
    MAX_ACT,
    N_ACT,
    R_BB,
    UUV_D,
    UUV_FINS,
    UUV_LIFT_SLOPE,
    UUV_Q_GAIN,
    UUV_ROTOR,
    UUV_STALL,
    UUV_THRUST_ARM,
    UUV_THRUST_AXIS,
    B,
)

f64 = wp.float64
vec6d = wp.types.vector(6, wp.float64)
vec8d = wp.types.vector(8, wp.float64)  # fin_flow's eight results, and the controls a plant reads:
if MAX_ACT != 8:  # packed.MAX_ACT of them, which the kernels' act vectors must hold
    raise ImportError(f"mjwarp.tau types the controls as 8-vectors; packed.MAX_ACT is {MAX_ACT}")
RAD_PER_S_PER_RPM = wp.constant(f64(2.0 * math.pi / 60.0))
HALF_PI = wp.constant(f64(0.5 * math.pi))
PI = wp.constant(f64(math.pi))
U_MIN = wp.constant(f64(U_MIN))
KIND_HEALEY_D = wp.constant(f64(KIND_HEALEY))


@wp.func
def _sign(x: f64, zero: f64):
    """``math.copysign(1, x)``, or ``zero`` at x == 0."""
    if x > f64(0.0):
        return f64(1.0)
    if x < f64(0.0):
        return f64(-1.0)
    return zero


@wp.func
def healey_propulsion(p: wp.array2d(dtype=f64), v: int, u: f64, n_rpm: f64):
    """``(X_prop, epsilon)`` as :meth:`HealeyPlant.propulsion`."""
    n = n_rpm * RAD_PER_S_PER_RPM
    a = p[v, HEALEY_PROP_RATIO] * n
    ue = u
    if not wp.abs(u) >= U_MIN:
        ue = U_MIN * _sign(u, f64(1.0))
    prop = a / ue
    Ct = p[v, HEALEY_CT_GAIN] * wp.abs(prop) * prop
    sn = _sign(n, f64(0.0))
    su = f64(-1.0)
    if ue > f64(0.0):
        su = f64(1.0)
    c1 = Ct + f64(1.0)
    if c1 < f64(0.0):  # max(Ct + 1, 0) of the reference, NaN passing through alike
        c1 = f64(0.0)
    eps = f64(-1.0) + (sn / su) * (wp.sqrt(c1) - f64(1.0)) / p[v, HEALEY_EPS_DEN]
    return p[v, HEALEY_R2CD0] * (a * wp.abs(a) - u * wp.abs(u)), eps


@wp.func
def healey_crossflow(p: wp.array2d(dtype=f64), v: int, vv: f64, w: f64, q: f64, r: f64):
    """Crossflow drag (Y, Z, M, N) as :meth:`HealeyPlant.crossflow`."""
    k0, ky, kz = p[v, HEALEY_CF], p[v, HEALEY_CF_DRAG], p[v, HEALEY_CF_DRAG + 1]
    Y = f64(0.0)
    Z = f64(0.0)
    M = f64(0.0)
    N = f64(0.0)
    for s in range(int(p[v, HEALEY_N_STRIPS])):
        x = p[v, HEALEY_STRIPS + s]
        vk = vv + x * r
        wk = w - x * q
        ucf = wp.sqrt(vk * vk + wk * wk) + f64(1e-6)
        term = k0 * (ky * vk * vk + kz * wk * wk) / ucf
        dY = -term * vk
        dZ = -term * wk
        Y += dY
        Z += dZ
        M -= x * dZ
        N += x * dY
    return Y, Z, M, N


@wp.func
def healey_tau_hydro(p: wp.array2d(dtype=f64), v: int, nu_r: vec6d, act: vec8d):
    """:meth:`HealeyPlant.tau_hydro`; expressions copied term for term (same grouping)."""
    u, vv, w, pp, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    dr, ds, dbp, dbs, n_rpm = act[0], act[1], act[2], act[3], act[4]
    Xvv, Xww, Xvr = p[v, packed.HEALEY_Xvv], p[v, packed.HEALEY_Xww], p[v, packed.HEALEY_Xvr]
    Xwq, Xvp, Xqq = p[v, packed.HEALEY_Xwq], p[v, packed.HEALEY_Xvp], p[v, packed.HEALEY_Xqq]
    Xrr, Xpr, Xpp = p[v, packed.HEALEY_Xrr], p[v, packed.HEALEY_Xpr], p[v, packed.HEALEY_Xpp]
    Xrdr, Xqds, Xqdb2 = p[v, packed.HEALEY_Xrdr], p[v, packed.HEALEY_Xqds], p[v, packed.HEALEY_Xqdb2]
    Xvdr, Xwds, Xwdb2 = p[v, packed.HEALEY_Xvdr], p[v, packed.HEALEY_Xwds], p[v, packed.HEALEY_Xwdb2]
    Xdsds, Xdrdr, Xqdsn = p[v, packed.HEALEY_Xdsds], p[v, packed.HEALEY_Xdrdr], p[v, packed.HEALEY_Xqdsn]
    Xwdsn, Xdsdsn, Yv = p[v, packed.HEALEY_Xwdsn], p[v, packed.HEALEY_Xdsdsn], p[v, packed.HEALEY_Yv]
    Yvw, Yp, Yr = p[v, packed.HEALEY_Yvw], p[v, packed.HEALEY_Yp], p[v, packed.HEALEY_Yr]
    Yvq, Ywp, Ywr = p[v, packed.HEALEY_Yvq], p[v, packed.HEALEY_Ywp], p[v, packed.HEALEY_Ywr]
    Ypq, Yqr, Ydr = p[v, packed.HEALEY_Ypq], p[v, packed.HEALEY_Yqr], p[v, packed.HEALEY_Ydr]
    Zw, Zvv, Zq = p[v, packed.HEALEY_Zw], p[v, packed.HEALEY_Zvv], p[v, packed.HEALEY_Zq]
    Zvp, Zvr, Zpp = p[v, packed.HEALEY_Zvp], p[v, packed.HEALEY_Zvr], p[v, packed.HEALEY_Zpp]
    Zpr, Zrr, Zds = p[v, packed.HEALEY_Zpr], p[v, packed.HEALEY_Zrr], p[v, packed.HEALEY_Zds]
    Zdb2, Zqn, Zwn = p[v, packed.HEALEY_Zdb2], p[v, packed.HEALEY_Zqn], p[v, packed.HEALEY_Zwn]
    Zdsn, Kv, Kvw = p[v, packed.HEALEY_Zdsn], p[v, packed.HEALEY_Kv], p[v, packed.HEALEY_Kvw]
    Kp, Kr, Kvq = p[v, packed.HEALEY_Kp], p[v, packed.HEALEY_Kr], p[v, packed.HEALEY_Kvq]
    Kwp, Kwr, Kpq = p[v, packed.HEALEY_Kwp], p[v, packed.HEALEY_Kwr], p[v, packed.HEALEY_Kpq]
    Kqr, Kpn, Kprop = p[v, packed.HEALEY_Kqr], p[v, packed.HEALEY_Kpn], p[v, packed.HEALEY_Kprop]
    Kdb2, Muw, Mvv = p[v, packed.HEALEY_Kdb2], p[v, packed.HEALEY_Muw], p[v, packed.HEALEY_Mvv]
    Muq, Mvp, Mvr = p[v, packed.HEALEY_Muq], p[v, packed.HEALEY_Mvp], p[v, packed.HEALEY_Mvr]
    Mpp, Mpr, Mrr = p[v, packed.HEALEY_Mpp], p[v, packed.HEALEY_Mpr], p[v, packed.HEALEY_Mrr]
    Mqn, Mwn, Mdsn = p[v, packed.HEALEY_Mqn], p[v, packed.HEALEY_Mwn], p[v, packed.HEALEY_Mdsn]
    Mds, Mdb2, Nv = p[v, packed.HEALEY_Mds], p[v, packed.HEALEY_Mdb2], p[v, packed.HEALEY_Nv]
    Nvw, Np, Nr = p[v, packed.HEALEY_Nvw], p[v, packed.HEALEY_Np], p[v, packed.HEALEY_Nr]
    Nvq, Nwp, Nwr = p[v, packed.HEALEY_Nvq], p[v, packed.HEALEY_Nwp], p[v, packed.HEALEY_Nwr]
    Npq, Nqr, Nprop = p[v, packed.HEALEY_Npq], p[v, packed.HEALEY_Nqr], p[v, packed.HEALEY_Nprop]
    Ndr = p[v, packed.HEALEY_Ndr]
    Xp, eps = healey_propulsion(p, v, u, n_rpm)
    uu = u * u
    out = vec6d()
    out[0] = (Xvv * vv * vv + Xww * w * w
              + Xvr * vv * r + Xwq * w * q + Xvp * vv * pp
              + Xqq * q * q + Xrr * r * r + Xpr * pp * r + Xpp * pp * pp
              + Xrdr * u * r * dr + (Xqds * ds + Xqdb2 * (dbp + dbs)) * u * q
              + Xvdr * u * vv * dr + (Xwds * ds + Xwdb2 * (dbs + dbp)) * u * w
              + (Xdsds * ds * ds + Xdrdr * dr * dr) * uu
              + (Xqdsn * u * q * ds + Xwdsn * u * w * ds + Xdsdsn * uu * ds * ds) * eps + Xp)
    Y = (Yv * u * vv + Yvw * vv * w
         + Yp * u * pp + Yr * u * r + Yvq * vv * q + Ywp * w * pp + Ywr * w * r
         + Ypq * pp * q + Yqr * q * r + Ydr * uu * dr)
    Z = (Zw * u * w + Zvv * vv * vv
         + Zq * u * q + Zvp * vv * pp + Zvr * vv * r
         + Zpp * pp * pp + Zpr * pp * r + Zrr * r * r
         + uu * (Zds * ds + Zdb2 * (dbs + dbp))
         + (Zqn * u * q + Zwn * u * w + Zdsn * uu * ds) * eps)
    m2 = p[v, HEALEY_RB]
    if m2 != f64(0.0):
        xg, yg, zg = p[v, HEALEY_R_BG], p[v, HEALEY_R_BG + 1], p[v, HEALEY_R_BG + 2]
        Z += m2 * (vv * pp - u * q + xg * pp * r + yg * q * r - zg * (pp * pp + q * q))
    out[3] = (Kv * u * vv + Kvw * vv * w
              + Kp * u * pp + Kr * u * r + Kvq * vv * q + Kwp * w * pp + Kwr * w * r
              + Kpq * pp * q + Kqr * q * r
              + Kpn * u * pp * eps + Kprop * uu * u + Kdb2 * uu * (dbp + dbs))
    M = (Muw * u * w + Mvv * vv * vv
         + Muq * u * q + Mvp * vv * pp + Mvr * vv * r
         + Mpp * pp * pp + Mpr * pp * r + Mrr * r * r
         + (Mqn * u * q + Mwn * u * w + Mdsn * uu * ds) * eps
         + uu * (Mds * ds + Mdb2 * (dbp + dbs)))
    N = (Nv * u * vv + Nvw * vv * w
         + Np * u * pp + Nr * u * r + Nvq * vv * q + Nwp * w * pp + Nwr * w * r
         + Npq * pp * q + Nqr * q * r
         + Nprop * uu + Ndr * uu * dr)
    cY, cZ, cM, cN = healey_crossflow(p, v, vv, w, q, r)
    out[1] = Y + cY
    out[2] = Z + cZ
    out[4] = M + cM
    out[5] = N + cN
    return out


@wp.func
def fin_flow(p: wp.array2d(dtype=f64), v: int, o: int, delta: f64, nu_r: vec6d):
    """Deflected chord and normal (FRD) of the fin stored at ``p[v, o:o+9]`` and its velocity through the water
    along them, ``(c0, c1, c2, n0, n1, n2, lx, ly)``, as :meth:`UUVSimPlant.fin_flow`."""
    u, vv, w, pp, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    px, py, pz = p[v, o], p[v, o + 1], p[v, o + 2]
    cx, cy, cz = p[v, o + 3], p[v, o + 4], p[v, o + 5]
    nx, ny, nz = p[v, o + 6], p[v, o + 7], p[v, o + 8]
    vx = u + q * pz - r * py
    vy = vv + r * px - pp * pz
    vz = w + pp * py - q * px
    cd, sd = wp.cos(delta), wp.sin(delta)
    c0, c1, c2 = cd * cx + sd * nx, cd * cy + sd * ny, cd * cz + sd * nz
    n0, n1, n2 = cd * nx - sd * cx, cd * ny - sd * cy, cd * nz - sd * cz
    return vec8d(c0, c1, c2, n0, n1, n2, vx * c0 + vy * c1 + vz * c2, vx * n0 + vy * n1 + vz * n2)


@wp.func
def fin_force(p: wp.array2d(dtype=f64), v: int, o: int, delta: f64, nu_r: vec6d):
    """Lift (FRD) of the fin stored at ``p[v, o:o+9]``, as :meth:`UUVSimPlant.fin_force`."""
    f = fin_flow(p, v, o, delta, nu_r)
    lx, ly = f[6], f[7]
    speed2 = lx * lx + ly * ly
    if speed2 < f64(1e-18):
        return wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    alpha = wp.atan2(ly, lx)
    if alpha > HALF_PI:
        alpha -= PI
    elif alpha < -HALF_PI:
        alpha += PI
    stall = p[v, UUV_STALL]
    if alpha > stall:
        alpha = stall
    elif alpha < -stall:
        alpha = -stall
    k = p[v, UUV_LIFT_SLOPE] * alpha * p[v, UUV_Q_GAIN] * wp.sqrt(speed2)
    return wp.vec3d(k * (ly * f[0] - lx * f[3]), k * (ly * f[1] - lx * f[4]), k * (ly * f[2] - lx * f[5]))


@wp.func
def _row(p: wp.array2d(dtype=f64), v: int, o: int, i: int, x: vec6d, ncols: int):
    """Row ``i`` of the 6x6 matrix at ``p[v, o:o+36]``, first ``ncols`` columns, times ``x``; zeros skipped."""
    acc = f64(0.0)
    for j in range(ncols):
        m = p[v, o + 6 * i + j]
        if m != f64(0.0):
            acc += m * x[j]
    return acc


@wp.func
def uuvsim_tau_hydro(p: wp.array2d(dtype=f64), v: int, nu_r: vec6d, act: vec8d):
    """:meth:`UUVSimPlant.tau_hydro`. Dense loops skip exact zeros and run row-major, as the numba kernel."""
    u, vv, w, pp, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    a1, a2, a3 = _row(p, v, M_A, 0, nu_r, 6), _row(p, v, M_A, 1, nu_r, 6), _row(p, v, M_A, 2, nu_r, 6)
    b1, b2, b3 = _row(p, v, M_A, 3, nu_r, 6), _row(p, v, M_A, 4, nu_r, 6), _row(p, v, M_A, 5, nu_r, 6)
    out = vec6d()
    out[0] = a2 * r - a3 * q
    out[1] = a3 * pp - a1 * r
    out[2] = a1 * q - a2 * pp
    out[3] = a2 * w - a3 * vv + b2 * r - b3 * q
    out[4] = a3 * u - a1 * w + b3 * pp - b1 * r
    out[5] = a1 * vv - a2 * u + b1 * q - b2 * pp
    s = wp.abs(u)
    for i in range(6):
        t = out[i]
        for j in range(6):
            d = p[v, UUV_D + 6 * i + j]
            if d != f64(0.0):
                t += s * d * nu_r[j]
        out[i] = t
    n_act = int(p[v, N_ACT])
    for k in range(n_act - 1):
        o = UUV_FINS + FIN_SIZE * k
        f = fin_force(p, v, o, act[k], nu_r)
        if f[0] != f64(0.0) or f[1] != f64(0.0) or f[2] != f64(0.0):
            x, y, z = p[v, o], p[v, o + 1], p[v, o + 2]
            out[0] += f[0]
            out[1] += f[1]
            out[2] += f[2]
            out[3] += y * f[2] - z * f[1]
            out[4] += z * f[0] - x * f[2]
            out[5] += x * f[1] - y * f[0]
    rpm = act[n_act - 1]
    thrust = p[v, UUV_ROTOR] * rpm * wp.abs(rpm)
    for i in range(3):
        out[i] += thrust * p[v, UUV_THRUST_AXIS + i]
        out[3 + i] += thrust * p[v, UUV_THRUST_ARM + i]
    return out


@wp.func
def tau(p: wp.array2d(dtype=f64), v: int, nu_r: vec6d, down: wp.vec3d, act: vec8d, dVc: wp.vec3d):
    """``plant.tau(nu_r, down, act, dVc)`` of vehicle ``v``'s packed plant, FRD about CO (the host checked the
    kind and layout)."""
    out = vec6d()
    if p[v, KIND] == KIND_HEALEY_D:
        out = healey_tau_hydro(p, v, nu_r, act)
    else:
        out = uuvsim_tau_hydro(p, v, nu_r, act)
    Bf = p[v, B]
    fx, fy, fz = -Bf * down[0], -Bf * down[1], -Bf * down[2]
    x, y, z = p[v, R_BB], p[v, R_BB + 1], p[v, R_BB + 2]
    bK, bM, bN = y * fz - z * fy, z * fx - x * fz, x * fy - y * fx
    u, vv, w, pp, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    a = vec6d(q * w - r * vv + dVc[0], r * u - pp * w + dVc[1], pp * vv - q * u + dVc[2],
              f64(0.0), f64(0.0), f64(0.0))
    out[0] = out[0] + fx + _row(p, v, M_A, 0, a, 3)
    out[1] = out[1] + fy + _row(p, v, M_A, 1, a, 3)
    out[2] = out[2] + fz + _row(p, v, M_A, 2, a, 3)
    out[3] = out[3] + bK + _row(p, v, M_A, 3, a, 3)
    out[4] = out[4] + bM + _row(p, v, M_A, 4, a, 3)
    out[5] = out[5] + bN + _row(p, v, M_A, 5, a, 3)
    return out
