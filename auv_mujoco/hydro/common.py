"""What both hydrodynamics handles share: the pair check, control checks, and MuJoCo warnings raised in Python."""

from __future__ import annotations

import warnings

import mujoco
import numpy as np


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


class WarningWatch:
    """MuJoCo's warning counters of one ``MjData``; :meth:`surface` re-raises new ones as :class:`MujocoWarning`
    (reading them costs ~1 us each)."""

    def __init__(self, data: mujoco.MjData):
        self._warnings = data.warning
        self._counts = self._read()

    def _read(self):
        return [self._warnings[i].number for i in range(mujoco.mjtWarning.mjNWARNING)]

    def surface(self, t: float) -> None:
        """Warn for every MuJoCo warning raised since the last call, by simulated time ``t``."""
        counts = self._read()
        for i, (new, old) in enumerate(zip(counts, self._counts)):
            if new > old:
                warnings.warn(MujocoWarning(f"MuJoCo {mujoco.mjtWarning(i).name} x{new - old} by t={t:.4f} s "
                                            f"(info {self._warnings[i].lastinfo})"), stacklevel=4)
        self._counts = counts
