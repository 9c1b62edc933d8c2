"""The hydrodynamics as a MuJoCo engine plugin, ``auv_mujoco.fossen``: numba ``cfunc`` s in an ``mjpPlugin``.

A PASSIVE plugin's ``compute`` runs inside ``mj_passive`` on every evaluation of every ``MjData`` of a model that
declares it: ``mj_step`` at any integrator, ``mj_forward``, ``mujoco.rollout``, ``mujoco.batch.Batch``, dm_control's
``Physics``, copies. It does what :mod:`auv_mujoco.hydro.hook` does from Python, with the same arithmetic:
``nu_r`` from the hull's free joint and the current, ``tau`` from :func:`kernels.tau`, the generalised force into
``qfrc_passive``, ``J^T M_A J`` into the hull's block of ``M`` and ``mj_factorM``.

Where things live:

* **config** (the MJCF ``<instance>``): ``body`` (the hull), ``controls`` (actuators read by the plant, in order),
  ``params`` (the name of the ``<numeric>`` holding :func:`kernels.pack` of the plant);
* **parameters**: that ``<numeric>``, in the model, so every model (``Batch.set_models`` included) has its own;
* **state** (``plugin_state``, :data:`abi.NSTATE` numbers, part of ``mjSTATE_INTEGRATION``): the indices resolved from
  the names (tagged with the model signature, so a hand-made or foreign state is re-resolved, never trusted), an
  on/off switch, and the ocean current: mean, Gauss-Markov sigma and mu, its state, and a block of standard-normal
  draws that Python refills from the current's seeded generator (:mod:`auv_mujoco.hydro.plugin_handle`). The
  kernel takes one draw per physics step, as :meth:`OceanCurrent.step` does, so both paths see one sequence.
"""

from __future__ import annotations

import ctypes
import math

import mujoco
import numpy as np
from numba import carray, types

from auv_mujoco.hydro import damping_kernels, engine_mass, kernels, native
from auv_mujoco.hydro import plugin_abi as abi
from auv_mujoco.hydro.jit import cfunc, njit
from auv_mujoco.hydro.native import address, f64_ptr, load_f64, load_i32, load_i64, load_u8, load_u64

_OBJ_BODY, _OBJ_ACTUATOR, _OBJ_NUMERIC = (int(mujoco.mjtObj.mjOBJ_BODY), int(mujoco.mjtObj.mjOBJ_ACTUATOR),
                                          int(mujoco.mjtObj.mjOBJ_NUMERIC))
_JNT_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
INTEGRATOR_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)

_JIT = dict(cache=True, nogil=True)


@njit(**_JIT)
def _i32(base, field, index):
    """``model->field[index]`` of an ``int*`` field."""
    return load_i32(load_i64(base + field) + 4 * index)


@njit(**_JIT)
def _state(m, d, instance):
    adr = _i32(m, abi.M_STATEADR, instance)
    return carray(f64_ptr(load_i64(d + abi.D_STATE) + 8 * adr), (abi.NSTATE,))


@njit(**_JIT)
def _token(attr, start, out):
    """Copy the space-separated word of the NUL-terminated config value at ``attr + start`` into ``out``
    (NUL-terminated); returns the index after it, or -1 at the end of the value."""
    i = start
    while load_u8(attr + i) == 32:
        i += 1
    if load_u8(attr + i) == 0:
        return -1
    n = 0
    while n < out.size - 1:
        c = load_u8(attr + i)
        if c == 0 or c == 32:
            break
        out[n] = c
        n += 1
        i += 1
    out[n] = 0
    return i


@njit(**_JIT)
def _value_end(attr, i):
    while load_u8(attr + i) != 0:
        i += 1
    return i + 1


