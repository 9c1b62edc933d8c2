"""The plugin instance's config checked against its model and resolved into its ``plugin_data`` block, at ``init``.

:func:`resolve` reads the config's names (``body``, ``controls``, ``params``) within the model's attribute table,
and refuses, with a code that :data:`MESSAGES` words: a body that is not the free body of the hull the instance is
attached to (the hull, or the body it is welded to at zero offset), a second instance on that body, an actuator
without an activation state, a control count other than the parameters' ``N_ACT``, a parameter vector that fails
:func:`param_check.check`, and anything that would put a later read out of bounds. Every address it stores is
bounded by the array it indexes, so :mod:`engine` reads only what was checked.
"""

from __future__ import annotations

import mujoco
from numba import carray

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.model import param_check
from auv_mujoco.hydro.model.packed import N_ACT
from auv_mujoco.hydro.plugin import abi
from auv_mujoco.hydro.plugin.native import (
    address_of,
    element_f64,
    element_i32,
    f64_ptr,
    i64_ptr,
    load_i64,
    load_u8,
    mj_name2id,
    u8_ptr,
)

_OBJ_BODY, _OBJ_ACTUATOR, _OBJ_NUMERIC = (int(mujoco.mjtObj.mjOBJ_BODY), int(mujoco.mjtObj.mjOBJ_ACTUATOR),
                                          int(mujoco.mjtObj.mjOBJ_NUMERIC))
_JNT_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
BODY, CONTROLS, PARAMS = 0, 1, 2  # the values of the config, in abi.ATTRIBUTES order

MESSAGES = (
    "its config lies outside the model's table of plugin attributes",
    "its plugin state lies outside the model's plugin state",
    f"a config name is longer than {abi.WORD_BYTES // 2 - 1} characters",
    "config 'body' names no body of the model",
    "config 'body' names a body whose first joint is not a free joint",
    "it is attached to no body: the hull needs <plugin instance=\"...\"/>",
    "it is attached to more than one body",
    "config 'body' is not the free body of the hull the instance is attached to (the hull, or the body it is welded "
    "to at zero offset)",
    "another auv_mujoco.fossen instance serves the same body",
    "config 'params' names no <numeric> of the model",
    "config 'controls' names no actuator",
    f"config 'controls' names more than {abi.MAX_ACT} actuators",
    "config 'controls' names an actuator the model does not have",
    "config 'controls' names an actuator without an activation state (it needs dyntype='filterexact')",
    "config 'controls' names a different number of actuators than its parameters' N_ACT",
    "the body's 6x6 block of the mass matrix is not in the model's sparsity pattern",
)
(C_ATTR, C_STATE, C_LONG, C_BODY, C_FREE, C_UNATTACHED, C_MULTI, C_NOT_HULL, C_SHARED, C_PARAMS, C_NO_CONTROLS,
 C_MANY_CONTROLS, C_CONTROL, C_STATELESS, C_COUNT, C_BLOCK) = range(1, len(MESSAGES) + 1)
#: The sentence of a config error: the instance, MESSAGES[code - 1] and the name it is about.
NAME_FORMAT = "auv_mujoco.fossen instance '%s': %s: '%s'"
#: Where the result of :func:`resolve` came from: the config (codes of MESSAGES) or the parameters (param_check's).
FROM_CONFIG, FROM_PARAMS = 1, 2

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_JIT)
def _size(m, field):
    return load_i64(m + field)


@njit(**_JIT)
def _value(m, instance, k):
    """``(start, end)`` byte offsets in ``plugin_attr`` of config value ``k`` (NUL at ``end``), or ``(-1, -1)``
    when it runs past the table."""
    n = _size(m, abi.M_NPLUGINATTR)
    attr = load_i64(m + abi.M_ATTR)
    i = element_i32(m, abi.M_ATTRADR, instance)
    if i < 0:
        return -1, -1
    for _ in range(k + 1):
        start = i
        while i < n and load_u8(attr + i) != 0:
            i += 1
        if i >= n:
            return -1, -1
        i += 1
    return start, i - 1


@njit(**_JIT)
def _copy_word(m, start, end, word):
    """Bytes ``[start, end)`` of ``plugin_attr`` into ``word``, NUL-terminated; False when too long (``word`` then
    holds its beginning, for the message)."""
    attr = load_i64(m + abi.M_ATTR)
    n = min(end - start, word.size - 1)
    for i in range(n):
        word[i] = load_u8(attr + start + i)
    word[n] = 0
    return end - start < word.size


