"""Standard manoeuvres and the validation table behind ``auv-mujoco validate``.

Each manoeuvre is a constant command from a given initial state; the table compares simulated steady values
with the plant's analytic ones where they exist (steady speed) and reports the others (turning radius, plane
step response) so that changes to the model show up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from auv_mujoco import hydro
from auv_mujoco.vehicles import eca_fins, load_model

CRUISE = {"eca_a9": 808.0, "nps_auv": 1000.0}  # rad/s (32 N, 2 m/s) and rpm (1.257 m/s)


@dataclass
class Manoeuvre:
    """A constant command ``ctrl`` for ``seconds`` from body velocity ``nu0`` (FLU), optional world current."""

    name: str
    ctrl: list
    seconds: float = 60.0
    nu0: list = field(default_factory=lambda: [0.0] * 6)
    current: tuple = (0.0, 0.0, 0.0)


def manoeuvres(vehicle: str) -> list[Manoeuvre]:
    """The five validation manoeuvres of a vehicle (straight from rest, turn, plane step, combined, current)."""
    n = CRUISE[vehicle]
    if vehicle == "eca_a9":
        u0 = [1.5, 0, 0, 0, 0, 0]
        return [Manoeuvre("straight_from_rest", [0, 0, 0, 0, n]),
                Manoeuvre("rudder_step_turn", eca_fins(yaw=0.03) + [n], nu0=u0),
                Manoeuvre("plane_step", eca_fins(pitch=0.015) + [n], nu0=u0),
                Manoeuvre("combined", eca_fins(roll=0.005, pitch=-0.01, yaw=0.03) + [n], nu0=u0),
                Manoeuvre("turn_in_current", eca_fins(yaw=0.02) + [n], nu0=u0, current=(0.3, -0.2, 0.0))]
    u0 = [1.2, 0, 0, 0, 0, 0]
    return [Manoeuvre("straight_from_rest", [0, 0, 0, 0, n]),
            Manoeuvre("rudder_step_turn", [0.1, 0, 0, 0, n], nu0=u0),
            Manoeuvre("plane_step", [0, 0.05, 0, 0, n], nu0=u0),
            Manoeuvre("combined", [0.1, 0.05, -0.05, -0.05, 1300.0], nu0=u0),
            Manoeuvre("turn_in_current", [0.05, 0, 0, 0, n], nu0=u0, current=(0.3, -0.2, 0.0))]


def run(vehicle: str, man: Manoeuvre, *, timestep=None, integrator=None, sample_dt: float = 1.0, model=None):
    """Simulate a manoeuvre with the plugin; returns ``(t, qpos of the hull (N,7), body nu (N,6))``."""
    m = model if model is not None else load_model(vehicle)
    if timestep is not None:
        m.opt.timestep = timestep
    if integrator is not None:
        m.opt.integrator = integrator
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    mujoco.mj_forward(m, d)
    R = d.xmat[1].reshape(3, 3)
    d.qvel[:3] = R @ np.asarray(man.nu0[:3], dtype=float)
    d.qvel[3:6] = man.nu0[3:]
    with hydro.attach(m, d, hydro.OceanCurrent(mean=man.current)) as h:
        d.ctrl[:] = man.ctrl
        n = int(round(man.seconds / m.opt.timestep))
        every = max(1, int(round(sample_dt / m.opt.timestep)))
        t, qpos, nu = [0.0], [d.qpos[:7].copy()], [h.body_velocity()]
        for i in range(1, n + 1):
            mujoco.mj_step(m, d)
            if i % every == 0:
                t.append(d.time)
                qpos.append(d.qpos[:7].copy())
                nu.append(h.body_velocity())
    return np.array(t), np.array(qpos), np.array(nu)


def steady_speed_rows(vehicle: str, commands=None, seconds=None):
    """Simulated steady surge speed against the analytic one for several propeller commands."""
    m = load_model(vehicle)
    plant = hydro.build_plant(m, 1)[0]
    if vehicle == "eca_a9":
        commands = commands or [400.0, 808.0, 1200.0]
        analytic = [math.sqrt(plant.thrust(w) / 8.0) for w in commands]  # surge damping 8 |u| u
    else:
        commands = commands or [500.0, 1000.0, 1500.0]
        analytic = [plant.steady_speed(n) for n in commands]
    rows = []
    for cmd, u_an in zip(commands, analytic, strict=True):
        ctrl = [0.0] * 4 + [cmd]
        secs = seconds or (400.0 if vehicle == "nps_auv" else 120.0)
        man = Manoeuvre(f"speed_{cmd:g}", ctrl, seconds=secs, nu0=[u_an, 0, 0, 0, 0, 0])
        _, _, nu = run(vehicle, man, model=m)
        rows.append(dict(command=cmd, analytic_speed=u_an, simulated_speed=float(nu[-1, 0]),
                         rel_error=float(nu[-1, 0] / u_an - 1.0)))
    return rows


def turning_rows(vehicle: str, angles=None, seconds=None):
    """Steady turning radius (m) and rate at three rudder (yaw-fin) angles, from the last third of the run."""
    angles = angles or ([0.01, 0.02, 0.04] if vehicle == "eca_a9" else [0.05, 0.1, 0.2])
    rows = []
    for a in angles:
        ctrl = (eca_fins(yaw=a) if vehicle == "eca_a9" else [a, 0, 0, 0]) + [CRUISE[vehicle]]
        u0 = 2.0 if vehicle == "eca_a9" else 1.257
        secs = seconds or (120.0 if vehicle == "eca_a9" else 300.0)
        t, qpos, nu = run(vehicle, Manoeuvre(f"turn_{a:g}", ctrl, seconds=secs, nu0=[u0, 0, 0, 0, 0, 0]))
        tail = slice(2 * len(t) // 3, None)
        r = float(np.mean(nu[tail, 5]))
        U = float(np.mean(np.linalg.norm(nu[tail, :3], axis=1)))
        rows.append(dict(angle_rad=a, yaw_rate_rad_s=r, speed_m_s=U, radius_m=U / abs(r) if r else math.inf,
                         depth_change_m=float(qpos[-1, 2] - qpos[0, 2])))
    return rows


def plane_step_rows(vehicle: str, angle=None, seconds=30.0):
    """Pitch and depth response to a plane (pitch-fin) step at cruise: value every 5 s."""
    angle = angle if angle is not None else (0.015 if vehicle == "eca_a9" else 0.05)
    ctrl = (eca_fins(pitch=angle) if vehicle == "eca_a9" else [0, angle, 0, 0]) + [CRUISE[vehicle]]
    u0 = 2.0 if vehicle == "eca_a9" else 1.257
    t, qpos, _ = run(vehicle, Manoeuvre("plane_step", ctrl, seconds=seconds, nu0=[u0, 0, 0, 0, 0, 0]))
    rows = []
    for k in range(0, len(t), 5):
        w, x, y, z = qpos[k, 3:7]
        pitch_up = -math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))  # FLU: +rotation about y is bow down
        rows.append(dict(time_s=float(t[k]), pitch_up_deg=math.degrees(pitch_up), depth_m=float(-qpos[k, 2])))
    return dict(angle_rad=angle, rows=rows)


def validation_table(vehicle: str) -> dict:
    """Everything ``auv-mujoco validate`` prints."""
    return dict(vehicle=vehicle, steady_speed=steady_speed_rows(vehicle), turning=turning_rows(vehicle),
                plane_step=plane_step_rows(vehicle))
