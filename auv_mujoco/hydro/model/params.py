"""Build a plant from the model's ``<custom>`` block, the single source of truth for hydrodynamic parameters.

Conventions (also in each model README): a vehicle's names are :func:`name` ``(key, prefix)`` =
``<prefix>hydro_<key>`` (PyMJCF identifiers: no ``/`` of their own; ``prefix`` is what an attachment put before
them, e.g. ``auv1/``), and the names in its texts' data (hull, actuators) are relative to that prefix too;
positions are in the hull body's MuJoCo frame (FLU, metres, from the body origin CO); coefficient matrices are in
Fossen's FRD frame as published. Fin and thruster geometry is read from the MJCF kinematics (fin body frames,
thruster site), not duplicated.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from auv_mujoco.hydro.model import limits, packed, param_check
from auv_mujoco.hydro.model.fossen import T3
from auv_mujoco.hydro.model.healey import COEFFICIENTS, CONSTANTS, HealeyPlant
from auv_mujoco.hydro.model.uuvsim import UUVSimPlant
from auv_mujoco.vehicles import RIGID_BODY_FORMS

_REQUIRED = object()
#: Every custom name is ``<vehicle prefix>hydro_<key>``. Models written before the rename used ``hydro/<key>``
#: (``hydro/coef/X``), which PyMJCF refuses: it reserves ``/`` for attachment prefixes.
PREFIX = "hydro_"
OLD_PREFIX = "hydro/"


class ParameterError(ValueError):
    """A ``<custom>`` hydrodynamic parameter is missing or malformed."""


def text(model: mujoco.MjModel, name: str, default=_REQUIRED) -> str:
    """The ``<custom><text>`` called ``name``: the one reader of MJCF text parameters (hydrodynamics, sensors,
    overlay). A missing one returns ``default`` when given, else raises :class:`ParameterError`."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        if default is not _REQUIRED:
            return default
        raise ParameterError(f"model has no <custom><text name='{name}'> parameter")
    adr, size = model.text_adr[i], model.text_size[i]
    return bytes(model.text_data[adr:adr + size]).split(b"\0", 1)[0].decode()


