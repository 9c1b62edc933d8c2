"""Fossen hydrodynamics for MuJoCo: ``attach(model, data) -> handle``; ``handle.detach()`` restores plain MuJoCo."""

from auv_mujoco.hydro.current import OceanCurrent
from auv_mujoco.hydro.hook import Hydrodynamics, MujocoWarning, attach
from auv_mujoco.hydro.params import ParameterError, build_plant

__all__ = ["attach", "Hydrodynamics", "OceanCurrent", "MujocoWarning", "ParameterError", "build_plant"]
