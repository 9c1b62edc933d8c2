"""What the engines' handles share: their protocol (:class:`HydrodynamicsHandle`), the pair and control checks, the
hull's velocities and block of ``M``, and MuJoCo's warnings raised in Python."""

from __future__ import annotations

import warnings
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np

from auv_mujoco.hydro.model.fossen import body_velocity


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


class VehicleHandle:
    """What the CPU handles of one vehicle on one ``MjData`` share (``_R``, ``_qvel``: views of the data; ``current``
    an :class:`~auv_mujoco.hydro.model.current.OceanCurrent`): their part of :class:`HydrodynamicsHandle`."""

    def set_current(self, mean=(0.0, 0.0, 0.0), sigma=0.0, mu=0.0) -> None:
        """A new current (world frame, m/s; ``sigma`` m/s, ``mu`` 1/s), drawing from the present one's generator."""
        from auv_mujoco.hydro.model.current import OceanCurrent
        self.current = OceanCurrent(mean, sigma, mu, rng=self.current.rng)

    def current_velocity(self) -> np.ndarray:
        """(3,) the current's velocity now (world frame, m/s)."""
        return np.array(self.current.velocity)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.detach()

    def __repr__(self) -> str:
        how = f", evaluator={self.evaluator!r}" if hasattr(self, "evaluator") else ""
        return (f"<{type(self).__name__} ENGINE={self.ENGINE!r}{how} vehicle={self.prefix!r} "
                f"{'attached' if self.attached else 'detached'}>")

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


_TRIL = np.tril_indices(6)


def block_addresses(model: mujoco.MjModel, dof: int) -> np.ndarray:
    """Addresses in the sparse ``data.M`` of the 6x6 lower-triangular block at ``dof``, in ``tril`` order."""
    idx = []
    for i, j in zip(*_TRIL):
        row = dof + i
        adr = model.M_rowadr[row]
        cols = list(model.M_colind[adr:adr + model.M_rownnz[row]])
        idx.append(adr + cols.index(dof + j))
    return np.array(idx)


@runtime_checkable
class HydrodynamicsHandle(Protocol):
    """What every engine's handle offers: :class:`~auv_mujoco.hydro.callback.handle.Hydrodynamics` (``ENGINE``
    ``"callback"``), :class:`~auv_mujoco.hydro.plugin.handle.PluginHydrodynamics` (``"plugin"``) and, batched over
    worlds, :class:`~auv_mujoco.hydro.mjwarp.handle.WarpHydrodynamics` (``"mjwarp"``). A context manager: leaving it
    detaches. ``current_velocity()`` is (3,) on the CPU handles (world frame, m/s) and (nworld, nvehicle, 3) batched."""

    ENGINE: str
    attached: bool

    @property
    def plant(self): ...

    def step(self, nstep: int = 1) -> None: ...

    def set_current(self, mean=(0.0, 0.0, 0.0), sigma=0.0, mu=0.0) -> None: ...

    def current_velocity(self) -> np.ndarray: ...

    def detach(self) -> None: ...

    def __enter__(self): ...

    def __exit__(self, *exc) -> None: ...
