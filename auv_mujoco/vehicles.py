"""Vehicle registry: names, model files and loading (MuJoCo, MjSpec, PyMJCF); how the vehicle scenes are drawn;
the ECA A9's X-tail fin mix."""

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


#: Rigid-body forms: MuJoCo's standard Newton-Euler terms (every shipped file), or MSS ``npsauv.m``'s, whose heave
#: Coriolis term has the opposite sign (models/nps_auv/README.md, "Rigid-body form"). A non-standard form is a
#: variant file pair beside the vehicle's (``<name>_<form>.xml``, ``scene_<form>.xml``) that adds the ``<custom>``
#: text ``hydro_rigid_body_form`` the hydrodynamics read.
RIGID_BODY_FORMS = ("standard", "mss")
_FORM_VARIANTS = {"nps_auv": ("mss",)}


def model_path(name: str, scene: bool = True, rigid_body_form: str | None = None) -> Path:
    """Path of the vehicle's ``scene.xml`` (or of the bare vehicle file with ``scene=False``); with
    ``rigid_body_form`` other than ``"standard"``, of that variant's file (ValueError where there is none)."""
    _check(name)
    stem = "scene" if scene else name
    if rigid_body_form is None or rigid_body_form == "standard":
        return MODELS_DIR / name / f"{stem}.xml"
    if rigid_body_form not in RIGID_BODY_FORMS:
        raise ValueError(f"unknown rigid_body_form '{rigid_body_form}'; valid: {', '.join(RIGID_BODY_FORMS)}")
    if rigid_body_form not in _FORM_VARIANTS.get(name, ()):
        raise ValueError(f"vehicle '{name}' has no '{rigid_body_form}' rigid-body form: it applies to the "
                         "Healey-Lienard plant (the NPS AUV)")
    return MODELS_DIR / name / f"{stem}_{rigid_body_form}.xml"


def load_model(name: str, scene: bool = True, rigid_body_form: str | None = None) -> mujoco.MjModel:
    """The vehicle ``name`` in its default scene, as a compiled ``mujoco.MjModel``; ``rigid_body_form`` as in
    :func:`model_path`. The plugin-free model, as any MuJoCo tool loads the file: its hydrodynamics are
    :func:`auv_mujoco.hydro.attach`'s Python callback, which serves the one ``MjData`` it is attached to (another warns
    that it steps without them); :func:`auv_mujoco.hydro.plugin_model` gives it with the compiled plugin instead."""
    return mujoco.MjModel.from_xml_path(str(model_path(name, scene, rigid_body_form)))


def load_spec(name: str, scene: bool = True, rigid_body_form: str | None = None) -> mujoco.MjSpec:
    """The vehicle's scene as an editable ``mujoco.MjSpec`` (to add sensors, obstacles, terrain). Its mesh folder is
    absolute, so that a saved ``spec.to_xml()`` reloads from any directory. ``rigid_body_form="mss"``: the NPS AUV
    in MSS's rigid-body form (:func:`model_path`)."""
    path = model_path(name, scene, rigid_body_form)
    spec = mujoco.MjSpec.from_file(str(path))
    spec.meshdir = str(path.parent / spec.meshdir)
    return spec


_ORIENTATION = ("quat", "axisangle", "xyaxes", "zaxis", "euler")


def mjcf_model(name: str, model_name: str | None = None, options: bool = True):
    """The bare vehicle as a ``dm_control.mjcf.RootElement`` to attach into an arena (PyMJCF): its hull without a
    free joint, at the origin of the attachment frame, which takes one, and no keyframe (the arena places the
    vehicle through that joint: ``physics.bind(frame.freejoint).qpos``, or its own keyframe)::

        frame = arena.attach(auv_mujoco.vehicles.mjcf_model("nps_auv", "auv1"))
        frame.add("freejoint")

    Every name is then prefixed ``f"{model_name}/"`` (``auv1/hull``, ``auv1/hydro_body``), which is how
    :func:`auv_mujoco.hydro.attach` (``prefix="auv1/"``) and :func:`auv_mujoco.hydro.add_plugin` find each vehicle.
    ``model_name`` defaults to ``name``. ``options=False`` drops the vehicle's ``<option>`` (timestep, integrator,
    water density), which PyMJCF merges into the arena and refuses when two vehicles' differ (the ECA A9's 1027
    kg/m^3 at 10 ms against the NPS AUV's 1025 at 20 ms): the arena then sets its own.
    """
    from dm_control import mjcf  # here: loading a vehicle with MuJoCo alone needs no dm_control

    root = mjcf.from_path(str(model_path(name, scene=False)))
    root.model = model_name or name
    free = [b for b in root.worldbody.body if b.freejoint is not None]
    if len(free) != 1:
        raise ValueError(f"vehicle '{name}' must have one top-level body with a <freejoint>, found {len(free)}")
    hull = free[0]
    hull.freejoint.remove()
    hull.pos = None  # the depth is the arena's (the shipped scenes keep it in their keyframe)
    for attribute in _ORIENTATION:
        setattr(hull, attribute, None)
    for key in list(root.keyframe.key):  # its qpos had the removed joint's seven numbers
        key.remove()
    if not options:
        root.option.remove()
    return root


#: X-tail fin mix of the ECA A9: each command's sign per fin ``fin0..fin3`` (UUV Simulator teleop / geometric-controller
#: maps, ENU): +roll rolls to port, +pitch pitches the bow down, +yaw turns counter-clockwise.
ECA_MIX = {"roll": (1, 1, 1, 1), "pitch": (1, 1, -1, -1), "yaw": (-1, 1, 1, -1)}


def eca_fins(roll=0.0, pitch=0.0, yaw=0.0):
    """ECA A9 fin angles (rad) from roll / pitch / yaw commands through the X-tail mix."""
    return [roll * a + pitch * b + yaw * c for a, b, c in zip(*ECA_MIX.values(), strict=True)]
