"""Pure processing of a sonar range image (paper 002, section II.B, Eqs. 5-7): no MuJoCo, no state."""

from __future__ import annotations

import math

import numpy as np


def _range(max_range: float) -> float:
    v = float(max_range)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"max_range (m) must be positive and finite, got {max_range!r}")
    return v


def normalise(ranges, max_range: float) -> np.ndarray:
    """``R' = 1 - R / max_range`` (paper 002 Eq. 5): 0 = nothing within range, 1 = touching.

    ranges: range image (m), every value in ``[0, max_range]``.
    """
    m = _range(max_range)
    r = np.asarray(ranges, dtype=float)
    bad = ~((r >= 0.0) & (r <= m))
    if bad.any():
        raise ValueError(f"ranges must lie in [0, {m:g}] m, got {r[bad].ravel()[0]!r}")
    return 1.0 - r / m


def pooled_size(n: int, size: int = 2, stride: int = 2) -> int:
    """Output length of :func:`max_pool` along an axis of length ``n`` (the last window is padded): 15 -> 8."""
    return max(0, math.ceil((n - size) / stride)) + 1 if n > 0 else 0


def max_pool(image, size: int = 2, stride: int = 2) -> np.ndarray:
    """2-D max pooling, ``size x size`` windows every ``stride`` cells (paper 002 Fig. 3).

    The image is padded at its end (bottom, right) with ``-inf`` so that every cell is covered: 15 x 15 -> 8 x 8
    with the defaults; padding never wins a window.
    """
    for label, v in (("size", size), ("stride", stride)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
            raise ValueError(f"pooling {label} must be a positive integer, got {v!r}")
    x = np.asarray(image, dtype=float)
    if x.ndim != 2 or 0 in x.shape:
        raise ValueError(f"image must be a non-empty 2-D array, got shape {x.shape}")
    out = [pooled_size(n, size, stride) for n in x.shape]
    padded = np.full([(o - 1) * stride + size for o in out], -np.inf)
    padded[:x.shape[0], :x.shape[1]] = x
    windows = np.lib.stride_tricks.sliding_window_view(padded, (size, size))[::stride, ::stride]
    return windows.max(axis=(2, 3))


def beam_influence(azimuths_deg, elevations_deg, max_azimuth: float = 70.0, max_elevation: float = 70.0,
                   xi: float = 0.05) -> np.ndarray:
    """Beam-influence map of paper 002 Eq. 7, shape ``(len(elevations), len(azimuths))``.

    ``w = (1 - |az| / max_azimuth) * (1 - |el| / max_elevation) + xi``; angles in deg, ``|angle| <= max``;
    ``xi`` keeps the weight of the outermost beams from vanishing.
    """
    az = np.abs(np.asarray(azimuths_deg, dtype=float))
    el = np.abs(np.asarray(elevations_deg, dtype=float))
    for label, mx in (("max_azimuth", max_azimuth), ("max_elevation", max_elevation)):
        if not math.isfinite(mx) or mx <= 0:
            raise ValueError(f"{label} (deg) must be positive, got {mx!r}")
    if (az > max_azimuth).any() or (el > max_elevation).any():
        raise ValueError(f"beam angles must not exceed the maxima ({max_azimuth:g}, {max_elevation:g} deg), got "
                         f"azimuth up to {az.max():g} and elevation up to {el.max():g} deg")
    if not math.isfinite(xi) or xi < 0:
        raise ValueError(f"xi must be non-negative, got {xi!r}")
    return np.outer(1.0 - el / max_elevation, 1.0 - az / max_azimuth) + xi


def add_range_noise(ranges, max_range: float, range_noise: float, dropout: float,
                    rng: np.random.Generator) -> np.ndarray:
    """Noisy copy of a range image: echoes get Gaussian noise of std ``range_noise * R``; each beam drops out
    (reads ``max_range``) with probability ``dropout``. Beams at ``max_range`` had no echo and stay there.

    Results are clipped to ``[0, max_range]``. Every call draws the same number of variates from ``rng``, so a
    seed fixes the whole sequence of scans.
    """
    m = _range(max_range)
    r = np.asarray(ranges, dtype=float)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {rng!r}")
    gauss = rng.standard_normal(r.shape)
    drop = rng.random(r.shape) < dropout
    echo = r < m
    noisy = np.where(echo, r * (1.0 + range_noise * gauss), m)
    return np.where(drop, m, np.clip(noisy, 0.0, m))
