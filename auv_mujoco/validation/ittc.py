"""ITTC standard manoeuvres (ITTC 7.5-04-02-01, *Full Scale Manoeuvring Trials*) for a submerged vehicle: their
commands and their metrics, computed by the same functions from any trajectory ``dict(t, eta, nu)`` (``eta`` NED
[x, y, z, phi, theta, psi], ``nu`` FRD; ``auv_mujoco.references`` and :func:`auv_mujoco.validation.runs.trajectory`).

Every manoeuvre starts with a straight approach of ``approach`` s at the propeller command (the actuators start at
zero and the speed settles); the *first execute* is the rudder (or plane) step at ``t_0 = approach``. Headings are
unwrapped; ``Delta psi(t) = psi(t) - psi(t_0)``; positions are taken in the approach axes (origin at the execute
point, ``x`` along the approach heading). Crossings are interpolated linearly between samples. A submarine
manoeuvres in the horizontal plane with the rudder, planes at zero and no depth control.

* **Turning circle** (rudder ``delta`` held): *advance* = ``x`` and *transfer* = ``|y|`` where ``|Delta psi|`` first
  reaches 90 deg; *tactical diameter* = ``|y|`` at 180 deg; *steady radius* = least-squares (Kasa) circle through the
  track while ``|Delta psi|`` goes from 360 to 720 deg (the second circle); *depth change* (positive down) at 180 deg.
* **Zig-zag** ``delta/psi_s`` (closed loop, :func:`zigzag_command`): rudder ``+delta`` at ``t_0``; each time the
  heading change passes ``psi_s`` in the direction the rudder turns, the rudder is reversed (the 2nd, 3rd execute).
  *Initial turning time* (ITTC: time to the second execute) = ``t_2 - t_0``; *first overshoot angle* = the largest
  ``|Delta psi|`` beyond ``psi_s`` between the 2nd and 3rd executes; *second overshoot angle* the same between the
  3rd and 4th.
* **Pull-out**: rudder ``delta`` for ``turn`` s, then 0. *Steady yaw rate* = mean ``r`` over the 10 s before the
  return; *half-life* = time after the return for ``|r|`` to fall to half of that; *residual yaw rate* = mean ``r``
  over the last 10 s (zero for a straight-line stable vehicle, ITTC's "residual rate of turn").
* **Plane step** (stern planes ``delta_s`` held, rudder 0): pitch angle ``theta`` (bow up positive) and depth change
  (positive down) at the stated times after ``t_0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _check(spec, *positive):
    """Every field named in ``positive`` must be a positive finite number, ``approach`` non-negative."""
    for name in (*positive, "approach"):
        value = getattr(spec, name)
        if not (isinstance(value, int | float) and math.isfinite(value) and (value > 0 or name == "approach" and
                                                                             value == 0)):
            raise ValueError(f"{type(spec).__name__}.{name} = {value!r}: must be a positive finite number")


@dataclass(frozen=True)
class TurningCircle:
    """Rudder ``rudder`` (rad) held from ``approach`` s for ``seconds`` s in all."""

    rudder: float
    seconds: float
    approach: float = 20.0
    kind: str = "turning_circle"

    def __post_init__(self):
        _check(self, "rudder", "seconds")

    def surfaces(self, t, eta, nu):
        return (self.rudder if t >= self.approach else 0.0), 0.0

    @property
    def name(self):
        return f"turning circle {math.degrees(self.rudder):.0f} deg"


@dataclass(frozen=True)
class ZigZag:
    """Zig-zag ``rudder / switch`` (rad / rad), closed loop (:func:`zigzag_command`)."""

    rudder: float
    switch: float
    seconds: float
    approach: float = 20.0
    kind: str = "zigzag"

    def __post_init__(self):
        _check(self, "rudder", "switch", "seconds")

    @property
    def name(self):
        return f"zig-zag {math.degrees(self.rudder):.0f}/{math.degrees(self.switch):.0f}"


@dataclass(frozen=True)
class PullOut:
    """Rudder ``rudder`` (rad) from ``approach`` s for ``turn`` s, then 0 until ``seconds``."""

    rudder: float
    turn: float
    seconds: float
    approach: float = 20.0
    kind: str = "pull_out"

    def __post_init__(self):
        _check(self, "rudder", "turn", "seconds")

    def surfaces(self, t, eta, nu):
        return (self.rudder if self.approach <= t < self.approach + self.turn else 0.0), 0.0

    @property
    def name(self):
        return f"pull-out {math.degrees(self.rudder):.0f} deg"


@dataclass(frozen=True)
class PlaneStep:
    """Stern planes ``plane`` (rad) from ``approach`` s; pitch and depth read at ``times`` (s after the step)."""

    plane: float
    times: tuple
    approach: float = 20.0
    kind: str = "plane_step"

    def __post_init__(self):
        _check(self, "plane")
        if not self.times or not all(isinstance(s, int | float) and math.isfinite(s) and s > 0 for s in self.times):
            raise ValueError(f"PlaneStep.times = {self.times!r}: must be positive finite seconds after the step")

    @property
    def seconds(self):
        return self.approach + max(self.times)

    def surfaces(self, t, eta, nu):
        return 0.0, (self.plane if t >= self.approach else 0.0)

    @property
    def name(self):
        return f"stern-plane step {math.degrees(self.plane):.0f} deg"


def surfaces(spec):
    """A fresh ``(t, eta, nu) -> (rudder, plane)`` (rad) of manoeuvre ``spec``: one per run (the zig-zag's keeps
    state)."""
    return zigzag_command(spec) if spec.kind == "zigzag" else spec.surfaces


def zigzag_command(spec: ZigZag):
    """Closed-loop ``(t, eta, nu) -> (rudder, plane)`` of a zig-zag; call once per step, in time order."""
    state = {"psi0": None, "sign": 1.0, "turn": 0.0}

    def surfaces(t, eta, nu):
        psi = float(eta[5])
        if t < spec.approach:
            state["psi0"] = psi
            return 0.0, 0.0
        d = _wrap(psi - state["psi0"])
        if state["turn"] == 0.0:  # learn which way +rudder turns at the second execute
            if abs(d) >= spec.switch:
                state["turn"], state["sign"] = math.copysign(1.0, d), -1.0
        elif state["turn"] * state["sign"] * d >= spec.switch:
            state["sign"] = -state["sign"]
        return state["sign"] * spec.rudder, 0.0

    return surfaces


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def _crossing(t, x, level, start=0):
    """First time at or after index ``start`` where ``x`` reaches ``level`` from below (linear interpolation)."""
    idx = np.nonzero(x[start:] >= level)[0]
    if not len(idx):
        return None, None
    i = start + int(idx[0])
    if i == 0 or x[i - 1] >= level:
        return float(t[i]), i
    f = (level - x[i - 1]) / (x[i] - x[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1])), i


def _at(t, y, time):
    return float(np.interp(time, t, y))


def _start(traj, t0):
    t = np.asarray(traj["t"], dtype=float)
    eta = np.asarray(traj["eta"], dtype=float)
    if t[-1] < t0:
        raise ValueError(f"trajectory ends at {t[-1]:g} s, before the execute at {t0:g} s")
    psi = np.unwrap(eta[:, 5])
    psi0 = _at(t, psi, t0)
    x0, y0, z0 = (_at(t, eta[:, k], t0) for k in range(3))
    c, s = math.cos(psi0), math.sin(psi0)
    dx, dy = eta[:, 0] - x0, eta[:, 1] - y0
    return t, eta, psi - psi0, c * dx + s * dy, -s * dx + c * dy, eta[:, 2] - z0


def _need(time, what, traj_end):
    if time is None:
        raise ValueError(f"trajectory (to {traj_end:g} s) never reaches {what}: run it longer")
    return time


def circle_fit(x, y):
    """Least-squares (Kasa) circle through points: ``(xc, yc, R)``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    (xc, yc, c), *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    return float(xc), float(yc), float(math.sqrt(c + xc * xc + yc * yc))


