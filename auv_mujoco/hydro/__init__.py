"""Fossen hydrodynamics for MuJoCo: one model, three engines (``docs/design/hydro.md``).

``attach(model, data) -> handle`` picks the engine the model carries (its ``ENGINE``): the compiled engine plugin
``auv_mujoco.fossen`` where the model declares it (``add_plugin(spec)``, ``plugin_model(name)``), so that every
``MjData`` of the model gets the forces in C (``mujoco.rollout``, ``mujoco.batch.Batch``, copies); otherwise MuJoCo's
passive callback for that one data. ``handle.detach()`` restores plain MuJoCo. MuJoCo Warp worlds take
``hydro.mjwarp.handle.WarpHydrodynamics``, with the same :class:`HydrodynamicsHandle` protocol."""

from auv_mujoco.hydro.callback.handle import Hydrodynamics
from auv_mujoco.hydro.engines import attach
from auv_mujoco.hydro.handles import HydrodynamicsHandle, MujocoWarning
from auv_mujoco.hydro.model.current import OceanCurrent
from auv_mujoco.hydro.model.params import ParameterError, build_plant
from auv_mujoco.hydro.plugin.handle import PluginHydrodynamics
from auv_mujoco.hydro.plugin.spec import CompiledUnavailable, add_plugin, available, compile_spec, plugin_model

__all__ = ["attach", "add_plugin", "available", "compile_spec", "plugin_model", "CompiledUnavailable", "Hydrodynamics",
           "PluginHydrodynamics", "HydrodynamicsHandle", "OceanCurrent", "MujocoWarning", "ParameterError",
           "build_plant"]