@njit(**_JIT)
def _resolve(m, instance, state):
    """Indices from the config's names, tagged with the model signature; ``abi.S_OK`` = 0 when any is missing."""
    sig = load_u64(m + abi.M_SIGNATURE)
    state[abi.S_SIG_HI] = float(sig >> np.uint64(32))
    state[abi.S_SIG_LO] = float(sig & np.uint64(0xFFFFFFFF))
    state[abi.S_OK] = 0.0
    attr = load_i64(m + abi.M_ATTR) + _i32(m, abi.M_ATTRADR, instance)
    body = native.mj_name2id(m, _OBJ_BODY, attr)  # value 0: "body"
    at = _value_end(attr, 0)
    controls_at = at
    at = _value_end(attr, at)
    numeric = native.mj_name2id(m, _OBJ_NUMERIC, attr + at)  # value 2: "params"
    if body < 0 or numeric < 0:
        return
    jnt = _i32(m, abi.M_BODY_JNTADR, body)
    if jnt < 0 or _i32(m, abi.M_JNT_TYPE, jnt) != _JNT_FREE:
        return
    dof = _i32(m, abi.M_JNT_DOFADR, jnt)
    params_adr, n_params = _i32(m, abi.M_NUMADR, numeric), _i32(m, abi.M_NUMSIZE, numeric)
    params = carray(f64_ptr(load_i64(m + abi.M_NUMDATA) + 8 * params_adr), (n_params,))
    if (n_params < kernels.HEADER or params[kernels.LENGTH] != n_params or params[kernels.N_ACT] > abi.MAX_ACT
            or params[kernels.VERSION] != kernels.LAYOUT_VERSION
            or params[kernels.KIND] not in (kernels.KIND_HEALEY, kernels.KIND_UUVSIM)):
        return
    word = np.zeros(64, np.uint8)
    i, n_act = controls_at, 0
    while True:
        i = _token(attr, i, word)
        if i < 0:
            break
        a = native.mj_name2id(m, _OBJ_ACTUATOR, word.ctypes.data)
        if a < 0 or n_act >= abi.MAX_ACT or _i32(m, abi.M_ACTADR, a) < 0:
            return
        state[abi.S_ACT + n_act] = _i32(m, abi.M_ACTADR, a)
        n_act += 1
    if n_act != params[kernels.N_ACT]:
        return
    k = 0
    for r in range(6):
        row = dof + r
        adr, nnz = _i32(m, abi.M_ROWADR, row), _i32(m, abi.M_ROWNNZ, row)
        for c in range(r + 1):
            found = -1
            for e in range(nnz):
                if _i32(m, abi.M_COLIND, adr + e) == dof + c:
                    found = adr + e
            if found < 0:
                return
            state[abi.S_MADR + k] = found
            k += 1
    state[abi.S_BODY], state[abi.S_DOF], state[abi.S_NACT] = body, dof, n_act
    state[abi.S_PARAMS], state[abi.S_NPARAMS] = params_adr, n_params
    state[abi.S_OK] = 1.0


@njit(**_JIT)
def _fresh(m, state):
    sig = load_u64(m + abi.M_SIGNATURE)
    hi, lo = float(sig >> np.uint64(32)), float(sig & np.uint64(0xFFFFFFFF))
    return state[abi.S_SIG_HI] == hi and state[abi.S_SIG_LO] == lo


@njit(**_JIT)
def _advance_current(m, d, state):
    """The Gauss-Markov step of :meth:`OceanCurrent.step` once a physics step has passed (same arithmetic)."""
    t = load_f64(d + abi.D_TIME)
    t_last = state[abi.S_T]
    if t < t_last:  # a reset: Python redraws the current's state from its generator (plugin_handle.sync)
        state[abi.S_T] = t
    elif t - t_last >= 0.999 * load_f64(m + abi.M_TIMESTEP):
        h = t - t_last
        if (state[abi.S_SIGMA] > 0 or state[abi.S_SIGMA + 1] > 0 or state[abi.S_SIGMA + 2] > 0) and h > 0:
            a = math.exp(-state[abi.S_MU] * h)
            s = math.sqrt(1.0 - a * a)
            have = state[abi.S_AVAIL] > 0
            j = abi.S_NOISE + 3 * int(state[abi.S_READ])
            for i in range(3):
                xi = state[j + i] if have else 0.0
                state[abi.S_GM + i] = a * state[abi.S_GM + i] + state[abi.S_SIGMA + i] * s * xi
            if have:
                state[abi.S_AVAIL] -= 1
                state[abi.S_READ] += 1
            else:
                state[abi.S_STARVED] += 1
        state[abi.S_T] = t


