"""Pure processing of a sonar range image (paper 002, section II.B, Eqs. 5-7): no MuJoCo, no state.

:func:`normalised` and :func:`pooled` are the definitions, over any leading axes of numpy or torch arrays (the tasks'
terms call them on N worlds); :func:`normalise` and :func:`max_pool` check their input first."""

from __future__ import annotations

import math

import numpy as np


def _range(max_range: float) -> float:
    v = float(max_range)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"max_range (m) must be positive and finite, got {max_range!r}")
    return v


def normalised(ranges, max_range: float):
    """``R' = 1 - R / max_range`` (paper 002 Eq. 5): 0 = nothing within range, 1 = touching; unchecked."""
    return 1.0 - ranges / max_range


def normalise(ranges, max_range: float) -> np.ndarray:
    """:func:`normalised` of a range image, every value in ``[0, max_range]`` (m)."""
    m = _range(max_range)
    r = np.asarray(ranges, dtype=float)
    bad = ~((r >= 0.0) & (r <= m))
    if bad.any():
        raise ValueError(f"ranges must lie in [0, {m:g}] m, got {r[bad].ravel()[0]!r}")
    return normalised(r, m)


def pooled_size(n: int, size: int = 2, stride: int = 2) -> int:
    """Output length of :func:`max_pool` along an axis of length ``n`` (the last window is padded): 15 -> 8."""
    return max(0, math.ceil((n - size) / stride)) + 1 if n > 0 else 0


def pooled(images, xp, size: int = 2, stride: int = 2):
    """2-D max pooling over the last two axes (paper 002 Fig. 3), ``size x size`` windows every ``stride`` cells
    (``stride <= size``), of numpy or torch arrays (``xp``); unchecked. The end of each axis is padded with copies of
    its last row or column, so that every cell is covered (15 x 15 -> 8 x 8 with the defaults): a copy never changes
    the maximum of a window, which always holds the cell copied."""
    out = [pooled_size(n, size, stride) for n in images.shape[-2:]]
    pad = [(o - 1) * stride + size - n for o, n in zip(out, images.shape[-2:])]
    if pad[0] > 0:
        images = xp.concat([images] + [images[..., -1:, :]] * pad[0], axis=-2)
    if pad[1] > 0:
        images = xp.concat([images] + [images[..., :, -1:]] * pad[1], axis=-1)
    span = [(o - 1) * stride + 1 for o in out]
    result = None
    for i in range(size):
        for j in range(size):
            window = images[..., i:i + span[0]:stride, j:j + span[1]:stride]
            result = window if result is None else xp.maximum(result, window)
    return result


def max_pool(image, size: int = 2, stride: int = 2) -> np.ndarray:
    """:func:`pooled` of one non-empty 2-D image, checked."""
    for label, v in (("size", size), ("stride", stride)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
            raise ValueError(f"pooling {label} must be a positive integer, got {v!r}")
    if stride > size:
        raise ValueError(f"pooling stride ({stride}) must not exceed the window size ({size}): cells would be skipped")
    x = np.asarray(image, dtype=float)
    if x.ndim != 2 or 0 in x.shape:
        raise ValueError(f"image must be a non-empty 2-D array, got shape {x.shape}")
    return pooled(x, np, int(size), int(stride))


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
