"""Episode metrics: returns and success, the task's error signals, and control-signal smoothness.

Smoothness follows paper 001 (MSE between the control signal and a fitted smooth signal ``a + b sin(2 pi f t +
phi)``), plus the fraction of control power above a cut-off frequency and the total variation. Pure functions.
"""

from __future__ import annotations

import numpy as np


def fit_sinusoid(t, u, frequencies=None):
    """Least-squares ``a + b sin(2 pi f t + phi)`` over a grid of ``f`` (Hz); returns (fitted, f)."""
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    if frequencies is None:
        dt = np.median(np.diff(t)) if len(t) > 1 else 1.0
        frequencies = np.linspace(0.0, 0.5 / dt, 400)
    best, best_err, best_f = None, np.inf, 0.0
    for f in frequencies:
        A = np.column_stack([np.ones_like(t), np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
        coef, *_ = np.linalg.lstsq(A, u, rcond=None)
        fit = A @ coef
        err = float(np.mean((u - fit) ** 2))
        if err < best_err - 1e-15:
            best, best_err, best_f = fit, err, f
    return best, best_f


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
