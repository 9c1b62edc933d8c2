"""The check of a packed parameter vector (:func:`packed.pack`) that every engine runs before it reads one.

The plugin reaches vectors from any model file, so nothing in them is trusted: :func:`check_layout` holds the
header and the counts the kernels loop over (strips, fins) to the vector's size, which makes every read of the
kernels in bounds; :func:`check` adds every value's range (:mod:`limits`, the ranges the ``<custom>`` readers
enforce), the added mass's symmetry and definiteness and the damping's sign. Both return an error code (0: valid)
and the entry it is about; :data:`MESSAGES` words each code, and :func:`message` writes the sentence the plugin
hands MuJoCo (:data:`ENTRY_FORMAT`), for a ``ParameterError`` on the Python side.
"""

from __future__ import annotations

import numpy as np

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.model import limits, packed
from auv_mujoco.hydro.model.packed import (
    BODY,
    FIN_SIZE,
    HEALEY_N_ACT,
    HEALEY_N_STRIPS,
    HEALEY_STRIPS,
    KIND,
    KIND_HEALEY,
    KIND_UUVSIM,
    LAYOUT_VERSION,
    LENGTH,
    M_A,
    MAX_ACT,
    N_ACT,
    REST,
    UUV_D,
    UUV_FINS,
    VERSION,
)


def _rows_of(fields):
    """``(what, first entry, count, range)`` per run of consecutive ranged fields alike (the 79 coefficients: one)."""
    rows = []
    for f in fields:
        if f.range is None:
            continue
        at = packed.INDEX[f.name]
        if rows and rows[-1][0] == f.what and rows[-1][3] == f.range and rows[-1][2] != REST \
                and rows[-1][1] + rows[-1][2] == at:
            rows[-1] = (f.what, rows[-1][1], rows[-1][2] + f.count, f.range)
        else:
            rows.append((f.what, at, f.count, f.range))
    return tuple(rows)


#: The vector's checked fields with their ranges, from :mod:`packed`: (what, first entry, count, range).
COMMON, HEALEY, UUVSIM = _rows_of(packed.COMMON), _rows_of(packed.HEALEY), _rows_of(packed.UUVSIM)

#: Codes 1..: the vector's shape, then one per field of COMMON + HEALEY + UUVSIM.
SHAPE = (f"the vector is shorter than its {BODY}-entry header",
         "LENGTH is not the vector's size",
         f"the layout version must be {LAYOUT_VERSION:g}",
         f"the kind must be {KIND_HEALEY:g} (healey1993) or {KIND_UUVSIM:g} (uuvsim)",
         f"N_ACT must be an integer from 1 to {MAX_ACT} ({HEALEY_N_ACT} for healey1993)",
         "the vector's size is not the one its kind, N_ACT and strip count lay out",
         "the added mass M_A must be a symmetric positive semi-definite 6x6 matrix",
         "the forward-speed damping D_fwd must have a diagonal <= 0 (damping, not anti-damping)")
E_SHORT, E_LENGTH, E_VERSION, E_KIND, E_N_ACT, E_LAYOUT, E_ADDED_MASS, E_ANTI_DAMPING = range(1, len(SHAPE) + 1)
FIELDS = COMMON + HEALEY + UUVSIM
MESSAGES = SHAPE + tuple(f"{what} must be {r.text()}" for what, _, _, r in FIELDS)
#: One row per field: first entry, count (REST: to the end), low, high, low_open, integer, error code.
_TABLE = np.array([(start, count, *r, len(SHAPE) + 1 + k) for k, (_, start, count, r) in enumerate(FIELDS)],
                  dtype=np.float64)
_COMMON_ROWS, _HEALEY_ROWS = (0, len(COMMON)), (len(COMMON), len(COMMON) + len(HEALEY))
_UUVSIM_ROWS = (_HEALEY_ROWS[1], len(FIELDS))
E_STRIP_COUNT = len(SHAPE) + 1 + len(COMMON) + [what for what, *_ in HEALEY].index("the crossflow strip count")
#: The sentence of an error: the instance, MESSAGES[code - 1], the vector's name, the entry and its value (the size
#: where the entry is outside the vector).
ENTRY_FORMAT = "auv_mujoco.fossen instance '%s': %s: <numeric> '%s' entry %d = %.10g"

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_JIT)
def check_layout(p):
    """``(code, entry)``: the header, and the size the kind, N_ACT and strip count give, against ``p.size``."""
    n = p.size
    if n < BODY:
        return E_SHORT, n
    if not p[LENGTH] == n:
        return E_LENGTH, LENGTH
    if not p[VERSION] == LAYOUT_VERSION:
        return E_VERSION, VERSION
    kind = p[KIND]
    if not (kind == KIND_HEALEY or kind == KIND_UUVSIM):
        return E_KIND, KIND
    n_act = p[N_ACT]
    if not limits.holds(n_act, 1.0, MAX_ACT, False, True) or (kind == KIND_HEALEY and n_act != HEALEY_N_ACT):
        return E_N_ACT, N_ACT
    if kind == KIND_HEALEY:
        if n <= HEALEY_N_STRIPS:
            return E_LAYOUT, LENGTH
        r = limits.CROSSFLOW_STRIPS
        if not limits.holds(p[HEALEY_N_STRIPS], r[0], r[1], r[2], r[3]):
            return E_STRIP_COUNT, HEALEY_N_STRIPS
        expected = HEALEY_STRIPS + int(p[HEALEY_N_STRIPS])
    else:
        expected = UUV_FINS + FIN_SIZE * (int(n_act) - 1)
    if n != expected:
        return E_LAYOUT, LENGTH
    return 0, 0


@njit(**_JIT)
def _rows(p, first, last):
    for k in range(first, last):
        row = _TABLE[k]
        start, count = int(row[0]), int(row[1])
        end = p.size if count == REST else start + count
        for i in range(start, end):
            if not limits.holds(p[i], row[2], row[3], row[4] != 0.0, row[5] != 0.0):
                return int(row[6]), i
    return 0, 0


@njit(**_JIT)
def check(p):
    """``(code, entry)`` of the first defect of the packed vector ``p`` (1-D float64), or ``(0, 0)``."""
    code, at = check_layout(p)
    if code:
        return code, at
    code, at = _rows(p, _COMMON_ROWS[0], _COMMON_ROWS[1])
    if code:
        return code, at
    healey = p[KIND] == KIND_HEALEY
    first, last = _HEALEY_ROWS if healey else _UUVSIM_ROWS
    code, at = _rows(p, first, last)
    if code:
        return code, at
    if not limits.symmetric_psd(p, M_A):
        return E_ADDED_MASS, M_A
    for i in range(0 if not healey else 6, 6):
        if p[UUV_D + 7 * i] > 0.0:
            return E_ANTI_DAMPING, UUV_D + 7 * i
    return 0, 0


def message(code: int, entry: int, params: np.ndarray, name: str, instance: str = "") -> str:
    """The sentence of error ``code`` at ``entry`` of the vector ``params`` called ``name``, as the plugin words it."""
    value = float(params[entry]) if 0 <= entry < len(params) else float(len(params))
    return ENTRY_FORMAT % (instance, MESSAGES[code - 1], name, entry, value)

