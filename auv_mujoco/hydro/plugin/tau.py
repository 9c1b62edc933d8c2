"""Numba kernels of the plants' ``tau``: ``tau(params, nu_r, down, act, dVc, out)`` writes
``plant.tau(nu_r, down, act, dVc)`` (FRD, about CO; N and N m) into ``out``, from the packed vector of
:mod:`auv_mujoco.hydro.model.packed`, read by its named indices. The Python plants stay the reference: the kernels
repeat their arithmetic operation for operation, so the two agree to rounding (``tests/test_kernels.py``). The
plugin calls them from its ``compute``, and the passive callback through :mod:`auv_mujoco.hydro.callback.tau`.
"""

from __future__ import annotations

import math

from auv_mujoco.hydro.jit import njit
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
    KIND_UUVSIM,
    LAYOUT_VERSION,
    M_A,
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
    VERSION,
    B,
)

# fastmath would reorder sums and break the match; error_model numpy: no exception in a cfunc (engine.py)
_JIT = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


@njit(**_JIT)
def _healey_propulsion(params, u, n_rpm):
    """``(X_prop, epsilon)`` as :meth:`HealeyPlant.propulsion`."""
    n = n_rpm * (2.0 * math.pi / 60.0)
    a = params[HEALEY_PROP_RATIO] * n
    ue = u if abs(u) >= U_MIN else math.copysign(U_MIN, u)
    prop = a / ue
    Ct = params[HEALEY_CT_GAIN] * abs(prop) * prop
    sn = 0.0 if n == 0 else math.copysign(1.0, n)
    su = 1.0 if ue > 0 else -1.0
    c1 = Ct + 1.0
    if c1 < 0.0:  # max(Ct + 1, 0) of the reference, NaN passing through alike
        c1 = 0.0
    eps = -1.0 + (sn / su) * (math.sqrt(c1) - 1.0) / params[HEALEY_EPS_DEN]
    return params[HEALEY_R2CD0] * (a * abs(a) - u * abs(u)), eps


@njit(**_JIT)
def _healey_crossflow(params, v, w, q, r):
    """Crossflow drag (Y, Z, M, N) as :meth:`HealeyPlant.crossflow`."""
    k0, ky, kz = params[HEALEY_CF], params[HEALEY_CF_DRAG], params[HEALEY_CF_DRAG + 1]
    Y = Z = M = N = 0.0
    for s in range(int(params[HEALEY_N_STRIPS])):
        x = params[HEALEY_STRIPS + s]
        vk = v + x * r
        wk = w - x * q
        ucf = math.sqrt(vk * vk + wk * wk) + 1e-6
        term = k0 * (ky * vk * vk + kz * wk * wk) / ucf
        dY = -term * vk
        dZ = -term * wk
        Y += dY
        Z += dZ
        M -= x * dZ
        N += x * dY
    return Y, Z, M, N


