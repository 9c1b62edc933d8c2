"""The hydrodynamics as a MuJoCo engine plugin, ``auv_mujoco.fossen``: numba ``cfunc`` s in an ``mjpPlugin``.

A PASSIVE plugin's ``compute`` runs inside ``mj_passive`` on every evaluation of every ``MjData`` of a model that
declares it: ``mj_step`` at any integrator, ``mj_forward``, ``mujoco.rollout``, ``mujoco.batch.Batch``, dm_control's
``Physics``, copies. It does what :mod:`auv_mujoco.hydro.callback.handle` does from Python, with the same arithmetic:
``nu_r`` from the hull's free joint and the current, ``tau`` from :func:`kernels.tau`, the generalised force into
``qfrc_passive``, ``J^T M_A J`` into the hull's block of ``M`` and ``mj_factorM``.

``import mujoco`` registers it wherever auv_mujoco is installed, so any model file reaches this code and nothing
in one is trusted. ``init`` checks the instance's config and parameter vector against the model
(:func:`config.resolve`, :func:`param_check.check`) and refuses a bad one through MuJoCo's error, which
then names the defect: ``mj_initPlugin: plugin->init failed`` and this plugin's sentence (a model fails to
compile). Where things live:

* **config** (the MJCF ``<instance>``): ``body`` (the free body of the hull the instance is attached to),
  ``controls`` (actuators read by the plant, in order), ``params`` (the ``<numeric>`` holding :func:`kernels.pack`);
* **parameters**: that ``<numeric>``, in the model, so every model (``Batch.set_models`` included) has its own;
* **a block per** ``MjData`` (:mod:`data`, allocated at ``init``): the addresses the config resolves to,
  tagged with the model they were checked against (a data stepped with another model is checked again, and refused
  with a warning if that model fails), the on/off switch of :meth:`PluginHydrodynamics.detach`, and scratch space;
* **state** (``plugin_state``, :data:`abi.NSTATE` numbers, part of ``mjSTATE_INTEGRATION``): the ocean current only
  (mean, Gauss-Markov sigma and mu, its state, and a block of standard-normal draws that Python refills from the
  current's seeded generator, :mod:`auv_mujoco.hydro.plugin.handle`), so a state vector carries no address; its
  cursor into the draws is bounded at every read. The kernel takes one draw per physics step, as
  :meth:`OceanCurrent.step` does, so both paths see one sequence.

Any cause of a missing force is an error or a warning (once per ``MjData`` until a force is applied again): MuJoCo's
fluid model switched on (the plugin stands aside), a model that fails the check, a parameter vector written after
it that fails it (its digest is compared every step, and a changed vector checked again in full).
"""

from __future__ import annotations

import ctypes

import mujoco
from numba import carray, types

from auv_mujoco.hydro.jit import cfunc, njit
from auv_mujoco.hydro.model import param_check
from auv_mujoco.hydro.model.packed import N_ACT
from auv_mujoco.hydro.plugin import abi, apply, config, current, data, native
from auv_mujoco.hydro.plugin.native import (
    address,
    address_of,
    element_i32,
    f64_ptr,
    i64_ptr,
    load_f64,
    load_i64,
    warning,
)

# error_model numpy: a division by zero gives inf or NaN; "python" would raise, which a cfunc can only print
_JIT = dict(cache=True, nogil=True, error_model="numpy")
# Every text the plugin hands MuJoCo, as C strings frozen into the compiled code: the formats, the two error tables,
# and the warnings of a missing force (by cause, abi.W_*)
_FORMATS = native.c_strings((param_check.ENTRY_FORMAT, config.NAME_FORMAT,
                             "auv_mujoco.fossen instance '%s': %s", "",
                             f"no memory for its data block, or {data.CAPACITY} blocks alive (the most: "
                             "free MjData of plugin models)"))
_ENTRY, _NAME, _PLAIN, _EMPTY, _FULL = range(5)
_PARAM_TEXT = native.c_strings(param_check.MESSAGES)
_CONFIG_TEXT = native.c_strings(config.MESSAGES)
_MISSING_FORCE = native.c_strings((
    "MuJoCo's fluid model is on (opt.density or opt.viscosity): the plugin applies no force while it is, never both",
    "this MjData is stepped with a model that fails the check above: no hydrodynamic force on it",
    "its parameter vector was written after the model was checked and fails the check (above, or moved out of "
    "numeric_data): no hydrodynamic force until it passes again"))


