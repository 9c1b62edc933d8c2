"""Models with the compiled plugin: whether it can run here, declaring it in an ``MjSpec``, and its Python handle.

:func:`add_plugin` turns a vehicle's spec into one whose every ``MjData`` gets the hydrodynamics from the engine
(``mujoco.rollout``, ``mujoco.batch.Batch``, copies, dm_control). :func:`auv_mujoco.hydro.attach` on such a model
returns a :class:`PluginHydrodynamics`: the same handle as the Python path's, which here only binds the seeded
ocean current to the data and checks inputs. Where numba is missing, disabled (``NUMBA_DISABLE_JIT=1``) or switched
off (``AUV_MUJOCO_PURE_PYTHON=1``), :func:`available` says why, once, and specs stay plain: the Python path runs.
"""

from __future__ import annotations

import functools
import os
import warnings

import mujoco
import numpy as np

from auv_mujoco.hydro import plugin_abi as abi
from auv_mujoco.hydro.params import ParameterError, build_plant, text

PLUGIN = abi.NAME
PARAMS_NUMERIC = "hydro/kernel_params"
INSTANCE = "hydrodynamics"


class CompiledUnavailable(RuntimeWarning):
    """The compiled plugin cannot run in this process; the Python plant runs instead (same forces, slower)."""


@functools.cache
def _engine():
    """The engine module, compiled and registered; or the reason it cannot be (a string)."""
    try:
        import numba
    except ImportError as e:
        return f"numba cannot be imported ({e})"
    if numba.config.DISABLE_JIT:
        return "NUMBA_DISABLE_JIT is set"
    try:
        from auv_mujoco.vehicles import load_model
        model = load_model("nps_auv")
        abi.check_layout(model, mujoco.MjData(model))  # before registering: wrong offsets would corrupt memory
        from auv_mujoco.hydro import engine
        engine.register()
    except Exception as e:  # noqa: BLE001 - any failure means: run the Python path, and say why
        return f"{type(e).__name__}: {e}"
    return engine


def available() -> bool:
    """True when the compiled plugin is registered and not switched off; otherwise warns once
    (:class:`CompiledUnavailable`). ``AUV_MUJOCO_PURE_PYTHON=1`` is read at each call: new scenes then compile plain."""
    if os.environ.get("AUV_MUJOCO_PURE_PYTHON", "") not in ("", "0"):
        _warn_once("AUV_MUJOCO_PURE_PYTHON is set")
        return False
    engine = _engine()
    if isinstance(engine, str):
        _warn_once(engine)
        return False
    return True


@functools.cache
def _warn_once(reason: str) -> None:
    warnings.warn(CompiledUnavailable(f"auv_mujoco: compiled hydrodynamics unavailable ({reason}); "
                                      "using the Python plant"), stacklevel=3)


def add_plugin(spec: mujoco.MjSpec) -> bool:
    """Declare ``auv_mujoco.fossen`` in ``spec`` (a vehicle scene), in place; False (spec untouched) when the
    compiled plugin is unavailable here.

    The plant is built from the spec's ``<custom>`` parameters and kinematics and stored, packed, as the
    ``<numeric>`` :data:`PARAMS_NUMERIC`; the instance's config names the hull, the controls and that numeric.
    MuJoCo's fluid model, the buoyancy ``gravcomp`` and the plain-MuJoCo thrust gain are switched off in the spec,
    as :func:`auv_mujoco.hydro.attach` does at run time on a plain model.
    """
    if has_plugin_spec(spec):
        raise ValueError(f"this spec already declares the plugin '{PLUGIN}'")
    if not available():
        return False
    from auv_mujoco.hydro import kernels
    model = spec.compile()
    body = text(model, "hydro/body")
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise ParameterError(f"'hydro/body' names body '{body}', which the model does not have")
    plant, actuator_ids = build_plant(model, body_id)
    controls = text(model, "hydro/controls").split()
    spec.add_numeric(name=PARAMS_NUMERIC, data=kernels.pack(plant).tolist())
    spec.activate_plugin(PLUGIN)
    instance = spec.add_plugin(name=INSTANCE, plugin_name=PLUGIN, active=True)
    instance.config = {"body": body, "controls": " ".join(controls), "params": PARAMS_NUMERIC}
    spec.body(body).plugin = instance
    spec.option.density = 0.0
    spec.option.viscosity = 0.0
    hull = spec.body(body)
    for b in [hull, *hull.find_all("body")]:  # the hull's subtree, named or not
        b.gravcomp = 0.0
    for a in actuator_ids:
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE:
            spec.actuator(model.actuator(a).name).gainprm = [0.0] * mujoco.mjNGAIN
    return True


def has_plugin_spec(spec: mujoco.MjSpec) -> bool:
    return any(p.plugin_name == PLUGIN for p in spec.plugins)


def instance(model: mujoco.MjModel) -> int:
    """Index of the model's ``auv_mujoco.fossen`` instance, or -1 (a plain model)."""
    if model.nplugin == 0 or isinstance(_engine(), str):
        return -1
    slot = _engine().register()
    hits = np.flatnonzero(model.plugin == slot)
    if len(hits) > 1:
        raise ParameterError(f"the model declares '{PLUGIN}' {len(hits)} times; one vehicle per model")
    return int(hits[0]) if len(hits) else -1


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """``spec`` compiled with the plugin where it is available, plain otherwise (tasks build their scenes so)."""
    if not has_plugin_spec(spec):
        add_plugin(spec)
    return spec.compile()