@njit(**_JIT)
def _healey(params, nu_r, act, out):
    """:meth:`HealeyPlant.tau_hydro` into ``out``; expressions copied term for term (same grouping)."""
    u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    dr, ds, dbp, dbs, n_rpm = act[0], act[1], act[2], act[3], act[4]
    # by name: the packed order is packed.py's alone
    Xvv, Xww, Xvr = params[packed.HEALEY_Xvv], params[packed.HEALEY_Xww], params[packed.HEALEY_Xvr]
    Xwq, Xvp, Xqq = params[packed.HEALEY_Xwq], params[packed.HEALEY_Xvp], params[packed.HEALEY_Xqq]
    Xrr, Xpr, Xpp = params[packed.HEALEY_Xrr], params[packed.HEALEY_Xpr], params[packed.HEALEY_Xpp]
    Xrdr, Xqds, Xqdb2 = params[packed.HEALEY_Xrdr], params[packed.HEALEY_Xqds], params[packed.HEALEY_Xqdb2]
    Xvdr, Xwds, Xwdb2 = params[packed.HEALEY_Xvdr], params[packed.HEALEY_Xwds], params[packed.HEALEY_Xwdb2]
    Xdsds, Xdrdr, Xqdsn = params[packed.HEALEY_Xdsds], params[packed.HEALEY_Xdrdr], params[packed.HEALEY_Xqdsn]
    Xwdsn, Xdsdsn, Yv = params[packed.HEALEY_Xwdsn], params[packed.HEALEY_Xdsdsn], params[packed.HEALEY_Yv]
    Yvw, Yp, Yr = params[packed.HEALEY_Yvw], params[packed.HEALEY_Yp], params[packed.HEALEY_Yr]
    Yvq, Ywp, Ywr = params[packed.HEALEY_Yvq], params[packed.HEALEY_Ywp], params[packed.HEALEY_Ywr]
    Ypq, Yqr, Ydr = params[packed.HEALEY_Ypq], params[packed.HEALEY_Yqr], params[packed.HEALEY_Ydr]
    Zw, Zvv, Zq = params[packed.HEALEY_Zw], params[packed.HEALEY_Zvv], params[packed.HEALEY_Zq]
    Zvp, Zvr, Zpp = params[packed.HEALEY_Zvp], params[packed.HEALEY_Zvr], params[packed.HEALEY_Zpp]
    Zpr, Zrr, Zds = params[packed.HEALEY_Zpr], params[packed.HEALEY_Zrr], params[packed.HEALEY_Zds]
    Zdb2, Zqn, Zwn = params[packed.HEALEY_Zdb2], params[packed.HEALEY_Zqn], params[packed.HEALEY_Zwn]
    Zdsn, Kv, Kvw = params[packed.HEALEY_Zdsn], params[packed.HEALEY_Kv], params[packed.HEALEY_Kvw]
    Kp, Kr, Kvq = params[packed.HEALEY_Kp], params[packed.HEALEY_Kr], params[packed.HEALEY_Kvq]
    Kwp, Kwr, Kpq = params[packed.HEALEY_Kwp], params[packed.HEALEY_Kwr], params[packed.HEALEY_Kpq]
    Kqr, Kpn, Kprop = params[packed.HEALEY_Kqr], params[packed.HEALEY_Kpn], params[packed.HEALEY_Kprop]
    Kdb2, Muw, Mvv = params[packed.HEALEY_Kdb2], params[packed.HEALEY_Muw], params[packed.HEALEY_Mvv]
    Muq, Mvp, Mvr = params[packed.HEALEY_Muq], params[packed.HEALEY_Mvp], params[packed.HEALEY_Mvr]
    Mpp, Mpr, Mrr = params[packed.HEALEY_Mpp], params[packed.HEALEY_Mpr], params[packed.HEALEY_Mrr]
    Mqn, Mwn, Mdsn = params[packed.HEALEY_Mqn], params[packed.HEALEY_Mwn], params[packed.HEALEY_Mdsn]
    Mds, Mdb2, Nv = params[packed.HEALEY_Mds], params[packed.HEALEY_Mdb2], params[packed.HEALEY_Nv]
    Nvw, Np, Nr = params[packed.HEALEY_Nvw], params[packed.HEALEY_Np], params[packed.HEALEY_Nr]
    Nvq, Nwp, Nwr = params[packed.HEALEY_Nvq], params[packed.HEALEY_Nwp], params[packed.HEALEY_Nwr]
    Npq, Nqr, Nprop = params[packed.HEALEY_Npq], params[packed.HEALEY_Nqr], params[packed.HEALEY_Nprop]
    Ndr = params[packed.HEALEY_Ndr]
    Xp, eps = _healey_propulsion(params, u, n_rpm)
    uu = u * u
    out[0] = (Xvv * v * v + Xww * w * w
              + Xvr * v * r + Xwq * w * q + Xvp * v * p
              + Xqq * q * q + Xrr * r * r + Xpr * p * r + Xpp * p * p
              + Xrdr * u * r * dr + (Xqds * ds + Xqdb2 * (dbp + dbs)) * u * q
              + Xvdr * u * v * dr + (Xwds * ds + Xwdb2 * (dbs + dbp)) * u * w
              + (Xdsds * ds * ds + Xdrdr * dr * dr) * uu
              + (Xqdsn * u * q * ds + Xwdsn * u * w * ds + Xdsdsn * uu * ds * ds) * eps + Xp)
    Y = (Yv * u * v + Yvw * v * w
         + Yp * u * p + Yr * u * r + Yvq * v * q + Ywp * w * p + Ywr * w * r
         + Ypq * p * q + Yqr * q * r + Ydr * uu * dr)
    Z = (Zw * u * w + Zvv * v * v
         + Zq * u * q + Zvp * v * p + Zvr * v * r
         + Zpp * p * p + Zpr * p * r + Zrr * r * r
         + uu * (Zds * ds + Zdb2 * (dbs + dbp))
         + (Zqn * u * q + Zwn * u * w + Zdsn * uu * ds) * eps)
    m2 = params[HEALEY_RB]
    if m2:
        xg, yg, zg = params[HEALEY_R_BG], params[HEALEY_R_BG + 1], params[HEALEY_R_BG + 2]
        Z += m2 * (v * p - u * q + xg * p * r + yg * q * r - zg * (p * p + q * q))
    out[3] = (Kv * u * v + Kvw * v * w
              + Kp * u * p + Kr * u * r + Kvq * v * q + Kwp * w * p + Kwr * w * r
              + Kpq * p * q + Kqr * q * r
              + Kpn * u * p * eps + Kprop * uu * u + Kdb2 * uu * (dbp + dbs))
    M = (Muw * u * w + Mvv * v * v
         + Muq * u * q + Mvp * v * p + Mvr * v * r
         + Mpp * p * p + Mpr * p * r + Mrr * r * r
         + (Mqn * u * q + Mwn * u * w + Mdsn * uu * ds) * eps
         + uu * (Mds * ds + Mdb2 * (dbp + dbs)))
    N = (Nv * u * v + Nvw * v * w
         + Np * u * p + Nr * u * r + Nvq * v * q + Nwp * w * p + Nwr * w * r
         + Npq * p * q + Nqr * q * r
         + Nprop * uu + Ndr * uu * dr)
    cY, cZ, cM, cN = _healey_crossflow(params, v, w, q, r)
    out[1] = Y + cY
    out[2] = Z + cZ
    out[4] = M + cM
    out[5] = N + cN


