"""Ocean current: a constant world-frame velocity plus a first-order Gauss-Markov process (Fossen 2021, 8.3).

``dV/dt = -mu (V - V_mean) + w``, ``w`` white noise, sampled exactly at each physics step:
``V_{k+1} - V_mean = exp(-mu h) (V_k - V_mean) + sigma sqrt(1 - exp(-2 mu h)) xi_k``, so the stationary standard
deviation is ``sigma`` whatever the timestep. Randomness comes only from the generator given at construction.
"""

from __future__ import annotations

import math

import numpy as np


class OceanCurrent:
    """Current in the MuJoCo world frame (m/s, z up).

    Args:
        mean: constant part (3,), m/s.
        sigma: stationary standard deviation of the Gauss-Markov part per axis (3,) or scalar, m/s.
        mu: inverse correlation time (1/s), > 0 when ``sigma`` > 0.
        rng: ``numpy.random.Generator`` or seed; the only source of randomness.
    """

    def __init__(self, mean=(0.0, 0.0, 0.0), sigma=0.0, mu=0.0, rng=None):
        self.mean = np.asarray(mean, dtype=float).reshape(3)
        self.sigma = np.broadcast_to(np.asarray(sigma, dtype=float), (3,)).copy()
        self.mu = float(mu)
        if not (np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.sigma)) and math.isfinite(self.mu)):
            raise ValueError("current mean, sigma and mu must be finite")
        if np.any(self.sigma < 0) or self.mu < 0:
            raise ValueError("current sigma and mu must be >= 0")
        if np.any(self.sigma > 0) and self.mu <= 0:
            raise ValueError("a Gauss-Markov current (sigma > 0) needs mu > 0")
        self.stochastic = bool(np.any(self.sigma > 0))
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.reset()

    def reset(self, xi=None) -> None:
        """Draw the Gauss-Markov state from its stationary distribution (``xi``: the standard-normal triple to use,
        drawn from the generator when not given)."""
        if self.stochastic:
            self.gm = self.sigma * (self.rng.standard_normal(3) if xi is None else np.asarray(xi, dtype=float))
        else:
            self.gm = np.zeros(3)
        self._update()

    def step(self, h: float) -> None:
        """Advance by ``h`` seconds (exact discretisation)."""
        if self.stochastic and h > 0:
            a = math.exp(-self.mu * h)
            self.gm = a * self.gm + self.sigma * math.sqrt(1.0 - a * a) * self.rng.standard_normal(3)
            self._update()

    def _update(self) -> None:
        self.velocity = tuple(float(x) for x in self.mean + self.gm)
        # Expected rate of change (the drift); the white-noise part has no derivative.
        self.rate = tuple(float(x) for x in -self.mu * self.gm)
