"""auv_mujoco: MuJoCo environments for autonomous underwater vehicles with Fossen hydrodynamics."""

from auv_mujoco import hydro
from auv_mujoco.vehicles import VEHICLES, load_model, load_spec, model_path

__version__ = "0.1.0"

__all__ = ["hydro", "load_model", "load_spec", "model_path", "VEHICLES", "__version__"]