def numeric(model: mujoco.MjModel, name: str, size: int = 1):
    """The ``<numeric>`` called ``name`` with exactly ``size`` values, each finite and at most
    :data:`limits.MAX_MAGNITUDE` in size (a float when ``size`` is 1)."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        raise ParameterError(f"model has no <custom><numeric name='{name}'> parameter")
    adr, n = model.numeric_adr[i], model.numeric_size[i]
    data = np.array(model.numeric_data[adr:adr + n], dtype=float)
    if n != size:
        raise ParameterError(f"<custom> parameter '{name}' has {n} values, expected {size}")
    if not np.all(np.abs(data) <= limits.MAX_MAGNITUDE):
        raise ParameterError(f"<custom> parameter '{name}' must hold {limits.FINITE.text()}, got {data.tolist()}")
    return float(data[0]) if size == 1 else data


def custom_name(key: str, prefix: str = "") -> str:
    """The ``<custom>`` name of parameter ``key`` (``"body"``, ``"coef_Xuu"``) of the vehicle under ``prefix``."""
    return f"{prefix}{PREFIX}{key}"


def _text_names(model):
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i) or "" for i in range(model.ntext)]


def vehicle_prefixes(model: mujoco.MjModel) -> list[str]:
    """The prefix of every vehicle in ``model`` (one per ``<text>`` named ``<prefix>hydro_model``), in model order:
    ``[""]`` for a shipped vehicle, ``["auv1/", "auv2/"]`` for two attached with PyMJCF."""
    tail = custom_name("model")
    return [t[:-len(tail)] for t in _text_names(model) if t.endswith(tail)]


def vehicle_prefix(model: mujoco.MjModel, prefix: str | None = None) -> str:
    """``prefix`` checked against :func:`vehicle_prefixes` (None: the model's only vehicle); a ParameterError
    names what was found, and the rename when the model still has the old ``hydro/`` names."""
    found = vehicle_prefixes(model)
    old = [t for t in _text_names(model) if t.endswith(OLD_PREFIX + "model")]
    if prefix is None and len(found) == 1:
        return found[0]
    if prefix is not None and prefix in found:
        return prefix
    if old:
        raise ParameterError(f"the model's <custom> names have the old form ('{old[0]}'): they were renamed "
                             f"'{OLD_PREFIX}KEY' -> '{PREFIX}KEY' and '{OLD_PREFIX}coef/X' -> '{PREFIX}coef_X', "
                             "because PyMJCF identifiers cannot contain '/'; rename them in the MJCF")
    wanted = f"no vehicle with prefix '{prefix}'" if prefix is not None else "no single vehicle"
    raise ParameterError(f"the model has {wanted}: its vehicles (texts named '<prefix>{custom_name('model')}') "
                         f"have prefixes {found}; pass one as prefix=")


class Hull(NamedTuple):
    """Where a vehicle's forces go: its hull body, the body with the free joint moving it, and that joint's dofs."""

    body_id: int
    free_id: int
    dof: int


def hull(model: mujoco.MjModel, prefix: str = "") -> Hull:
    """The hull named by ``hydro_body`` (under ``prefix``) and its free body: the hull itself, or the body it is
    welded to (PyMJCF puts the free joint on the attachment frame) when their frames coincide."""
    key = custom_name("body", prefix)
    body = prefix + text(model, key)
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise ParameterError(f"'{key}' names body '{body}', which the model does not have")
    free = body_id
    while model.body_jntnum[free] == 0 and model.body_parentid[free] > 0:
        pos, quat = model.body_pos[free], model.body_quat[free]
        # the forces are applied at the free body's origin in its axes: the hull's frame must be that frame
        if np.abs(pos).max() > 1e-9 or np.abs(quat[1:]).max() > 1e-9:
            parent = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.body_parentid[free])
            raise ParameterError(f"hull body '{body}' has no joint and body '{model.body(free).name}' is offset "
                                 f"from its parent '{parent}' by pos {pos.tolist()} m, quat {quat.tolist()}: the "
                                 "hull frame must coincide with its free body's (attach it at the frame's origin)")
        free = int(model.body_parentid[free])
    jnt = model.body_jntadr[free]
    if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
        raise ParameterError(f"hull body '{body}' must have a free joint as its first joint, or be welded at zero "
                             "offset to a body that has one")
    return Hull(body_id, free, int(model.jnt_dofadr[jnt]))


def subtree(model: mujoco.MjModel, body_id: int) -> list[int]:
    """The body ids of ``body_id``'s subtree: bodies are numbered depth first, so it runs up to the next body whose
    parent precedes it."""
    end = next((b for b in range(body_id + 1, model.nbody) if model.body_parentid[b] < body_id), model.nbody)
    return list(range(body_id, end))


def _ranged(model, name, allowed: limits.Range = limits.POSITIVE):
    """Scalar ``name`` in the range ``allowed`` (:mod:`limits`, which the plugin's check of its packed vector
    shares); the error names the parameter, its value and the range."""
    value = numeric(model, name)
    if not allowed.holds(value):
        raise ParameterError(f"<custom> parameter '{name}' must be {allowed.text()}, got {value:.10g}")
    return int(round(value)) if allowed.integer else value


def _matrix6(model, name, symmetric=False, damping=False):
    """6x6 matrix; ``symmetric``: symmetric positive semi-definite (an added mass); ``damping``: no positive
    diagonal entry (``tau_D = |u_r| D nu_r``, so a positive ``D_ii`` feeds energy into its own DOF)."""
    A = numeric(model, name, 36).reshape(6, 6)
    if symmetric and not limits.symmetric_psd(A.ravel(), 0):
        raise ParameterError(f"<custom> parameter '{name}' must be a symmetric positive semi-definite 6x6 matrix")
    if damping and np.any(np.diag(A) > 0):
        raise ParameterError(f"<custom> parameter '{name}' must have a diagonal <= 0 (damping, not anti-damping), "
                             f"got diagonal {np.diag(A).tolist()}")
    return A


def _id(model, obj, name, what, key):
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ParameterError(f"'{key}' names {what} '{name}', which the model does not have")
    return i


def _frame(pos, quat):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return np.asarray(pos, dtype=float), R.reshape(3, 3)


def _fin_geometry(model, body_id, actuator_id):
    """(position, chord, normal) in FRD of the fin body moved by this actuator's hinge joint."""
    if model.actuator_trntype[actuator_id] != mujoco.mjtTrn.mjTRN_JOINT:
        raise ParameterError(f"fin actuator {actuator_id} must drive a hinge joint")
    fin_body = model.jnt_bodyid[model.actuator_trnid[actuator_id, 0]]
    if model.body_parentid[fin_body] != body_id:
        raise ParameterError("fin bodies must be children of the hull body")
    p, R = _frame(model.body_pos[fin_body], model.body_quat[fin_body])
    return T3 @ p, T3 @ R[:, 0], T3 @ R[:, 1]


def _thruster_geometry(model, actuator_id):
    """(axis, position) in FRD of a site-transmission thruster (gear 1 0 0 0 0 0: along the site's x)."""
    if model.actuator_trntype[actuator_id] != mujoco.mjtTrn.mjTRN_SITE:
        raise ParameterError("the thruster actuator must use a site transmission")
    site = model.actuator_trnid[actuator_id, 0]
    p, R = _frame(model.site_pos[site], model.site_quat[site])
    return T3 @ R[:, 0], T3 @ p


#: Allowed range of each Healey constant (default: positive): drag coefficients may be 0 (no drag).
_HEALEY_RANGES = {"Cdy": limits.NON_NEGATIVE, "Cdz": limits.NON_NEGATIVE, "crossflow_strips": limits.CROSSFLOW_STRIPS}


def _mass_properties(model: mujoco.MjModel, body_id: int):
    """Mass (kg) of the hull's subtree and its centre of gravity ``r_bg`` (m, FRD, from CO) at ``qpos0``."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    R = data.xmat[body_id].reshape(3, 3)
    r_bg = T3 @ (R.T @ (data.subtree_com[body_id] - data.xpos[body_id]))
    return float(model.body_subtreemass[body_id]), tuple(float(x) for x in r_bg)


def build_plant(model: mujoco.MjModel, body_id: int, prefix: str = ""):
    """Plant named by ``hydro_model`` (``uuvsim`` or ``healey1993``) with its parameters from ``model``, for the
    vehicle under ``prefix`` (:func:`vehicle_prefix`) whose hull is ``body_id``; and its actuators' ids."""
    def key(k):
        return custom_name(k, prefix)

    kind = text(model, key("model"))
    controls = text(model, key("controls")).split()
    g = float(np.linalg.norm(model.opt.gravity))
    rho = _ranged(model, key("rho"))
    r_bb = T3 @ numeric(model, key("cob"), 3)
    act_ids = [_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, prefix + c, "actuator", key("controls")) for c in controls]
    if kind == "uuvsim":
        fins = [_fin_geometry(model, body_id, a) for a in act_ids[:-1]]
        axis, pos = _thruster_geometry(model, act_ids[-1])
        plant = UUVSimPlant(
            M_A=_matrix6(model, key("added_mass"), symmetric=True),
            D_fwd=_matrix6(model, key("damping_forward_speed"), damping=True),
            buoyancy=rho * g * _ranged(model, key("volume")), r_bb=r_bb, rho=rho, fins=fins,
            fin_area=_ranged(model, key("fin_area")), lift_slope=_ranged(model, key("fin_lift_slope")),
            stall_angle=_ranged(model, key("fin_stall_angle"), limits.STALL_ANGLE),
            # positive: a positive rotor command thrusts along the site's x (README "Frames and signs")
            rotor_constant=_ranged(model, key("rotor_constant")), thrust_axis=axis, thrust_pos=pos,
            controls=controls)
    elif kind == "healey1993":
        # The coefficients' signs carry the physics (and differ between vehicles): finite is all we can ask.
        coeffs = {k: numeric(model, key(f"coef_{k}")) for k in COEFFICIENTS}
        consts = {k: _ranged(model, key(k), _HEALEY_RANGES.get(k, limits.POSITIVE)) for k in CONSTANTS if k != "rho"}
        form = text(model, key("rigid_body_form"), default="standard")
        if form not in RIGID_BODY_FORMS:
            raise ParameterError(f"'{key('rigid_body_form')}' is '{form}'; valid: {', '.join(RIGID_BODY_FORMS)}")
        mass, r_bg = _mass_properties(model, body_id) if form == "mss" else (0.0, (0.0, 0.0, 0.0))
        plant = HealeyPlant(coeffs=coeffs, rho=rho, buoyancy=_ranged(model, key("buoyancy")), r_bb=r_bb,
                            controls=controls, rigid_body_form=form, mass=mass, r_bg=r_bg, **consts)
    else:
        raise ParameterError(f"unknown {key('model')} '{kind}'; valid: uuvsim, healey1993")
    if len(act_ids) != len(plant.controls):
        raise ParameterError(f"'{key('controls')}' must name {len(plant.controls)} actuators")
    for a, name in zip(act_ids, controls):
        if model.actuator_actadr[a] < 0:
            raise ParameterError(f"actuator '{prefix}{name}' needs first-order dynamics (dyntype='filterexact')")
    vector = packed.pack(plant)  # what the plugin checks, derived values included: both paths refuse alike
    code, entry = param_check.check(vector)
    if code:
        raise ParameterError(f"the <custom> parameters of vehicle '{prefix}' give a plant the plugin refuses: "
                             + param_check.message(code, entry, vector, "packed parameters"))
    return plant, act_ids
