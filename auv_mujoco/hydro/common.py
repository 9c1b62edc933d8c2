"""What both hydrodynamics handles share: the pair check, control checks, and MuJoCo warnings raised in Python."""

from __future__ import annotations

import warnings

import mujoco
import numpy as np

from auv_mujoco.hydro.fossen import body_velocity


class MujocoWarning(RuntimeWarning):
    """A warning MuJoCo raised in an attached simulation (bad qacc, contact overflow, ...)."""


def check_pair(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """ValueError unless ``data`` was made for ``model`` (a foreign pair makes the forces index out of range)."""
    sizes = {"qpos": model.nq, "qvel": model.nv, "act": model.na, "ctrl": model.nu, "M": model.nM,
             "xmat": model.nbody}
    wrong = [f"{k} {len(getattr(data, k))} != {n}" for k, n in sizes.items() if len(getattr(data, k)) != n]
    if data.signature != model.signature:
        wrong.insert(0, f"signature {data.signature} != {model.signature}")
    if wrong:
        raise ValueError(f"this MjData was not made for this MjModel ({', '.join(wrong)}); use mujoco.MjData(model)")


def check_controls(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """ValueError naming every actuator whose ``ctrl`` is NaN or infinite."""
    ctrl = data.ctrl
    if not np.all(np.isfinite(ctrl)):
        bad = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or str(i): float(ctrl[i])
               for i in np.flatnonzero(~np.isfinite(ctrl))}
        raise ValueError(f"non-finite control: {bad}")


class HullVelocities:
    """What every handle of one vehicle and one ``MjData`` tells of its hull (``_R``, ``_qvel``: views of the data)."""

    def body_velocity(self):
        """``nu`` (FLU: u, v, w, p, q, r; m/s, rad/s) of the hull now, over ground."""
        return body_velocity(self._R, self._qvel)

    def body_velocity_relative(self):
        """``nu_r`` (FLU: u, v, w, p, q, r; m/s, rad/s) of the hull now, relative to the current."""
        return body_velocity(self._R, self._qvel, np.asarray(self.current.velocity))


class WarningWatch:
    """MuJoCo's warning counters of one ``MjData``; :meth:`surface` re-raises new ones as :class:`MujocoWarning`."""

    def __init__(self, data: mujoco.MjData):
        self._warnings = data.warning
        self._number = data.warning.number  # a view: one read of all counters (~0.5 us; per item ~0.7 us each)
        self._counts = self._number.copy()

    def surface(self, t: float) -> None:
        """Warn for every MuJoCo warning raised since the last call, by simulated time ``t``."""
        counts = self._number
        if np.array_equal(counts, self._counts):
            return
        for i in np.flatnonzero(counts > self._counts):
            warnings.warn(MujocoWarning(f"MuJoCo {mujoco.mjtWarning(i).name} x{counts[i] - self._counts[i]} by "
                                        f"t={t:.4f} s (info {self._warnings[i].lastinfo})"), stacklevel=4)
        self._counts = counts.copy()
