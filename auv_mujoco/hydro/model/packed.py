"""The packed parameter vector every engine reads: its fields, defined once here, the named indices generated from
them, and :func:`pack`, which writes a plant into one by name.

A field is a name, a count of float64 entries (:data:`REST`: to the end of the vector), what it is and its range
(:mod:`limits`; ``None`` for the header's bookkeeping). The vector is the :data:`COMMON` fields, then those of its
kind: :data:`HEALEY` (``KIND_HEALEY``, the NPS AUV) or :data:`UUVSIM` (``KIND_UUVSIM``, the ECA A9). Every field's
first entry is a module constant of the same name (``M_A``, ``HEALEY_Xvv``, ``UUV_FINS``), which the numba kernels
and the Warp functions read, and :func:`pack` places each value by name: a reorder here moves reader and writer
together. The vector's layout is pinned to :data:`LAYOUT_VERSION` by ``tests/test_packed.py``: a model file saved
with the plugin carries its vector, so a change of layout must come with a new version, which every engine checks
(:mod:`param_check`) before it reads one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from auv_mujoco.hydro.model import limits
from auv_mujoco.hydro.model.healey import COEFFICIENT_ORDER, HealeyPlant
from auv_mujoco.hydro.model.uuvsim import UUVSimPlant

KIND_HEALEY, KIND_UUVSIM = 1.0, 2.0
LAYOUT_VERSION = 2.0
MAX_ACT = 8  # controls a plant reads at most (the engines' scratch and Warp's vector type are sized by it)
HEALEY_N_ACT = 5  # rudder, stern planes, two bow planes, propeller
FIN_SIZE = 9  # a fin: position, chord, normal (FRD)
REST = -1  # a field's count: up to the end of the vector


class Field(NamedTuple):
    """``count`` float64 entries named ``name``: ``what`` they are (units, frame), in ``range`` (None: bookkeeping)."""

    name: str
    count: int
    what: str
    range: limits.Range | None = None


COMMON = (
    Field("KIND", 1, "the plant kind"),
    Field("VERSION", 1, "the layout version"),
    Field("N_ACT", 1, "the number of controls the plant reads"),
    Field("LENGTH", 1, "the vector's size"),
    Field("M_A", 36, "the added mass M_A (6x6, FRD)", limits.FINITE),
    Field("B", 1, "the buoyancy B (N)", limits.POSITIVE),
    Field("R_BB", 3, "the centre of buoyancy r_bb (m, FRD)", limits.FINITE),
)
HEALEY = (
    *(Field(f"HEALEY_{c}", 1, "a pre-scaled Healey coefficient", limits.FINITE) for c in COEFFICIENT_ORDER),
    Field("HEALEY_R2CD0", 1, "the propulsion drag gain r2 Cd0", limits.POSITIVE),
    Field("HEALEY_PROP_RATIO", 1, "the propeller speed ratio (m/s per rad/s)", limits.POSITIVE),
    Field("HEALEY_CT_GAIN", 1, "the thrust-coefficient gain", limits.POSITIVE),
    Field("HEALEY_EPS_DEN", 1, "the propeller efficiency's denominator", limits.POSITIVE),
    Field("HEALEY_CF", 1, "the crossflow strip weight rho/2 dx", limits.POSITIVE),
    Field("HEALEY_CF_DRAG", 2, "a crossflow drag (Cdy h, Cdz b)", limits.NON_NEGATIVE),
    Field("HEALEY_RB", 1, "the rigid-body form's 2 m (kg)", limits.NON_NEGATIVE),
    Field("HEALEY_R_BG", 3, "the centre of gravity r_bg (m, FRD)", limits.FINITE),
    Field("HEALEY_N_STRIPS", 1, "the crossflow strip count", limits.CROSSFLOW_STRIPS),
    Field("HEALEY_STRIPS", REST, "a crossflow strip station (m)", limits.FINITE),
)
UUVSIM = (
    Field("UUV_D", 36, "the forward-speed damping D_fwd (6x6, FRD)", limits.FINITE),
    Field("UUV_Q_GAIN", 1, "the fin lift gain rho/2 A", limits.POSITIVE),
    Field("UUV_LIFT_SLOPE", 1, "the fin lift slope (1/rad)", limits.POSITIVE),
    Field("UUV_STALL", 1, "the fin stall angle (rad)", limits.STALL_ANGLE),
    Field("UUV_TAN_STALL", 1, "the tangent of the stall angle", limits.STALL_SLOPE),
    Field("UUV_ROTOR", 1, "the rotor constant (N s^2)", limits.POSITIVE),
    Field("UUV_THRUST_AXIS", 3, "the thrust axis (FRD)", limits.FINITE),
    Field("UUV_THRUST_ARM", 3, "the thrust moment arm (m)", limits.FINITE),
    Field("UUV_FINS", REST, "a fin's position, chord or normal (FRD)", limits.FINITE),
)
KINDS = {KIND_HEALEY: HEALEY, KIND_UUVSIM: UUVSIM}


def _offsets(fields, start):
    out = {}
    for f in fields:
        out[f.name] = start
        if f.count != REST:
            start += f.count
    return out, start


def layout(common=COMMON, kinds=None) -> tuple[dict[str, int], int]:
    """``(INDEX, BODY)`` of these fields: every field's first entry by name (the kinds' fields share the entries from
    ``BODY`` on, the size of the common part and the header every vector has)."""
    index, body = _offsets(common, 0)
    for fields in (kinds or KINDS).values():
        index.update(_offsets(fields, body)[0])
    return index, body


INDEX, BODY = layout()
globals().update(INDEX)  # the named indices: KIND, M_A, HEALEY_Xvv, ..., UUV_FINS


def pack(plant) -> np.ndarray:
    """The parameter vector of ``plant`` (a :class:`HealeyPlant` or :class:`UUVSimPlant`, exactly)."""
    # Exact types: a subclass may override tau_hydro, and the kernels would silently compute the parent's forces.
    if type(plant) is HealeyPlant:
        kind = KIND_HEALEY
        values = {f"HEALEY_{c}": plant._k[c] for c in COEFFICIENT_ORDER}
        values.update(HEALEY_R2CD0=plant._r2Cd0, HEALEY_PROP_RATIO=plant.prop_speed_ratio,
                      HEALEY_CT_GAIN=plant._Ct_gain, HEALEY_EPS_DEN=plant._eps_den, HEALEY_CF=plant._cf[0],
                      HEALEY_CF_DRAG=plant._cf[1:], HEALEY_RB=plant._rb[0], HEALEY_R_BG=plant._rb[1:],
                      HEALEY_N_STRIPS=len(plant._strips), HEALEY_STRIPS=plant._strips)
    elif type(plant) is UUVSimPlant:
        kind = KIND_UUVSIM
        values = dict(UUV_D=plant.D_fwd, UUV_Q_GAIN=plant._q_gain, UUV_LIFT_SLOPE=plant.lift_slope,
                      UUV_STALL=plant.stall_angle, UUV_TAN_STALL=plant._tan_stall, UUV_ROTOR=plant.rotor_constant,
                      UUV_THRUST_AXIS=plant.thrust_axis, UUV_THRUST_ARM=plant.thrust_moment_arm,
                      UUV_FINS=[x for fin in plant.fins for part in fin for x in part])
    else:
        raise TypeError(f"no kernel for plant type {type(plant).__module__}.{type(plant).__qualname__}; "
                        "known: HealeyPlant, UUVSimPlant")
    values.update(KIND=kind, VERSION=LAYOUT_VERSION, N_ACT=len(plant.controls), LENGTH=0.0, M_A=plant.M_A,
                  B=plant.B, R_BB=plant.r_bb)
    fields = COMMON + KINDS[kind]
    if set(values) != {f.name for f in fields}:
        raise AssertionError(f"pack() gives {sorted(values)}, the layout lays out {[f.name for f in fields]}")
    columns = {f.name: np.asarray(values[f.name], dtype=np.float64).ravel() for f in fields}
    wrong = [f"{f.name}: {columns[f.name].size} entries for {f.count}" for f in fields
             if f.count != REST and columns[f.name].size != f.count]
    if wrong:
        raise AssertionError(f"pack() sizes differ from the layout: {wrong}")
    last = fields[-1]
    params = np.empty(INDEX[last.name] + columns[last.name].size)
    for f in fields:
        params[INDEX[f.name]:INDEX[f.name] + columns[f.name].size] = columns[f.name]
    params[INDEX["LENGTH"]] = params.size
    return params


def unpacked(params: np.ndarray) -> dict[str, np.ndarray]:
    """Each field of a vector by name (views), for tests and tools: the inverse of :func:`pack`'s placement."""
    fields = COMMON + KINDS[float(params[INDEX["KIND"]])]
    return {f.name: params[INDEX[f.name]:(params.size if f.count == REST else INDEX[f.name] + f.count)]
            for f in fields}