@njit(**_JIT)
def _instance_name(m, instance):
    i = element_i32(m, abi.M_NAME_PLUGINADR, instance)
    if i < 0 or i >= load_i64(m + abi.M_NNAMES):
        return native.c_string(_FORMATS[0], _FORMATS[1], _EMPTY)
    return load_i64(m + abi.M_NAMES) + i


@njit(**_JIT)
def _refuse(m, instance, ints, source, code, entry):
    """MuJoCo's warning naming the defect :func:`config.resolve` found (a compiler shows it with the error)."""
    name, word = _instance_name(m, instance), address_of(ints) + 8 * abi.R_WORD
    if source == config.FROM_PARAMS:
        numeric = ints[abi.R_NUMERIC]
        size = element_i32(m, abi.M_NUMSIZE, numeric)
        value = config.load_f64_entry(m, numeric, entry) if 0 <= entry < size else float(size)
        warning(native.c_string(_FORMATS[0], _FORMATS[1], _ENTRY), name,
                native.c_string(_PARAM_TEXT[0], _PARAM_TEXT[1], code - 1), word, entry, value)
    else:
        warning(native.c_string(_FORMATS[0], _FORMATS[1], _NAME), name,
                native.c_string(_CONFIG_TEXT[0], _CONFIG_TEXT[1], code - 1), word, 0, 0.0)


@njit(**_JIT)
def _warn_once(m, instance, ints, cause):
    """The warning that this data gets no force for ``cause`` (abi.W_*), once per data and cause."""
    if ints[abi.R_WARNED] & (1 << cause):
        return
    ints[abi.R_WARNED] |= 1 << cause
    empty = native.c_string(_FORMATS[0], _FORMATS[1], _EMPTY)
    warning(native.c_string(_FORMATS[0], _FORMATS[1], _PLAIN), _instance_name(m, instance),
            native.c_string(_MISSING_FORCE[0], _MISSING_FORCE[1], cause), empty, 0, 0.0)


@njit(**_JIT)
def _checked(m, instance, ints):
    """Whether ``ints`` holds a valid resolution for model ``m``: checked again (and a refusal warned once) when
    this data is stepped with a model other than the one it was checked against (rollout, Batch.set_models)."""
    if ints[abi.R_MODEL] != m or ints[abi.R_SIGNATURE] != load_i64(m + abi.M_SIGNATURE):
        source, code, entry = config.resolve(m, instance, ints)
        if code:
            if not ints[abi.R_WARNED] & (1 << abi.W_FOREIGN):
                _refuse(m, instance, ints, source, code, entry)
            _warn_once(m, instance, ints, abi.W_FOREIGN)
    return ints[abi.R_STATUS] == 1


