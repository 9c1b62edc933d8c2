"""One evaluation of the hydrodynamics on an ``mjData``, in compiled code: what the plugin's ``compute`` runs and what
the passive callback runs where numba does (:mod:`auv_mujoco.hydro.callback.tau`).

From the hull's free joint and a given current: ``nu_r`` (FRD), ``tau`` (:func:`tau.tau`), the generalised force
into ``qfrc_passive``, ``J^T M_A J`` into the hull's block of ``d->M`` (:mod:`mass`) and, off RK4, the implicit
damping with its frame term (:mod:`damping`), then ``mj_factorM`` (C factorised ``M`` before the passive stage).
``ints`` holds what the plugin's config resolves to (:data:`abi.R_BODY`, ``R_DOF``, ``R_NACT``, ``R_ACT``,
``R_MADR``), ``work`` the scratch (:data:`abi.NSCRATCH`).
"""

from __future__ import annotations

import math

import mujoco
from numba import carray

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.plugin import abi, damping, mass, native, tau
from auv_mujoco.hydro.plugin.native import f64_ptr, load_f64, load_i32, load_i64

INTEGRATOR_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)
_JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_JIT)
def evaluate(m, d, params, ints, work, cx, cy, cz, ax, ay, az, implicit):
    """The force and added mass of the vehicle ``ints`` resolves, for the current ``(cx, cy, cz)`` (m/s, world) and
    its rate ``(ax, ay, az)`` (m/s^2); ``implicit`` 0 leaves the damping explicit (comparisons). Returns 0, or 1
    where a control is not finite (no force: MuJoCo warns of the control itself)."""
    n_act = ints[abi.R_NACT]
    act_all = load_i64(d + abi.D_ACT)
    nu_r, down, dVc, t, damp = work[0:6], work[6:9], work[9:12], work[12:18], work[18:24]
    act = work[24:24 + n_act]
    for i in range(n_act):
        act[i] = load_f64(act_all + 8 * ints[abi.R_ACT + i])
        if not math.isfinite(act[i]):
            return 1  # a NaN control reached the lag state: the actuator force is NaN too, and MuJoCo warns
    body, dof = ints[abi.R_BODY], ints[abi.R_DOF]
    R = carray(f64_ptr(load_i64(d + abi.D_XMAT) + 72 * body), (9,))
    qvel = carray(f64_ptr(load_i64(d + abi.D_QVEL) + 8 * dof), (6,))
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    wx, wy, wz = qvel[0] - cx, qvel[1] - cy, qvel[2] - cz
    nu_r[0] = r0 * wx + r3 * wy + r6 * wz
    nu_r[1] = -(r1 * wx + r4 * wy + r7 * wz)
    nu_r[2] = -(r2 * wx + r5 * wy + r8 * wz)
    nu_r[3], nu_r[4], nu_r[5] = qvel[3], -qvel[4], -qvel[5]
    down[0], down[1], down[2] = -r6, r7, r8
    dVc[0] = r0 * ax + r3 * ay + r6 * az
    dVc[1] = -(r1 * ax + r4 * ay + r7 * az)
    dVc[2] = -(r2 * ax + r5 * ay + r8 * az)
    tau.tau(params, nu_r, down, act, dVc, t)
    mass.add_mass(params, R, d, ints)
    if implicit and load_i32(m + abi.M_INTEGRATOR) != INTEGRATOR_RK4:  # RK4's stages need the true acceleration
        h = load_f64(m + abi.M_TIMESTEP)
        damping.damping(params, nu_r, act, damp)
        mass.weigh_damping(h, damp, R, d, ints)
        u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
        t[0] += h * damp[0] * (q * w - r * v + dVc[0])  # Plant.damping_bias
        t[1] += h * damp[1] * (r * u - p * w + dVc[1])
        t[2] += h * damp[2] * (p * v - q * u + dVc[2])
        mass.add_damping(h, damp, R, d, ints)
    fx, fy, fz = t[0], -t[1], -t[2]  # FRD -> FLU
    f = carray(f64_ptr(load_i64(d + abi.D_QFRC) + 8 * dof), (6,))
    f[0] += r0 * fx + r1 * fy + r2 * fz
    f[1] += r3 * fx + r4 * fy + r5 * fz
    f[2] += r6 * fx + r7 * fy + r8 * fz
    f[3] += t[3]
    f[4] -= t[4]
    f[5] -= t[5]
    native.mj_factorM(m, d)
    if load_i32(d + abi.D_NEFC):
        native.mj_projectConstraint(m, d)
    return 0
