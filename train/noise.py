"""Exploration noise: Ornstein-Uhlenbeck with a decaying scale, as MATLAB's DDPG agent used in paper 001.

``x_{k+1} = x_k + theta (mu - x_k) dt + sigma_k sqrt(dt) N(0, 1)`` and ``sigma_{k+1} = max(sigma_min,
sigma_k (1 - decay))`` (MATLAB ``rlOrnsteinUhlenbeckActionNoise``: ``MeanAttractionConstant``,
``StandardDeviation``, ``StandardDeviationDecayRate``, ``StandardDeviationMin``). Draws come only from the
generator given at construction (seeded by the run's ``--seed``), never from numpy's global state.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.noise import ActionNoise


class DecayingOUNoise(ActionNoise):
    """OU action noise whose scale decays multiplicatively every call, down to ``sigma_min``.

    Args:
        mean, sigma: per action dimension (arrays of the action shape), in the policy's action units.
        theta: mean attraction constant (1/s); dt: sample time (s) of the agent.
        decay: relative decay of ``sigma`` per step; sigma_min: floor of ``sigma`` (scalar or per dimension).
        rng: numpy Generator or seed.
    """

    def __init__(self, mean, sigma, theta=0.15, dt=1.0, decay=1e-6, sigma_min=0.0, rng=None):
        super().__init__()
        self.mean = np.asarray(mean, dtype=float)
        self.sigma0 = np.broadcast_to(np.asarray(sigma, dtype=float), self.mean.shape).copy()
        self.sigma_min = np.broadcast_to(np.asarray(sigma_min, dtype=float), self.mean.shape).copy()
        if theta < 0 or dt <= 0 or not 0 <= decay < 1 or np.any(self.sigma0 < 0) or np.any(self.sigma_min < 0):
            raise ValueError("DecayingOUNoise needs theta >= 0, dt > 0, 0 <= decay < 1 and sigmas >= 0")
        self.theta, self.dt, self.decay = float(theta), float(dt), float(decay)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.sigma = self.sigma0.copy()
        self.steps = 0
        self.reset()

    def __call__(self) -> np.ndarray:
        self.x = (self.x + self.theta * (self.mean - self.x) * self.dt
                  + self.sigma * np.sqrt(self.dt) * self.rng.standard_normal(self.mean.shape))
        self.sigma = np.maximum(self.sigma_min, self.sigma * (1.0 - self.decay))
        self.steps += 1
        return self.x.astype(np.float32)

    def reset(self) -> None:
        """Start a new episode at the mean; the decayed scale carries over (it tracks training progress)."""
        self.x = self.mean.copy()

    def state_dict(self) -> dict:
        return dict(sigma=self.sigma.tolist(), steps=self.steps, x=self.x.tolist(),
                    rng=self.rng.bit_generator.state)

    def load_state_dict(self, state: dict) -> None:
        self.sigma = np.asarray(state["sigma"], dtype=float)
        self.steps = int(state["steps"])
        self.x = np.asarray(state["x"], dtype=float)
        self.rng.bit_generator.state = state["rng"]

    def __repr__(self) -> str:
        return f"DecayingOUNoise(theta={self.theta}, sigma={self.sigma.tolist()}, decay={self.decay})"