@njit(**_JIT)
def _name_id(m, instance, k, obj, word):
    """``(id, code)``: the object named by config value ``k`` (-1 if none), and 0 or the code of a bad value."""
    start, end = _value(m, instance, k)
    if start < 0:
        return -1, C_ATTR
    if not _copy_word(m, start, end, word):
        return -1, C_LONG
    return mj_name2id(m, obj, address_of(word)), 0


@njit(**_JIT)
def _free_body(m, b):
    """The body with the free joint that moves body ``b``: ``b``, or the body it is welded to at zero offset
    (PyMJCF's attachment frame), as :func:`params.hull`; -1 when there is none."""
    while element_i32(m, abi.M_BODY_JNTNUM, b) == 0 and element_i32(m, abi.M_BODY_PARENTID, b) > 0:
        for i in range(3):
            if abs(element_f64(m, abi.M_BODY_POS, 3 * b + i)) > 1e-9 or abs(
                    element_f64(m, abi.M_BODY_QUAT, 4 * b + 1 + i)) > 1e-9:
                return -1
        parent = element_i32(m, abi.M_BODY_PARENTID, b)
        if parent >= b:  # MuJoCo numbers parents first: anything else was written into the model, not compiled
            return -1
        b = parent
    return b if _free_joint(m, b) else -1


@njit(**_JIT)
def _free_joint(m, b):
    """Body ``b``'s first joint is a free joint."""
    j = element_i32(m, abi.M_BODY_JNTADR, b)
    return element_i32(m, abi.M_BODY_JNTNUM, b) >= 1 and 0 <= j < _size(m, abi.M_NJNT) and element_i32(
        m, abi.M_JNT_TYPE, j) == _JNT_FREE


@njit(**_JIT)
def _body(m, instance, word, ints):
    """The config's body, checked to be this instance's hull and served by no other instance: 0 or a code."""
    body, code = _name_id(m, instance, BODY, _OBJ_BODY, word)
    if code or body < 0:
        return code or C_BODY
    if not _free_joint(m, body):
        return C_FREE
    attached = -1
    for b in range(_size(m, abi.M_NBODY)):
        if element_i32(m, abi.M_BODY_PLUGIN, b) == instance:
            if attached >= 0:
                return C_MULTI
            attached = b
    if attached < 0:
        return C_UNATTACHED
    if _free_body(m, attached) != body:
        return C_NOT_HULL
    slot = element_i32(m, abi.M_PLUGIN, instance)
    other = carray(u8_ptr(address_of(word) + word.size), (word.size,))  # the second half of the block's word space
    for j in range(_size(m, abi.M_NPLUGIN)):
        if j != instance and element_i32(m, abi.M_PLUGIN, j) == slot and _name_id(m, j, BODY, _OBJ_BODY,
                                                                                     other)[0] == body:
            return C_SHARED
    dof = element_i32(m, abi.M_JNT_DOFADR, element_i32(m, abi.M_BODY_JNTADR, body))
    if dof < 0 or dof + 6 > _size(m, abi.M_NV):
        return C_BLOCK
    ints[abi.R_BODY], ints[abi.R_DOF] = body, dof
    return 0


@njit(**_JIT)
def _params(m, instance, word, ints):
    """The parameter vector named by the config: ``(source, code, entry)`` of its first defect, or zeros."""
    numeric, code = _name_id(m, instance, PARAMS, _OBJ_NUMERIC, word)
    if code or numeric < 0:
        return FROM_CONFIG, code or C_PARAMS, 0
    adr, n = element_i32(m, abi.M_NUMADR, numeric), element_i32(m, abi.M_NUMSIZE, numeric)
    if adr < 0 or n < 0 or adr + n > _size(m, abi.M_NNUMERICDATA):
        return FROM_CONFIG, C_PARAMS, 0
    ints[abi.R_NUMERIC] = numeric
    code, entry = param_check.check(carray(f64_ptr(load_i64(m + abi.M_NUMDATA) + 8 * adr), (n,)))
    ints[abi.R_PARAMS_ADR], ints[abi.R_PARAMS_SIZE], ints[abi.R_PARAMS_OK] = adr, n, int(code == 0)
    ints[abi.R_PARAMS_DIGEST] = digest(m, adr, n)
    return (FROM_PARAMS if code else 0), code, entry


@njit(**_JIT)
def digest(m, adr, n):
    """A Fletcher-style sum of the words of ``numeric_data[adr:adr + n]`` and of ``adr`` and ``n``: any write to the
    vector changes it (two running sums, wrapping: a change of one word, or two swapped, always does)."""
    words = carray(i64_ptr(load_i64(m + abi.M_NUMDATA) + 8 * adr), (n,))
    a, b = n + 1, adr
    for i in range(n):
        a += words[i]
        b += a
    return a ^ (b << 1)