@njit(**_JIT)
def fin_flow(params, o, delta, u, v, w, p, q, r):
    """Deflected chord and normal (FRD) of the fin stored at ``params[o:o+9]`` and its velocity through the water
    along them, ``(c0, c1, c2, n0, n1, n2, lx, ly)``, as :meth:`UUVSimPlant.fin_flow`."""
    px, py, pz = params[o], params[o + 1], params[o + 2]
    cx, cy, cz = params[o + 3], params[o + 4], params[o + 5]
    nx, ny, nz = params[o + 6], params[o + 7], params[o + 8]
    vx = u + q * pz - r * py
    vy = v + r * px - p * pz
    vz = w + p * py - q * px
    cd, sd = math.cos(delta), math.sin(delta)
    c0, c1, c2 = cd * cx + sd * nx, cd * cy + sd * ny, cd * cz + sd * nz
    n0, n1, n2 = cd * nx - sd * cx, cd * ny - sd * cy, cd * nz - sd * cz
    return c0, c1, c2, n0, n1, n2, vx * c0 + vy * c1 + vz * c2, vx * n0 + vy * n1 + vz * n2


@njit(**_JIT)
def _fin_force(params, o, delta, u, v, w, p, q, r):
    """Lift (FRD) of the fin stored at ``params[o:o+9]``, as :meth:`UUVSimPlant.fin_force`."""
    c0, c1, c2, n0, n1, n2, lx, ly = fin_flow(params, o, delta, u, v, w, p, q, r)
    speed2 = lx * lx + ly * ly
    if speed2 < 1e-18:
        return 0.0, 0.0, 0.0
    alpha = math.atan2(ly, lx)
    if alpha > 0.5 * math.pi:
        alpha -= math.pi
    elif alpha < -0.5 * math.pi:
        alpha += math.pi
    stall = params[UUV_STALL]
    if alpha > stall:
        alpha = stall
    elif alpha < -stall:
        alpha = -stall
    k = params[UUV_LIFT_SLOPE] * alpha * params[UUV_Q_GAIN] * math.sqrt(speed2)
    return k * (ly * c0 - lx * n0), k * (ly * c1 - lx * n1), k * (ly * c2 - lx * n2)