@njit(**_JIT)
def _apply(m, d, instance, state):
    """The force and added mass of :meth:`Hydrodynamics._apply`, term for term."""
    if not _fresh(m, state):  # a zeroed or foreign state (rollout, Batch rows made by hand): resolve again
        _resolve(m, instance, state)
    if state[abi.S_OK] == 0.0 or state[abi.S_OFF] != 0.0:
        return
    if load_f64(m + abi.M_DENSITY) != 0.0 or load_f64(m + abi.M_VISCOSITY) != 0.0:
        return  # MuJoCo's own fluid model was switched on in this model: never both
    _advance_current(m, d, state)
    n_act = int(state[abi.S_NACT])
    act_all = load_i64(d + abi.D_ACT)
    native.mj_markStack(d)  # scratch from MuJoCo's own stack: no allocation on the hot path
    work = carray(f64_ptr(native.mj_stackAllocNum(d, 24 + abi.MAX_ACT)), (24 + abi.MAX_ACT,))
    nu_r, down, dVc, tau, damp = work[0:6], work[6:9], work[9:12], work[12:18], work[18:24]
    act = work[24:24 + n_act]
    for i in range(n_act):
        act[i] = load_f64(act_all + 8 * int(state[abi.S_ACT + i]))
        if not math.isfinite(act[i]):
            native.mj_freeStack(d)
            return  # a NaN control reached the lag state; MuJoCo warns (BADCTRL) and resets
    body, dof = int(state[abi.S_BODY]), int(state[abi.S_DOF])
    R = carray(f64_ptr(load_i64(d + abi.D_XMAT) + 72 * body), (9,))
    qvel = carray(f64_ptr(load_i64(d + abi.D_QVEL) + 8 * dof), (6,))
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    cx, cy, cz = (state[abi.S_MEAN] + state[abi.S_GM], state[abi.S_MEAN + 1] + state[abi.S_GM + 1],
                  state[abi.S_MEAN + 2] + state[abi.S_GM + 2])
    mu = -state[abi.S_MU]
    ax, ay, az = mu * state[abi.S_GM], mu * state[abi.S_GM + 1], mu * state[abi.S_GM + 2]
    wx, wy, wz = qvel[0] - cx, qvel[1] - cy, qvel[2] - cz
    nu_r[0] = r0 * wx + r3 * wy + r6 * wz
    nu_r[1] = -(r1 * wx + r4 * wy + r7 * wz)
    nu_r[2] = -(r2 * wx + r5 * wy + r8 * wz)
    nu_r[3], nu_r[4], nu_r[5] = qvel[3], -qvel[4], -qvel[5]
    down[0], down[1], down[2] = -r6, r7, r8
    dVc[0] = r0 * ax + r3 * ay + r6 * az
    dVc[1] = -(r1 * ax + r4 * ay + r7 * az)
    dVc[2] = -(r2 * ax + r5 * ay + r8 * az)
    params = carray(f64_ptr(load_i64(m + abi.M_NUMDATA) + 8 * int(state[abi.S_PARAMS])), (int(state[abi.S_NPARAMS]),))
    kernels.tau(params, nu_r, down, act, dVc, tau)
    engine_mass.add_mass(params, R, d, state)
    if load_i32(m + abi.M_INTEGRATOR) != INTEGRATOR_RK4:  # RK4's stages need the true acceleration
        h = load_f64(m + abi.M_TIMESTEP)
        damping_kernels.damping(params, nu_r, act, damp)
        engine_mass.weigh_damping(h, damp, R, d, state)
        u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
        tau[0] += h * damp[0] * (q * w - r * v + dVc[0])  # Plant.damping_bias
        tau[1] += h * damp[1] * (r * u - p * w + dVc[1])
        tau[2] += h * damp[2] * (p * v - q * u + dVc[2])
        engine_mass.add_damping(h, damp, R, d, state)
    fx, fy, fz = tau[0], -tau[1], -tau[2]  # FRD -> FLU
    f = carray(f64_ptr(load_i64(d + abi.D_QFRC) + 8 * dof), (6,))
    f[0] += r0 * fx + r1 * fy + r2 * fz
    f[1] += r3 * fx + r4 * fy + r5 * fz
    f[2] += r6 * fx + r7 * fy + r8 * fz
    f[3] += tau[3]
    f[4] -= tau[4]
    f[5] -= tau[5]
    native.mj_freeStack(d)
    native.mj_factorM(m, d)
    if load_i32(d + abi.D_NEFC):
        native.mj_projectConstraint(m, d)


@cfunc(types.int32(types.voidptr, types.int32), **_JIT)
def _nstate(m, instance):
    return abi.NSTATE


@cfunc(types.int32(types.voidptr, types.voidptr, types.int32), **_JIT)
def _init(m, d, instance):
    return 0


@cfunc(types.void(types.voidptr, types.CPointer(types.float64), types.voidptr, types.int32), **_JIT)
def _reset(m, plugin_state, plugin_data, instance):
    state = carray(plugin_state, (abi.NSTATE,))
    state[:] = 0.0
    _resolve(address(m), instance, state)


@cfunc(types.void(types.voidptr, types.voidptr, types.int32, types.int32), **_JIT)
def _compute(m, d, instance, capability):
    mi, di = address(m), address(d)
    _apply(mi, di, instance, _state(mi, di, instance))


# -- registration -------------------------------------------------------------------------------------------
_KEEP: list = []  # the struct and its strings must outlive every model that uses the plugin


def register() -> int:
    """Register ``auv_mujoco.fossen`` with MuJoCo (once per process); returns its slot."""
    if _KEEP:
        return _KEEP[0]
    abi.check_plugin_struct()
    attributes = (ctypes.c_char_p * len(abi.ATTRIBUTES))(*(a.encode() for a in abi.ATTRIBUTES))
    plugin = abi.Plugin(name=abi.NAME.encode(), nattribute=len(abi.ATTRIBUTES), attributes=attributes,
                     capabilityflags=int(mujoco.mjtPluginCapabilityBit.mjPLUGIN_PASSIVE),
                     needstage=int(mujoco.mjtStage.mjSTAGE_POS))
    for name, fn in (("nstate", _nstate), ("init", _init), ("reset", _reset), ("compute", _compute)):
        setattr(plugin, name, fn.address)
    native.LIB.mjp_registerPlugin.restype = ctypes.c_int
    slot = native.LIB.mjp_registerPlugin(ctypes.byref(plugin))
    if slot < 0:
        raise RuntimeError(f"MuJoCo refused to register the plugin '{abi.NAME}'")
    _KEEP.extend([slot, plugin, attributes])
    return slot
