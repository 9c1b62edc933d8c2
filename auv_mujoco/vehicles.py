"""Vehicle registry: names, model files and loading."""

from __future__ import annotations

from pathlib import Path

import mujoco

from auv_mujoco import models as _models

MODELS_DIR = Path(_models.__file__).resolve().parent

#: Vehicle name -> one-line description.
VEHICLES = {
    "eca_a9": "ECA A9 torpedo AUV, 1.98 m, 69.7 kg, X-rudder (4 fins), stern thruster (UUV Simulator plant)",
    "nps_auv": "NPS AUV, 5.3 m, 5443 kg, rudder, stern and bow planes, propeller (Healey & Lienard 1993)",
}


def _check(name: str) -> str:
    if name not in VEHICLES:
        raise ValueError(f"unknown vehicle '{name}'; valid vehicles: {', '.join(sorted(VEHICLES))}")
    return name


def model_path(name: str, scene: bool = True) -> Path:
    """Path of the vehicle's ``scene.xml`` (or of the bare vehicle file with ``scene=False``)."""
    _check(name)
    return MODELS_DIR / name / ("scene.xml" if scene else f"{name}.xml")


def load_model(name: str, scene: bool = True) -> mujoco.MjModel:
    """The vehicle ``name`` in its default scene, as a compiled ``mujoco.MjModel``."""
    return mujoco.MjModel.from_xml_path(str(model_path(name, scene)))


def load_spec(name: str, scene: bool = True) -> mujoco.MjSpec:
    """The vehicle's scene as an editable ``mujoco.MjSpec`` (to add sensors, obstacles, terrain)."""
    return mujoco.MjSpec.from_file(str(model_path(name, scene)))