@njit(**_JIT)
def _params(m, instance, ints):
    """The parameter vector, checked again in full whenever its words change (a model's ``numeric_data`` may be
    written after init: domain randomisation), its digest compared every step; an empty view while it fails."""
    numeric = ints[abi.R_NUMERIC]
    adr, n = element_i32(m, abi.M_NUMADR, numeric), element_i32(m, abi.M_NUMSIZE, numeric)
    if adr < 0 or n < 0 or adr + n > load_i64(m + abi.M_NNUMERICDATA):
        _warn_once(m, instance, ints, abi.W_CHANGED)
        return carray(f64_ptr(load_i64(m + abi.M_NUMDATA)), (0,))
    params = carray(f64_ptr(load_i64(m + abi.M_NUMDATA) + 8 * adr), (n,))
    digest = config.digest(m, adr, n)
    if digest != ints[abi.R_PARAMS_DIGEST] or adr != ints[abi.R_PARAMS_ADR] or n != ints[abi.R_PARAMS_SIZE]:
        ints[abi.R_PARAMS_DIGEST], ints[abi.R_PARAMS_ADR], ints[abi.R_PARAMS_SIZE] = digest, adr, n
        code, entry = param_check.check(params)
        source = config.FROM_PARAMS
        if not code and params[N_ACT] != ints[abi.R_NACT]:  # the controls were resolved for another count
            source, code = config.FROM_CONFIG, config.C_COUNT
        ints[abi.R_PARAMS_OK] = int(code == 0)
        if code:
            word = carray(native.u8_ptr(address_of(ints) + 8 * abi.R_WORD), (abi.WORD_BYTES // 2,))
            config.params_name(m, instance, word)
            _refuse(m, instance, ints, source, code, entry)
            ints[abi.R_WARNED] &= ~(1 << abi.W_CHANGED)  # a new defect: said again
            _warn_once(m, instance, ints, abi.W_CHANGED)
    return params if ints[abi.R_PARAMS_OK] else params[:0]


@njit(**_JIT)
def _apply(m, d, instance):
    """This data's block checked, the current advanced, then :func:`apply.evaluate`."""
    adr, ints, work = data.block(d, instance)
    if adr == 0 or not _checked(m, instance, ints) or ints[abi.R_OFF]:
        return
    if load_f64(m + abi.M_DENSITY) != 0.0 or load_f64(m + abi.M_VISCOSITY) != 0.0:
        _warn_once(m, instance, ints, abi.W_FLUID)
        return  # MuJoCo's own fluid model was switched on in this model: never both
    params = _params(m, instance, ints)
    if params.size == 0:
        return
    state = carray(f64_ptr(load_i64(d + abi.D_STATE) + 8 * ints[abi.R_STATEADR]), (abi.NSTATE,))
    current.advance(m, d, state)
    g = abi.S_GM
    mu = -state[abi.S_MU]
    if apply.evaluate(m, d, params, ints, work, state[abi.S_MEAN] + state[g], state[abi.S_MEAN + 1] + state[g + 1],
                      state[abi.S_MEAN + 2] + state[g + 2], mu * state[g], mu * state[g + 1], mu * state[g + 2],
                      1) == 0:
        ints[abi.R_WARNED] = 0  # a force again: a later cause of none is warned anew


@cfunc(types.int32(types.voidptr, types.int32), **_JIT)
def _nstate(m, instance):
    return abi.NSTATE


@cfunc(types.int32(types.voidptr, types.voidptr, types.int32), **_JIT)
def _init(m, d, instance):
    """This data's block, and the instance checked; -1 (MuJoCo's error, after a warning naming the defect)
    refuses the model."""
    mi, di = address(m), address(d)
    adr = data.claim(di, instance)
    if adr == 0:
        warning(native.c_string(_FORMATS[0], _FORMATS[1], _PLAIN), _instance_name(mi, instance),
                native.c_string(_FORMATS[0], _FORMATS[1], _FULL), 0, 0, 0.0)
        return -1
    ints = carray(i64_ptr(adr), (abi.NRESOLVED,))
    source, code, entry = config.resolve(mi, instance, ints)
    if code:
        _refuse(mi, instance, ints, source, code, entry)
        data.release(di, instance)
        return -1
    return 0


@cfunc(types.void(types.voidptr, types.int32), **_JIT)
def _destroy(d, instance):
    data.release(address(d), instance)


@cfunc(types.void(types.voidptr, types.CPointer(types.float64), types.voidptr, types.int32), **_JIT)
def _reset(m, plugin_state, plugin_data, instance):
    # the current; the block keeps what the config resolved to. MuJoCo points plugin_state by the model's
    # plugin_stateadr, which Python may have written since init: bounded again before the write.
    mi = address(m)
    if 0 <= instance < load_i64(mi + abi.M_NPLUGIN) and config.state_fits(mi, instance):
        carray(plugin_state, (abi.NSTATE,))[:] = 0.0


@cfunc(types.void(types.voidptr, types.voidptr, types.int32, types.int32), **_JIT)
def _compute(m, d, instance, capability):
    _apply(address(m), address(d), instance)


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
    for name, fn in (("nstate", _nstate), ("init", _init), ("destroy", _destroy), ("reset", _reset),
                     ("compute", _compute)):
        setattr(plugin, name, fn.address)
    native.LIB.mjp_registerPlugin.restype = ctypes.c_int
    slot = native.LIB.mjp_registerPlugin(ctypes.byref(plugin))
    if slot < 0:
        raise RuntimeError(f"MuJoCo refused to register the plugin '{abi.NAME}'")
    _KEEP.extend([slot, plugin, attributes])
    return slot
