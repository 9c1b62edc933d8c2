"""Classical baselines, run through the same evaluation as trained agents: ``--policy pid|zero|random``.

Each controller maps the task's observation dict (dm_control) to a physical action. Per-domain PID
controllers are registered in :data:`PID`; their gains and their tuning are documented on each class.
"""

from __future__ import annotations

import math

import numpy as np


class SeafloorPID:
    """Altitude / pitch cascade for seafloor following (NPS AUV, stern planes).

    Outer loop, PI on the altitude error: ``theta_c = clip(k_z dz + k_i int dz, +-0.3 rad)`` (integral clamped at
    +-20 m s against wind-up). Inner loop on the pitch error to the surface slope plus that command, with rate
    damping: ``delta = -(k_t (dtheta + theta_c) + k_d d(dtheta)/dt)`` (a negative stern-plane angle pitches the
    bow up). Gains k_z = 0.3 rad/m, k_i = 0.02 rad/(m s), k_t = 2, k_d = 4 s, tuned by a small grid on seed 1 at
    both control steps: without the integral the altitude error swings +-0.25 m with the 300 m seafloor wave;
    with it, it stays within 0.02 m after the initial offset has been removed.
    """

    def __init__(self, control_dt, k_z=0.3, k_i=0.02, k_theta=2.0, k_d=4.0, theta_max=0.3, i_max=20.0):
        self.dt, self.k_z, self.k_i, self.k_theta, self.k_d = control_dt, k_z, k_i, k_theta, k_d
        self.theta_max, self.i_max = theta_max, i_max
        self.reset()

    def reset(self):
        self.integral = 0.0

    def __call__(self, obs):
        dz = obs["dz"][0]
        self.integral = float(np.clip(self.integral + dz * self.dt, -self.i_max, self.i_max))
        theta_c = float(np.clip(self.k_z * dz + self.k_i * self.integral, -self.theta_max, self.theta_max))
        dtheta = math.atan2(obs["sin_dtheta"][0], obs["cos_dtheta"][0])
        return np.array([-(self.k_theta * (dtheta + theta_c) + self.k_d * obs["dtheta_rate"][0])])


#: domain -> PID controller class.
PID = {"seafloor_following": SeafloorPID}


class RandomPolicy:
    """Uniform random physical actions from a seeded generator."""

    def __init__(self, low, high, seed=0):
        self.low, self.high, self.rng = np.asarray(low), np.asarray(high), np.random.default_rng(seed)

    def reset(self):
        pass

    def __call__(self, obs):
        return self.rng.uniform(self.low, self.high)


class ZeroPolicy:
    """The action whose physical value is closest to zero (e.g. fins centred)."""

    def __init__(self, low, high):
        self.action = np.clip(0.0, np.asarray(low, dtype=float), np.asarray(high, dtype=float))

    def reset(self):
        pass

    def __call__(self, obs):
        return self.action


def make(name: str, domain: str, low, high, control_dt: float, seed=0):
    """A baseline policy by name; ValueError listing the valid ones."""
    if name == "zero":
        return ZeroPolicy(low, high)
    if name == "random":
        return RandomPolicy(low, high, seed)
    if name == "pid":
        if domain not in PID:
            raise ValueError(f"no PID baseline for domain '{domain}'; available: {', '.join(sorted(PID))}")
        return PID[domain](control_dt)
    raise ValueError(f"unknown policy '{name}'; valid: pid, zero, random, or a run directory")
