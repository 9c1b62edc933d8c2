"""Vehicle registry: names, model files and loading; how the vehicle scenes are drawn; the ECA A9's X-tail fin
mix."""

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

#: Render flags of the underwater look: MuJoCo draws the model's fog (``<visual><map fogstart fogend>``) only with
#: ``mjRND_FOG`` on. For dm_control: ``physics.render(..., render_flag_overrides=PHYSICS_RENDER_FLAGS)``.
RENDER_FLAGS = {mujoco.mjtRndFlag.mjRND_FOG: True}
PHYSICS_RENDER_FLAGS = {"fog": True}
#: Visualisation flags turned off: MuJoCo's own rangefinder rays (on by default) would draw every sonar beam up to
#: its cutoff; ``--overlay`` draws the sonar's echoes instead.
VIS_FLAGS_OFF = (mujoco.mjtVisFlag.mjVIS_RANGEFINDER,)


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
    """The vehicle's scene as an editable ``mujoco.MjSpec`` (to add sensors, obstacles, terrain). Its mesh folder is
    absolute, so that a saved ``spec.to_xml()`` reloads from any directory."""
    path = model_path(name, scene)
    spec = mujoco.MjSpec.from_file(str(path))
    spec.meshdir = str(path.parent / spec.meshdir)
    return spec


#: X-tail fin mix of the ECA A9: each command's sign per fin ``fin0..fin3`` (UUV Simulator teleop / geometric-controller
#: maps, ENU): +roll rolls to port, +pitch pitches the bow down, +yaw turns counter-clockwise.
ECA_MIX = {"roll": (1, 1, 1, 1), "pitch": (1, 1, -1, -1), "yaw": (-1, 1, 1, -1)}


def eca_fins(roll=0.0, pitch=0.0, yaw=0.0):
    """ECA A9 fin angles (rad) from roll / pitch / yaw commands through the X-tail mix."""
    return [roll * a + pitch * b + yaw * c for a, b, c in zip(*ECA_MIX.values(), strict=True)]
