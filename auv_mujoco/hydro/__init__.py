"""Fossen hydrodynamics for MuJoCo: ``attach(model, data) -> handle``; ``handle.detach()`` restores plain MuJoCo.

``add_plugin(spec)`` declares the compiled engine plugin ``auv_mujoco.fossen`` instead, so that every ``MjData`` of
the model gets the forces in C (``mujoco.rollout``, ``mujoco.batch.Batch``, copies), with no Python callback;
``plugin_model(name)`` loads a vehicle so."""

from auv_mujoco.hydro.common import MujocoWarning
from auv_mujoco.hydro.compiled import CompiledUnavailable, add_plugin, available, compile_spec, plugin_model
from auv_mujoco.hydro.current import OceanCurrent
from auv_mujoco.hydro.hook import Hydrodynamics, attach
from auv_mujoco.hydro.params import ParameterError, build_plant

__all__ = ["attach", "add_plugin", "available", "compile_spec", "plugin_model", "CompiledUnavailable", "Hydrodynamics",
           "OceanCurrent", "MujocoWarning", "ParameterError", "build_plant"]
