"""The hull's 6x6 block of MuJoCo's mass matrix, where the Python path writes added mass and implicit damping.

The free joint's coordinates are the world velocity of the body origin and the body angular velocity, so a body-
frame matrix ``A`` (FLU) enters as ``J^T A J`` with ``J = blockdiag(R^T, I)`` (``R`` body to world). The compiled
plugin writes the same entries (``hydro/plugin/mass.py``); ``tests/test_plugin.py`` holds the two together.
"""

from __future__ import annotations

import mujoco
import numpy as np

from auv_mujoco.hydro.handles import block_addresses

_TRIL = np.tril_indices(6)
_TRIL_FLAT = np.ravel_multi_index(_TRIL, (6, 6))


class HullBlock:
    """Writes ``J^T A J`` into the hull's block of ``data.M``; ``R`` is a live (3, 3) view of the hull's ``xmat``."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, dof: int, R: np.ndarray, M_A_flu: np.ndarray):
        idx = block_addresses(model, dof)
        # Views into MjData's fixed buffers, made once: the hot path then touches no MuJoCo attribute.
        self._index = idx
        self._contiguous = data.M[idx[0]:idx[0] + 21] if np.array_equal(idx, idx[0] + np.arange(21)) else None
        self._data, self._R, self._MA = data, R, M_A_flu
        self._G = np.eye(6)
        self._G3 = self._G[:3, :3]
        self._GMA = np.empty((6, 6))
        self._B = np.empty((6, 6))

    def _add(self, block):
        if self._contiguous is not None:
            self._contiguous += block
        else:
            self._data.M[self._index] += block

    def add_added_mass(self) -> None:
        """``J^T M_A J``: the added mass as seen by the free joint's coordinates."""
        self._G3[:] = self._R
        np.matmul(self._G, self._MA, out=self._GMA)
        np.matmul(self._GMA, self._G.T, out=self._B)
        self._add(self._B.take(_TRIL_FLAT))

    def axis_inertia(self) -> list[float]:
        """Inertia on each body axis (FLU; kg, kg m^2) as the block now holds it, added mass included: the
        diagonal of ``J^-T M J^-1``, i.e. ``R[:, i]^T M_ll R[:, i]`` for the linear axes."""
        v = self._data.M[self._index]  # tril order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) ... (5,5)
        M_ll = np.array(((v[0], v[1], v[3]), (v[1], v[2], v[4]), (v[3], v[4], v[5])))
        return [*np.einsum("ai,ab,bi->i", self._R, M_ll, self._R).tolist(), float(v[9]), float(v[14]), float(v[20])]

    def add_damping(self, h: float, damping) -> None:
        """``h J^T diag(damping) J`` (implicit damping, :meth:`Plant.damping_diagonal`):
        ``[R diag(d_lin) R^T, 0; 0, diag(d_ang)]``; a diagonal is the same in FRD and FLU."""
        B = self._B
        np.matmul(self._R * damping[:3], self._R.T, out=B[:3, :3])
        B[3:, :3] = 0.0
        B[:3, 3:] = 0.0
        B[3:, 3:] = np.diag(damping[3:])
        B *= h
        self._add(B.take(_TRIL_FLAT))
