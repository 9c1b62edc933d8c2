"""auv_mujoco: MuJoCo environments for autonomous underwater vehicles with Fossen hydrodynamics."""

import os

# Headless by default: EGL works without a display (Mesa llvmpipe on CPU); set MUJOCO_GL to override.
os.environ.setdefault("MUJOCO_GL", "egl")

from auv_mujoco import hydro, registration
from auv_mujoco.vehicles import VEHICLES, load_model, load_spec, model_path

registration.register_all()

__version__ = "0.1.0"

__all__ = ["hydro", "load_model", "load_spec", "model_path", "VEHICLES", "__version__"]
