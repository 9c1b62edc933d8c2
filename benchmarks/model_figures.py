"""The model READMEs' measured figures that no test or other benchmark produces.

    python benchmarks/model_figures.py [--json benchmarks/model_figures.json]

* NPS AUV, "Rigid-body form": a +5 deg stern-plane step and 20 deg rudder turns in the ``standard`` and ``mss``
  forms (deep water: the bare vehicle file, no seafloor; from u = 0.012 n with the surfaces at 0).
* ECA A9, "Known limits": the drift of the vehicle left at rest for 300 s with the thruster off.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_mujoco import hydro, vehicles  # noqa: E402


def _start(form: str, rpm: float):
    model = vehicles.load_model("nps_auv", scene=False, rigid_body_form=form)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    data.qvel[:3] = data.xmat[1].reshape(3, 3) @ [0.012 * rpm * 2 * math.pi / 60, 0.0, 0.0]
    data.act[4] = rpm
    return model, data


def _euler(quat):
    """(roll, pitch bow-down) in degrees of a MuJoCo (w, x, y, z) quaternion, FLU body in a z-up world."""
    w, x, y, z = quat
    return (math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))),
            math.degrees(math.asin(2 * (w * y - z * x))))


def plane_step(form: str, seconds: float = 60.0) -> dict:
    model, data = _start(form, 1500.0)
    z0 = data.qpos[2]
    with hydro.attach(model, data):
        data.ctrl[:] = [0.0, math.radians(5.0), 0.0, 0.0, 1500.0]
        mujoco.mj_step(model, data, int(round(seconds / model.opt.timestep)))
    return dict(pitch_bow_down_deg=_euler(data.qpos[3:7])[1], dive_m=float(z0 - data.qpos[2]))


def rudder_turn(form: str, rpm: float, seconds: float = 200.0, tail_from: float = 150.0) -> dict:
    model, data = _start(form, rpm)
    z0 = data.qpos[2]
    rolls = []
    with hydro.attach(model, data) as h:
        data.ctrl[:] = [math.radians(20.0), 0.0, 0.0, 0.0, rpm]
        for _ in range(int(round(seconds / model.opt.timestep))):
            mujoco.mj_step(model, data)
            if data.time > tail_from:
                rolls.append(_euler(data.qpos[3:7])[0])
        nu = h.body_velocity()
    speed = float(np.linalg.norm(nu[:3]))
    return dict(roll_deg=float(np.mean(rolls)), radius_m=speed / abs(float(nu[5])),
                depth_change_m=float(z0 - data.qpos[2]))


def eca_rest_drift(seconds: float = 300.0) -> dict:
    model = hydro.compile_spec(vehicles.load_spec("eca_a9", scene=False))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    p0 = data.qpos[:3].copy()
    with hydro.attach(model, data) as h:
        for _ in range(int(round(seconds / model.opt.timestep / 100))):
            with h.stepping(100):
                mujoco.mj_step(model, data, 100)
        nu = h.body_velocity()
    dx, dy, dz = (data.qpos[:3] - p0).tolist()
    return dict(seconds=seconds, astern_m=-dx, up_m=dz, sideways_m=dy, final_surge_m_s=float(nu[0]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=Path(__file__).with_name("model_figures.json"))
    args = ap.parse_args(argv)
    out = dict(nps_rigid_body_form={form: dict(plane_step_1500rpm=plane_step(form),
                                                turn_20deg_1500rpm=rudder_turn(form, 1500.0),
                                                turn_20deg_1000rpm=rudder_turn(form, 1000.0))
                                    for form in vehicles.RIGID_BODY_FORMS},
               eca_rest_drift=eca_rest_drift())
    args.json.write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
