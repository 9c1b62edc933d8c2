"""Our side of the validation: the MuJoCo model with ``auv_mujoco.hydro.attach``, open loop (:func:`run`, the five
solve_ivp manoeuvres) or closed loop in the references' frames (:func:`trajectory`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from auv_mujoco import hydro
from auv_mujoco.hydro.model.fossen import T3, T6, body_velocity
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
    """The five manoeuvres held to the solve_ivp reference (straight from rest, turn, plane step, combined, current)."""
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


def _start(vehicle, model, timestep, integrator):
    m = model if model is not None else load_model(vehicle)
    if timestep is not None:
        m.opt.timestep = timestep
    if integrator is not None:
        m.opt.integrator = integrator
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    mujoco.mj_forward(m, d)
    return m, d


def run(vehicle: str, man: Manoeuvre, *, timestep=None, integrator=None, sample_dt: float = 1.0, model=None,
        reference: bool = False):
    """Simulate a manoeuvre (``model``: default the plain scene, in the passive callback; ``reference``: its Python
    plant, :func:`auv_mujoco.hydro.attach`); returns ``(t, qpos of the hull (N,7), body nu FLU (N,6))``."""
    m, d = _start(vehicle, model, timestep, integrator)
    R = d.xmat[1].reshape(3, 3)
    d.qvel[:3] = R @ np.asarray(man.nu0[:3], dtype=float)
    d.qvel[3:6] = man.nu0[3:]
    with hydro.attach(m, d, hydro.OceanCurrent(mean=man.current), reference=reference) as h:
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


def ned_state(d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """``(eta, nu)`` of the free hull (``qpos[:7]``, ``qvel[:6]``) in Fossen's frames: NED ``[x, y, z, phi, theta,
    psi]`` (m, rad) with the world x axis as north, and FRD ``nu`` over ground (m/s, rad/s). From ``qpos`` rather
    than ``xmat``, which ``mj_step`` leaves one step behind."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, d.qpos[3:7])
    R = R.reshape(3, 3)
    R_nb = T3 @ R @ T3  # body FRD -> NED
    phi = math.atan2(R_nb[2, 1], R_nb[2, 2])
    theta = -math.asin(max(-1.0, min(1.0, R_nb[2, 0])))
    psi = math.atan2(R_nb[1, 0], R_nb[0, 0])
    return np.array([*(T3 @ d.qpos[:3]), phi, theta, psi]), T6 @ body_velocity(R, d.qvel[:6])


def trajectory(vehicle: str, command, *, seconds: float, nu0, model=None, timestep=None, reference: bool = False):
    """Closed loop from the ``home`` keyframe with FRD body velocity ``nu0`` and the actuators at zero:
    ``command(t, eta, nu) -> ctrl`` (NED/FRD state, the model's controls) before every step.

    Returns ``dict(t, eta, nu)`` at every step, as ``auv_mujoco.references`` do.
    """
    m, d = _start(vehicle, model, timestep, None)
    R = d.xmat[1].reshape(3, 3)
    nu0 = T6 @ np.asarray(nu0, dtype=float)  # FRD -> FLU
    d.qvel[:3] = R @ nu0[:3]
    d.qvel[3:6] = nu0[3:]
    n = int(round(seconds / m.opt.timestep))
    t, eta, nu = np.empty(n + 1), np.empty((n + 1, 6)), np.empty((n + 1, 6))
    with hydro.attach(m, d, reference=reference) as h:
        h.check_ready()
        for i in range(n + 1):
            t[i] = d.time
            eta[i], nu[i] = ned_state(d)
            if i < n:
                d.ctrl[:] = command(d.time, eta[i], nu[i])
                mujoco.mj_step(m, d)
    return dict(t=t, eta=eta, nu=nu)