def turning_metrics(traj, t0):
    """Advance, transfer, tactical diameter, steady radius (m) and depth change at 180 deg (m, down)."""
    t, _, dpsi, X, Y, Z = _start(traj, t0)
    a = np.abs(dpsi)
    out = {}
    t90, _ = _crossing(t, a, math.pi / 2)
    t90 = _need(t90, "90 deg of heading change", t[-1])
    t180 = _need(_crossing(t, a, math.pi)[0], "180 deg of heading change", t[-1])
    out["advance"] = _at(t, X, t90)
    out["transfer"] = abs(_at(t, Y, t90))
    out["tactical_diameter"] = abs(_at(t, Y, t180))
    i360, i720 = _crossing(t, a, 2 * math.pi)[1], _crossing(t, a, 4 * math.pi)[1]
    _need(i720, "720 deg of heading change", t[-1])
    out["steady_radius"] = circle_fit(X[i360:i720], Y[i360:i720])[2]
    out["depth_change_180"] = _at(t, Z, t180)
    return out


def zigzag_metrics(traj, t0, switch):
    """Initial turning time (s), first and second overshoot angles (deg) of a zig-zag with switch angle ``switch``."""
    t, _, dpsi, *_ = _start(traj, t0)
    i0 = int(np.searchsorted(t, t0))
    t2, i2 = _crossing(t, np.abs(dpsi), switch, i0)
    _need(t2, "the second execute", t[-1])
    turn = math.copysign(1.0, dpsi[i2])
    s = turn * dpsi
    t3, i3 = _crossing(t, -s, switch, i2)
    _need(t3, "the third execute", t[-1])
    t4, i4 = _crossing(t, s, switch, i3)
    _need(t4, "the fourth execute", t[-1])
    return {"initial_turning_time": t2 - t0,
            "overshoot_1": math.degrees(float(np.max(s[i2:i3])) - switch),
            "overshoot_2": math.degrees(float(np.max(-s[i3:i4])) - switch)}