@njit(**_JIT)
def params_name(m, instance, word):
    """The config's ``params`` name copied into ``word`` (for a message)."""
    _name_id(m, instance, PARAMS, _OBJ_NUMERIC, word)


@njit(**_JIT)
def _controls(m, instance, word, ints, n_act):
    """The config's actuators resolved to act addresses: 0 or a code (the offending name left in ``word``)."""
    start, end = _value(m, instance, CONTROLS)
    if start < 0:
        return C_ATTR
    count, i = 0, start
    while i < end:
        while i < end and load_u8(load_i64(m + abi.M_ATTR) + i) == 32:
            i += 1
        if i == end:
            break
        j = i
        while j < end and load_u8(load_i64(m + abi.M_ATTR) + j) != 32:
            j += 1
        if not _copy_word(m, i, j, word):
            return C_LONG
        if count == abi.MAX_ACT:
            return C_MANY_CONTROLS
        a = mj_name2id(m, _OBJ_ACTUATOR, address_of(word))
        if a < 0:
            return C_CONTROL
        adr = element_i32(m, abi.M_ACTADR, a)
        if adr < 0 or adr >= _size(m, abi.M_NA):
            return C_STATELESS
        ints[abi.R_ACT + count] = adr
        count += 1
        i = j
    word[0] = 0
    if count == 0:
        return C_NO_CONTROLS
    if count != n_act:
        return C_COUNT
    ints[abi.R_NACT] = count
    return 0


@njit(**_JIT)
def _mass_block(m, dof, ints):
    """Addresses in ``d->M`` of the 21 lower-triangular entries of the hull's 6x6 block: 0 or C_BLOCK."""
    nC, k = _size(m, abi.M_NC), 0
    for r in range(6):
        adr, nnz = element_i32(m, abi.M_ROWADR, dof + r), element_i32(m, abi.M_ROWNNZ, dof + r)
        if adr < 0 or nnz < 0 or adr + nnz > nC:
            return C_BLOCK
        for c in range(r + 1):
            found = -1
            for e in range(nnz):
                if element_i32(m, abi.M_COLIND, adr + e) == dof + c:
                    found = adr + e
            if found < 0:
                return C_BLOCK
            ints[abi.R_MADR + k] = found
            k += 1
    return 0


@njit(**_JIT)
def resolve(m, instance, ints):
    """Check instance ``instance`` of model ``m`` and resolve it into ``ints`` (the block's int64 part):
    ``(source, code, entry)``, all 0 when valid. Marks the block with the model it was checked against."""
    ints[abi.R_MODEL], ints[abi.R_SIGNATURE] = m, load_i64(m + abi.M_SIGNATURE)
    ints[abi.R_STATUS] = 0
    word = carray(u8_ptr(address_of(ints) + 8 * abi.R_WORD), (abi.WORD_BYTES // 2,))
    word[0] = 0
    source, code, entry = FROM_CONFIG, 0, 0
    if instance < 0 or instance >= _size(m, abi.M_NPLUGIN):
        code = C_ATTR
    elif not state_fits(m, instance):
        code = C_STATE
    else:
        ints[abi.R_STATEADR] = element_i32(m, abi.M_STATEADR, instance)
    if not code:
        code = _body(m, instance, word, ints)
    if not code:
        source, code, entry = _params(m, instance, word, ints)
    if not code:
        numeric = ints[abi.R_NUMERIC]
        n_act = load_f64_entry(m, numeric, N_ACT)
        code = _controls(m, instance, word, ints, n_act)
    if not code:
        code = _mass_block(m, ints[abi.R_DOF], ints)
    ints[abi.R_STATUS] = -(1000 * source + code) if code else 1
    return (source if code else 0), code, entry


@njit(**_JIT)
def state_fits(m, instance):
    """The instance's ``plugin_state`` (abi.NSTATE numbers at ``plugin_stateadr``) lies in the model's."""
    adr = element_i32(m, abi.M_STATEADR, instance)
    return 0 <= adr and adr + abi.NSTATE <= _size(m, abi.M_NPLUGINSTATE)


@njit(**_JIT)
def load_f64_entry(m, numeric, k):
    """Entry ``k`` of ``<numeric>`` ``numeric`` (checked to exist)."""
    return element_f64(m, abi.M_NUMDATA, element_i32(m, abi.M_NUMADR, numeric) + k)
