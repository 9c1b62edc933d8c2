"""Build a plant from the model's ``<custom>`` block, the single source of truth for hydrodynamic parameters.

Conventions (also in each model README): names start with ``hydro/``; positions are in the hull body's MuJoCo
frame (FLU, metres, from the body origin CO); coefficient matrices are in Fossen's FRD frame as published.
Fin and thruster geometry is read from the MJCF kinematics (fin body frames, thruster site), not duplicated.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from auv_mujoco.hydro.fossen import T3
from auv_mujoco.hydro.healey import COEFFICIENTS, CONSTANTS, HealeyPlant
from auv_mujoco.hydro.uuvsim import UUVSimPlant

_REQUIRED = object()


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
    """The ``<numeric>`` called ``name`` with exactly ``size`` finite values (a float when ``size`` is 1)."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        raise ParameterError(f"model has no <custom><numeric name='{name}'> parameter")
    adr, n = model.numeric_adr[i], model.numeric_size[i]
    data = np.array(model.numeric_data[adr:adr + n], dtype=float)
    if n != size:
        raise ParameterError(f"<custom> parameter '{name}' has {n} values, expected {size}")
    if not np.all(np.isfinite(data)):
        raise ParameterError(f"<custom> parameter '{name}' has non-finite values: {data.tolist()}")
    return float(data[0]) if size == 1 else data


def _ranged(model, name, low=0.0, high=math.inf, low_open=True, integer=False):
    """Scalar ``name`` in ``(low, high]`` (``[low, high]`` when not ``low_open``), an integer if asked; the error
    names the parameter, its value and the allowed range."""
    value = numeric(model, name)
    ok = (low < value if low_open else low <= value) and value <= high
    if integer:
        ok = ok and math.isclose(value, round(value))
    if not ok:
        what = "an integer" if integer else "a number"
        allowed = f"{what} {'>' if low_open else '>='} {low:g}" + ("" if high == math.inf else f" and <= {high:g}")
        raise ParameterError(f"<custom> parameter '{name}' must be {allowed}, got {value:.10g}")
    return int(round(value)) if integer else value


def _positive(model, name):
    return _ranged(model, name)


def _matrix6(model, name, symmetric=False, damping=False):
    """6x6 matrix; ``symmetric``: symmetric positive semi-definite (an added mass); ``damping``: no positive
    diagonal entry (``tau_D = |u_r| D nu_r``, so a positive ``D_ii`` feeds energy into its own DOF)."""
    A = numeric(model, name, 36).reshape(6, 6)
    if symmetric and (not np.allclose(A, A.T, atol=1e-9 * max(1.0, np.abs(A).max()))
                      or np.linalg.eigvalsh(A).min() < -1e-9):
        raise ParameterError(f"<custom> parameter '{name}' must be a symmetric positive semi-definite 6x6 matrix")
    if damping and np.any(np.diag(A) > 0):
        raise ParameterError(f"<custom> parameter '{name}' must have a diagonal <= 0 (damping, not anti-damping), "
                             f"got diagonal {np.diag(A).tolist()}")
    return A


def _id(model, obj, name, what):
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ParameterError(f"'hydro/controls' names {what} '{name}', which the model does not have")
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


#: Allowed range of each Healey constant (keyword arguments of :func:`_ranged`; default: > 0). Drag coefficients
#: may be 0 (no drag); the crossflow integral needs two stations and more than 1000 only costs time (1e8 hung).
_HEALEY_RANGES = {
    "Cdy": dict(low_open=False),
    "Cdz": dict(low_open=False),
    "crossflow_strips": dict(low=2, high=1000, low_open=False, integer=True),
}


def build_plant(model: mujoco.MjModel, body_id: int):
    """Plant named by ``hydro/model`` (``uuvsim`` or ``healey1993``) with its parameters from ``model``."""
    kind = text(model, "hydro/model")
    controls = text(model, "hydro/controls").split()
    g = float(np.linalg.norm(model.opt.gravity))
    rho = _positive(model, "hydro/rho")
    r_bb = T3 @ numeric(model, "hydro/cob", 3)
    act_ids = [_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, c, "actuator") for c in controls]
    if kind == "uuvsim":
        fins = [_fin_geometry(model, body_id, a) for a in act_ids[:-1]]
        axis, pos = _thruster_geometry(model, act_ids[-1])
        plant = UUVSimPlant(
            M_A=_matrix6(model, "hydro/added_mass", symmetric=True),
            D_fwd=_matrix6(model, "hydro/damping_forward_speed", damping=True),
            buoyancy=rho * g * _positive(model, "hydro/volume"), r_bb=r_bb, rho=rho, fins=fins,
            fin_area=_positive(model, "hydro/fin_area"), lift_slope=_positive(model, "hydro/fin_lift_slope"),
            # the angle of attack is folded into [-pi/2, pi/2] (a plate has no leading edge)
            stall_angle=_ranged(model, "hydro/fin_stall_angle", high=0.5 * math.pi),
            # positive: a positive rotor command thrusts along the site's x (README "Frames and signs")
            rotor_constant=_positive(model, "hydro/rotor_constant"), thrust_axis=axis, thrust_pos=pos,
            controls=controls)
    elif kind == "healey1993":
        # The coefficients' signs carry the physics (and differ between vehicles): finite is all we can ask.
        coeffs = {k: numeric(model, f"hydro/coef/{k}") for k in COEFFICIENTS}
        consts = {k: _ranged(model, f"hydro/{k}", **_HEALEY_RANGES.get(k, {})) for k in CONSTANTS if k != "rho"}
        plant = HealeyPlant(coeffs=coeffs, rho=rho, buoyancy=_positive(model, "hydro/buoyancy"), r_bb=r_bb,
                            controls=controls, **consts)
    else:
        raise ParameterError(f"unknown hydro/model '{kind}'; valid: uuvsim, healey1993")
    if len(act_ids) != len(plant.controls):
        raise ParameterError(f"'hydro/controls' must name {len(plant.controls)} actuators")
    for a, name in zip(act_ids, controls):
        if model.actuator_actadr[a] < 0:
            raise ParameterError(f"actuator '{name}' needs first-order dynamics (dyntype='filterexact')")
    return plant, act_ids