def pullout_metrics(traj, t0, turn):
    """Steady yaw rate before the return, residual yaw rate at the end (deg/s) and the yaw-rate half-life (s)."""
    t, *_ = _start(traj, t0)
    r = np.asarray(traj["nu"], dtype=float)[:, 5]
    t_ret = t0 + turn
    before = (t >= t_ret - 10.0) & (t < t_ret)
    r_steady = float(np.mean(r[before]))
    after = int(np.searchsorted(t, t_ret))
    t_half, _ = _crossing(t, -np.abs(r) / abs(r_steady), -0.5, after)
    t_half = _need(t_half, "half the steady yaw rate after the return", t[-1])
    return {"steady_yaw_rate": math.degrees(r_steady), "half_life": t_half - t_ret,
            "residual_yaw_rate": math.degrees(float(np.mean(r[t >= t[-1] - 10.0])))}


def plane_step_metrics(traj, t0, times):
    """Pitch angle (deg, bow up) and depth change (m, down) at each of ``times`` (s after ``t0``)."""
    t, eta, _, _, _, Z = _start(traj, t0)
    out = {}
    for s in times:
        _need(None if t0 + s > t[-1] + 1e-9 else t0 + s, f"{s:g} s after the step", t[-1])
        out[f"pitch_{s:g}s"] = math.degrees(_at(t, eta[:, 4], t0 + s))
        out[f"depth_{s:g}s"] = _at(t, Z, t0 + s)
    return out


def metrics(spec, traj) -> dict:
    """The metrics of manoeuvre ``spec`` from trajectory ``traj``: ``{quantity: value}``."""
    if spec.kind == "turning_circle":
        return turning_metrics(traj, spec.approach)
    if spec.kind == "zigzag":
        return zigzag_metrics(traj, spec.approach, spec.switch)
    if spec.kind == "pull_out":
        return pullout_metrics(traj, spec.approach, spec.turn)
    if spec.kind == "plane_step":
        return plane_step_metrics(traj, spec.approach, spec.times)
    raise ValueError(f"unknown manoeuvre kind '{spec.kind}'")


#: Unit of each quantity (by prefix).
UNITS = {"advance": "m", "transfer": "m", "tactical_diameter": "m", "steady_radius": "m", "depth": "m",
         "initial_turning_time": "s", "overshoot": "deg", "steady_yaw_rate": "deg/s", "residual_yaw_rate": "deg/s",
         "half_life": "s", "pitch": "deg", "speed": "m/s"}


def unit(quantity: str) -> str:
    for prefix, u in UNITS.items():
        if quantity.startswith(prefix):
            return u
    raise ValueError(f"no unit for quantity '{quantity}'")