@njit(**_JIT)
def _uuvsim(params, nu_r, act, out):
    """:meth:`UUVSimPlant.tau_hydro` into ``out``. Dense loops skip exact zeros, as ``sparse_entries`` does, and
    run row-major like it, so each component sums the same terms in the same order."""
    u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    # -C_A(nu_r) nu_r = [a x omega; a x v + b x omega], [a; b] = M_A nu_r
    a1, a2, a3 = _row(params, M_A, 0, nu_r, 6), _row(params, M_A, 1, nu_r, 6), _row(params, M_A, 2, nu_r, 6)
    b1, b2, b3 = _row(params, M_A, 3, nu_r, 6), _row(params, M_A, 4, nu_r, 6), _row(params, M_A, 5, nu_r, 6)
    out[0] = a2 * r - a3 * q
    out[1] = a3 * p - a1 * r
    out[2] = a1 * q - a2 * p
    out[3] = a2 * w - a3 * v + b2 * r - b3 * q
    out[4] = a3 * u - a1 * w + b3 * p - b1 * r
    out[5] = a1 * v - a2 * u + b1 * q - b2 * p
    s = abs(u)
    for i in range(6):
        t = out[i]
        for j in range(6):
            d = params[UUV_D + 6 * i + j]
            if d != 0.0:
                t += s * d * nu_r[j]
        out[i] = t
    n_act = int(params[N_ACT])
    for k in range(n_act - 1):
        o = UUV_FINS + FIN_SIZE * k
        fx, fy, fz = _fin_force(params, o, act[k], u, v, w, p, q, r)
        if fx or fy or fz:
            x, y, z = params[o], params[o + 1], params[o + 2]
            out[0] += fx
            out[1] += fy
            out[2] += fz
            out[3] += y * fz - z * fy
            out[4] += z * fx - x * fz
            out[5] += x * fy - y * fx
    rpm = act[n_act - 1]
    thrust = params[UUV_ROTOR] * rpm * abs(rpm)
    for i in range(3):
        out[i] += thrust * params[UUV_THRUST_AXIS + i]
        out[3 + i] += thrust * params[UUV_THRUST_ARM + i]


@njit(**_JIT)
def _row(params, o, i, x, ncols):
    """Row ``i`` of the 6x6 matrix at ``params[o:o+36]``, first ``ncols`` columns, times ``x``; zeros skipped."""
    acc = 0.0
    for j in range(ncols):
        m = params[o + 6 * i + j]
        if m != 0.0:
            acc += m * x[j]
    return acc


@njit(**_JIT)
def tau(params, nu_r, down, act, dVc, out):
    """``plant.tau(nu_r, down, act, dVc)`` of the packed plant into ``out`` (6,), FRD about CO; float64 1-D arrays,
    ``act`` with ``params[N_ACT]`` entries. Returns 0, or -1 (``out`` all NaN) for an unknown kind or layout."""
    kind = params[KIND]
    if params[VERSION] != LAYOUT_VERSION or (kind != KIND_HEALEY and kind != KIND_UUVSIM):
        for i in range(6):
            out[i] = math.nan
        return -1
    if kind == KIND_HEALEY:
        _healey(params, nu_r, act, out)
    else:
        _uuvsim(params, nu_r, act, out)
    # Plant.buoyancy_force
    Bf = params[B]
    fx, fy, fz = -Bf * down[0], -Bf * down[1], -Bf * down[2]
    x, y, z = params[R_BB], params[R_BB + 1], params[R_BB + 2]
    bK, bM, bN = y * fz - z * fy, z * fx - x * fz, x * fy - y * fx
    # Plant.added_mass_bias: M_A [omega x v_r + dVc; 0], first three columns only
    u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    a = (q * w - r * v + dVc[0], r * u - p * w + dVc[1], p * v - q * u + dVc[2])
    out[0] = out[0] + fx + _row(params, M_A, 0, a, 3)
    out[1] = out[1] + fy + _row(params, M_A, 1, a, 3)
    out[2] = out[2] + fz + _row(params, M_A, 2, a, 3)
    out[3] = out[3] + bK + _row(params, M_A, 3, a, 3)
    out[4] = out[4] + bM + _row(params, M_A, 4, a, 3)
    out[5] = out[5] + bN + _row(params, M_A, 5, a, 3)
    return 0
