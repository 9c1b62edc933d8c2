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

from auv_mujoco import vehicles
from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.params import (
    ParameterError,
    build_plant,
    custom_name,
    hull,
    vehicle_prefix,
    vehicle_prefixes,
)
from auv_mujoco.hydro.plugin import abi

PLUGIN = abi.NAME
#: The packed plant of the vehicle under prefix ``p`` is the ``<numeric>`` ``custom_name(PARAMS_KEY, p)``.
PARAMS_KEY = "kernel_params"
INSTANCE = "hydrodynamics"  # the instance of the vehicle under prefix ``p`` is named ``p + INSTANCE``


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
        from auv_mujoco.hydro.plugin import engine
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


def add_plugin(spec: mujoco.MjSpec, prefix: str | None = None) -> bool:
    """Declare ``auv_mujoco.fossen`` in ``spec`` (a scene with one or more vehicles), in place, one instance per
    vehicle: the one under ``prefix``, or (None) every vehicle in the spec. False (spec untouched) when the
    compiled plugin is unavailable here.

    Each plant is built from the spec's ``<custom>`` parameters and kinematics and stored, packed, as the
    ``<numeric>`` ``custom_name(PARAMS_KEY, prefix)``; its instance's config names the free body moving the hull
    (the hull, or the attachment frame it is welded to at zero offset: the same frame), the actuators and that
    numeric, all by their full (prefixed) names. MuJoCo's fluid model, the vehicle's buoyancy ``gravcomp`` and
    plain-MuJoCo thrust gain are switched off in the spec, as :func:`auv_mujoco.hydro.attach` does at run time on
    a plain model.
    """
    declared = {p.config.get("body") for p in spec.plugins if p.plugin_name == PLUGIN}
    if not available():
        if declared:
            raise ValueError(f"this spec declares the plugin '{PLUGIN}', which cannot run here")
        return False
    model = spec.compile()
    # None: every vehicle (none found: vehicle_prefix raises, naming why)
    prefixes = [vehicle_prefix(model, prefix)] if prefix is not None else vehicle_prefixes(model) or [
        vehicle_prefix(model)]
    hulls = {p: hull(model, p) for p in prefixes}
    frees = {p: model.body(h.free_id).name for p, h in hulls.items()}
    again = [p for p in prefixes if frees[p] in declared]
    if prefix is None and declared:  # the vehicles not served yet
        prefixes = [p for p in prefixes if p not in again]
        if not prefixes:
            raise ValueError(f"this spec already declares the plugin '{PLUGIN}' for every vehicle ({sorted(again)})")
    elif again:
        raise ValueError(f"this spec already declares the plugin '{PLUGIN}' for vehicle '{again[0]}'")
    for p in prefixes:
        if not frees[p]:
            raise ParameterError(f"the body with the free joint of hull '{model.body(hulls[p].body_id).name}' has "
                                 "no name: the plugin's config names it")
    plants = {p: build_plant(model, hulls[p].body_id, p) for p in prefixes}  # every check before any edit
    spec.activate_plugin(PLUGIN)
    spec.option.density = 0.0
    spec.option.viscosity = 0.0
    for p in prefixes:
        plant, actuator_ids = plants[p]
        params = custom_name(PARAMS_KEY, p)
        spec.add_numeric(name=params, data=packed.pack(plant).tolist())
        instance = spec.add_plugin(name=p + INSTANCE, plugin_name=PLUGIN, active=True)
        instance.config = {"body": frees[p], "controls": " ".join(model.actuator(a).name for a in actuator_ids),
                           "params": params}
        body = spec.body(model.body(hulls[p].body_id).name)
        body.plugin = instance
        for b in [body, *body.find_all("body")]:  # the hull's subtree, named or not
            b.gravcomp = 0.0
        for a in actuator_ids:
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE:
                spec.actuator(model.actuator(a).name).gainprm = [0.0] * mujoco.mjNGAIN
    return True


def has_plugin_spec(spec: mujoco.MjSpec) -> bool:
    return any(p.plugin_name == PLUGIN for p in spec.plugins)


def config(model: mujoco.MjModel, instance: int) -> dict[str, str]:
    """The config of plugin ``instance`` (MuJoCo stores the values NUL-separated in the attributes' order)."""
    raw = bytes(model.plugin_attr[model.plugin_attradr[instance]:]).split(b"\0")
    return dict(zip(abi.ATTRIBUTES, (v.decode() for v in raw)))


def instance(model: mujoco.MjModel, prefix: str | None = None) -> int:
    """Index of the ``auv_mujoco.fossen`` instance serving the vehicle under ``prefix`` (None: the model's only
    vehicle), or -1 (none serves it: a plain model). An instance whose config names no body is a ParameterError."""
    if model.nplugin == 0 or isinstance(_engine(), str):
        return -1
    slot = _engine().register()
    hits = np.flatnonzero(model.plugin == slot)
    if not len(hits):
        return -1
    free = hull(model, vehicle_prefix(model, prefix)).free_id
    for i in hits:
        body = config(model, i)["body"]
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if b < 0:
            raise ParameterError(f"plugin instance {i} of '{PLUGIN}' names body '{body}', which the model does not "
                                 "have: it would apply no force")
        if b == free:
            return int(i)
    return -1


def plugin_model(name: str, scene: bool = True, rigid_body_form: str | None = None) -> mujoco.MjModel:
    """The vehicle ``name`` as :func:`auv_mujoco.load_model` gives it, with the compiled plugin declared for it: every
    ``MjData`` of the model gets the forces in C (``mujoco.rollout``, ``mujoco.batch``, copies). RuntimeError where
    the plugin is unavailable (:func:`available` warns why; ``load_model`` then gives the Python path)."""
    spec = vehicles.load_spec(name, scene, rigid_body_form)
    if not add_plugin(spec):
        raise RuntimeError(f"the compiled hydrodynamics plugin is unavailable here, so '{name}' has no plugin model; "
                           "hydro.available() warns why (auv_mujoco.load_model gives the Python path)")
    return spec.compile()


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """``spec`` compiled with the plugin where it is available, plain otherwise (tasks build their scenes so)."""
    if not has_plugin_spec(spec):
        add_plugin(spec)
    return spec.compile()
