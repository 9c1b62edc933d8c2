"""Allowed values of the hydrodynamic parameters: one definition for the ``<custom>`` readers (:mod:`params`), the
plants, and the engine plugin's check of its packed vector (:mod:`param_check`), which any model file reaches.

Every value is finite and at most :data:`MAX_MAGNITUDE` in size (beyond it products of two overflow, and no vehicle
comes near it: the largest packed entry of the shipped vehicles is 5.3e4); ranges narrow that per parameter.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from auv_mujoco.hydro.jit import njit

MAX_MAGNITUDE = 1e12
#: Tolerances of an added mass, as fractions of its largest entry (or of 1): asymmetry, and how far below 0 an
#: eigenvalue may be (rounding: a PSD matrix of rank < 6 computes eigenvalues of -1e-16 of its scale).
SYMMETRY_TOL, EIGEN_TOL = 1e-9, 1e-9


class Range(NamedTuple):
    """``low < x <= high`` (``low <= x`` when not ``low_open``), an integer if ``integer``; always finite."""

    low: float
    high: float
    low_open: bool = True
    integer: bool = False

    def text(self) -> str:
        """``"an integer >= 2 and <= 1000"``, the words of every error about this range."""
        what = "an integer" if self.integer else "a number"
        low = f"{'>' if self.low_open else '>='} {self.low:g}" if self.low > -MAX_MAGNITUDE else ""
        high = f"<= {self.high:g}" if self.high < math.inf else "finite"
        return f"{what} {low + ' and ' if low else ''}{high}"

    def holds(self, x: float) -> bool:
        return holds(float(x), self.low, self.high, self.low_open, self.integer)


FINITE = Range(-MAX_MAGNITUDE, MAX_MAGNITUDE, low_open=False)
POSITIVE = Range(0.0, MAX_MAGNITUDE)
NON_NEGATIVE = Range(0.0, MAX_MAGNITUDE, low_open=False)
#: The crossflow integral needs two stations; more than 1000 only costs time (1e8 hung the Python path).
CROSSFLOW_STRIPS = Range(2, 1000, low_open=False, integer=True)
#: The angle of attack is folded into [-pi/2, pi/2] (a plate has no leading edge).
STALL_ANGLE = Range(0.0, 0.5 * math.pi)
#: tan of a stall angle up to pi/2: 1.6e16 at pi/2, so above MAX_MAGNITUDE.
STALL_SLOPE = Range(0.0, math.inf)


@njit(cache=True, nogil=True)
def holds(x, low, high, low_open, integer):
    """``x`` in the range ``(low, high]`` / ``[low, high]``, finite, and whole where ``integer`` (NaN: False)."""
    if not math.isfinite(x) or not x <= high:
        return False
    if not (x > low if low_open else x >= low):
        return False
    return not integer or x == math.floor(x)


@njit(cache=True, nogil=True)
def symmetric_psd(a, o):
    """The 6x6 row-major matrix at ``a[o:o + 36]`` is symmetric and positive semi-definite, to :data:`SYMMETRY_TOL`
    and :data:`EIGEN_TOL` of its scale (cyclic Jacobi rotations); False for a non-finite or oversized entry."""
    w = np.empty((6, 6))
    scale = 1.0
    for i in range(6):
        for j in range(6):
            x = a[o + 6 * i + j]
            if not abs(x) <= MAX_MAGNITUDE:
                return False
            w[i, j] = x
            scale = max(scale, abs(x))
    for i in range(6):
        for j in range(i):
            if abs(w[i, j] - w[j, i]) > SYMMETRY_TOL * scale:
                return False
            w[i, j] = w[j, i] = 0.5 * (w[i, j] + w[j, i])
    for _ in range(50):  # quadratic convergence: a 6x6 needs under 10 sweeps
        off = 0.0
        for i in range(6):
            for j in range(i):
                off += w[i, j] * w[i, j]
        if off <= (1e-30 * scale) ** 2:
            break
        for p in range(6):
            for q in range(p + 1, 6):
                if w[p, q] == 0.0:
                    continue
                theta = (w[q, q] - w[p, p]) / (2.0 * w[p, q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(6):  # w <- w J, then J^T w
                    wkp, wkq = w[k, p], w[k, q]
                    w[k, p], w[k, q] = c * wkp - s * wkq, s * wkp + c * wkq
                for k in range(6):
                    wpk, wqk = w[p, k], w[q, k]
                    w[p, k], w[q, k] = c * wpk - s * wqk, s * wpk + c * wqk
    for i in range(6):
        if w[i, i] < -EIGEN_TOL * scale:
            return False
    return True
