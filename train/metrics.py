"""Episode metrics: returns and success, the task's error signals, and control-signal smoothness.

Smoothness follows paper 001 (MSE between the control signal and a fitted smooth signal ``a + b sin(2 pi f t +
phi)``), plus the fraction of control power above a cut-off frequency and the total variation. Pure functions.
"""

from __future__ import annotations

import numpy as np


def _sinusoid_fit(t, u, f):
    """Least-squares ``a + b sin(2 pi f t) + c cos(2 pi f t)`` at the frequency ``f`` (Hz): (fitted, MSE)."""
    w = 2 * np.pi * f * t
    basis = np.column_stack([np.ones_like(t), np.sin(w), np.cos(w)])
    coef, *_ = np.linalg.lstsq(basis, u, rcond=None)
    fit = basis @ coef
    return fit, float(np.mean((u - fit) ** 2))


def fit_sinusoid(t, u, frequencies=None, band=None):
    """Least-squares ``a + b sin(2 pi f t + phi)``, the frequency ``f`` (Hz) included; returns (fitted, f).

    ``f`` is solved for: candidates on a grid of a twentieth of ``1/T`` (``T``: the record's span) up to
    ``3/T``, where a record holds too few periods for a periodogram, and around the three highest peaks of an
    8x zero-padded periodogram up to the Nyquist frequency; the best is refined by a bounded scalar search. So a
    sinusoid at any frequency the samples resolve, even one cycle in the record, is removed (a fixed grid with a
    step above the signal's own frequency cannot represent it). ``band``: ``(lo, hi)`` (Hz), solve for ``f`` in
    that band only (a grid of 200 steps, refined); ``frequencies``: search only these.
    """
    from scipy.optimize import minimize_scalar

    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    if frequencies is not None:
        best = min(frequencies, key=lambda f: _sinusoid_fit(t, u, f)[1])
        return _sinusoid_fit(t, u, best)[0], float(best)
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    if len(t) < 4 or span <= 0:
        return np.full_like(u, u.mean() if len(u) else 0.0), 0.0
    dt = float(np.median(np.diff(t)))
    if band is not None:
        lo, hi = float(band[0]), float(band[1])
        if not 0.0 <= lo < hi:
            raise ValueError(f"band must be (lo, hi) with 0 <= lo < hi (Hz), got {band!r}")
        step = (hi - lo) / 200
        candidates = list(np.linspace(lo, hi, 201))
    else:
        lo, hi, step = 0.0, 0.5 / dt, 1.0 / (20 * span)
        candidates = list(np.arange(0.0, min(3.0 / span, hi), step))
        power = np.abs(np.fft.rfft(u - u.mean(), 8 * len(u))) ** 2
        freqs = np.fft.rfftfreq(8 * len(u), dt)
        for k in np.argsort(power)[-3:]:
            candidates += list(np.clip(freqs[k] + np.linspace(-1.0, 1.0, 21) / span, 0.0, hi))
    mse = lambda f: _sinusoid_fit(t, u, f)[1]  # noqa: E731
    f0 = min(candidates, key=mse)
    res = minimize_scalar(mse, method="bounded", bounds=(max(f0 - step, lo), min(f0 + step, hi)),
                          options=dict(xatol=1e-4 * step))
    f = float(res.x) if res.fun < mse(f0) else float(f0)
    return _sinusoid_fit(t, u, f)[0], f


def smoothness(t, u, cutoff_hz=None):
    """Control-signal smoothness of a 1-D signal sampled at times ``t``.

    Returns ``mse_to_smooth`` (paper 001), ``high_freq_power_fraction`` (power above ``cutoff_hz``, default a
    tenth of the Nyquist frequency, mean removed) and ``total_variation`` (sum of |u_{k+1} - u_k|).
    """
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    if len(u) < 4:
        return dict(mse_to_smooth=0.0, high_freq_power_fraction=0.0, total_variation=float(np.abs(np.diff(u)).sum()))
    fit, _ = fit_sinusoid(t, u)
    dt = float(np.median(np.diff(t)))
    spectrum = np.abs(np.fft.rfft(u - u.mean())) ** 2
    freqs = np.fft.rfftfreq(len(u), dt)
    cutoff = 0.1 * (0.5 / dt) if cutoff_hz is None else cutoff_hz
    total = spectrum.sum()
    return dict(mse_to_smooth=float(np.mean((u - fit) ** 2)),
                high_freq_power_fraction=float(spectrum[freqs > cutoff].sum() / total) if total > 0 else 0.0,
                total_variation=float(np.abs(np.diff(u)).sum()))


FLAGS = ("success", "collision", "crash", "failure")  # per-step 0/1 signals: reported as "did it happen"


def episode_metrics(history: dict, control_names, degrees=()) -> dict:
    """Aggregate one episode's per-step record.

    ``history``: ``t`` (s), ``reward``, ``action`` (physical units, N x k), and every task signal (N,) as
    reported in ``info`` (errors: MSE, mean |.|, max |.|; ``FLAGS``: any, and ``time_to_success_s`` where the
    episode succeeds). Signals named
    in ``degrees`` are converted from rad to deg first.
    """
    t = np.asarray(history["t"])
    out = {"return": float(np.sum(history["reward"]))}
    out.update(length=len(t), duration_s=float(t[-1] - t[0]) if len(t) else 0.0)
    for name, values in history["signals"].items():
        v = np.asarray(values, dtype=float)
        if name in FLAGS:
            out[name] = bool(np.any(v > 0))
            if name == "success" and out[name]:
                out["time_to_success_s"] = float(t[np.argmax(v > 0)])
            continue
        if name in degrees:
            v = np.degrees(v)
        out[f"{name}_mse"] = float(np.mean(v**2))
        out[f"{name}_mean_abs"] = float(np.mean(np.abs(v)))
        out[f"{name}_max_abs"] = float(np.max(np.abs(v)))
    actions = np.asarray(history["action"], dtype=float).reshape(len(t), -1)
    for j, name in enumerate(control_names):
        u = np.degrees(actions[:, j]) if name in degrees else actions[:, j]
        for k, value in smoothness(t, u).items():
            out[f"{name}_{k}"] = value
    return out
