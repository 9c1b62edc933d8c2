"""Common part of every vehicle plant: added-mass bookkeeping and buoyancy, in Fossen's FRD body frame.

A plant is a pure object: built from parameters, it maps ``(nu_r, down, act, dVc)`` to the generalised force
``tau`` (FRD, about the body origin CO) that MuJoCo does not compute itself. MuJoCo supplies the rigid-body
dynamics ``M_RB nu_dot + C_RB(nu) nu`` and the weight ``W`` at the centre of gravity; the plant supplies
``-M_A nu_r_dot`` (through the mass matrix plus :meth:`added_mass_bias`), buoyancy, and the vehicle's own
hydrodynamic, control-surface and propulsion terms (:meth:`tau_hydro`).

Hot path: these methods run at every physics evaluation, so they work on Python floats with precomputed
sparse coefficient lists; numpy versions of the same terms live in :mod:`auv_mujoco.hydro.model.fossen` and the
tests check one against the other.
"""

from __future__ import annotations

import numpy as np

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.model import limits

#: The implicit damping's weight of the next step's velocity where a damping term is stiff: 1/2, the trapezoidal rule
#: (second order in the damping terms, A-stable).
IMPLICIT_THETA = 0.5
#: Stiffness ``x = h d_i / m_i`` (timestep times damping rate on axis ``i``) from which a term is made implicit, and
#: from which it is fully so. An explicit step of ``x`` multiplies that velocity by ``1 - x``: it diverges beyond 2,
#: and below 1 it is stable and as accurate as it was validated. Measured (2026-12-15, before this weight): making every
#: term implicit moved the ECA A9's worst error against the reference at 10 ms from 0.018 % of the distance run to
#: 0.062 % (trapezoidal) or 0.106 % (backward Euler), and every released policy's episodes; the ECA's roll reaches
#: the threshold only at 4.3 m/s, above its 3.71 m/s top speed (x = 0.276 per m/s at 10 ms); the NPS AUV's largest,
#: also roll, is 0.021 per m/s at 20 ms.
IMPLICIT_FROM, IMPLICIT_FULL = 1.2, 2.0


@njit(cache=True, nogil=True)
def implicit_weight(x):
    """Weight ``theta(x)`` of the implicit damping on an axis of stiffness ``x = h d / m``: 0 up to
    :data:`IMPLICIT_FROM`, :data:`IMPLICIT_THETA` from :data:`IMPLICIT_FULL` on, a smoothstep between (so the
    dynamics stay smooth in the state). The step is then stable for every ``x``: ``|1 - x / (1 + theta x)| < 1``."""
    if not x > IMPLICIT_FROM:  # NaN too
        return 0.0
    if x >= IMPLICIT_FULL:
        return IMPLICIT_THETA
    s = (x - IMPLICIT_FROM) / (IMPLICIT_FULL - IMPLICIT_FROM)
    return IMPLICIT_THETA * s * s * (3.0 - 2.0 * s)


def sparse_entries(A, tol: float = 0.0) -> tuple[tuple[int, int, float], ...]:
    """Non-zero ``(row, col, value)`` entries of a matrix, for cheap scalar mat-vecs."""
    A = np.asarray(A, dtype=float)
    return tuple((int(i), int(j), float(A[i, j])) for i, j in zip(*np.nonzero(np.abs(A) > tol)))


class Plant:
    """Base plant: added mass ``M_A`` (6x6 FRD, kg / kg m / kg m^2), buoyancy ``B`` (N) at ``r_bb`` (m, FRD).

    Subclasses set :attr:`controls` (the actuator names they read, in order) and implement :meth:`tau_hydro`.
    """

    controls: tuple[str, ...] = ()

    def __init__(self, M_A, buoyancy: float, r_bb):
        M_A = np.asarray(M_A, dtype=float)
        if M_A.shape != (6, 6) or not limits.symmetric_psd(M_A.ravel(), 0):
            raise ValueError("added mass M_A must be a symmetric positive semi-definite 6x6 matrix")
        self.M_A = M_A
        self.B = float(buoyancy)
        self.r_bb = tuple(float(x) for x in r_bb)
        # Only the first three columns enter the frame bias (linear acceleration terms).
        self._MA_lin = tuple((i, j, a) for i, j, a in sparse_entries(M_A) if j < 3)

    def added_mass_bias(self, omega, v_r, dVc_body):
        """``M_A [omega x v_r + R^T dV_c/dt; 0]`` (see :func:`fossen.added_mass_frame_bias`)."""
        p, q, r = omega
        u, v, w = v_r
        a = (q * w - r * v + dVc_body[0], r * u - p * w + dVc_body[1], p * v - q * u + dVc_body[2])
        out = [0.0] * 6
        for i, j, m in self._MA_lin:
            out[i] += m * a[j]
        return out

    def buoyancy_force(self, down):
        """``-g(eta)`` of the buoyancy alone: ``f_b = -B down`` at ``r_bb``; ``down`` = world z-down axis in FRD."""
        B = self.B
        fx, fy, fz = -B * down[0], -B * down[1], -B * down[2]
        x, y, z = self.r_bb
        return [fx, fy, fz, y * fz - z * fy, z * fx - x * fz, x * fy - y * fx]

    def tau_hydro(self, nu_r, act):  # pragma: no cover - abstract
        """Hydrodynamic, control and propulsion forces (FRD) from ``nu_r`` and actuator states ``act``."""
        raise NotImplementedError

    def damping_diagonal(self, nu_r, act):  # pragma: no cover - abstract
        """The fast damping terms' rates ``d_i >= 0`` (FRD; N s/m, N m s): an estimate of ``-d tau_i / d nu_r,i``.

        With implicit integrators (Euler, implicit, implicitfast) the MuJoCo side adds ``h J^T diag(theta_i d_i) J``
        to the mass matrix, ``theta_i`` = :func:`implicit_weight` of the axis' stiffness ``h d_i / m_i`` (``m_i``
        its inertia with added mass), which makes the stiff terms implicit as MuJoCo makes joint damping: the step
        solves ``(M + M_A + h D_theta) a = f + damping_bias``. Steady states are unchanged; the speed-proportional
        roll and fin damping, stiff at high speed, then cannot diverge. Clamped at 0 so that the mass matrix stays
        positive definite."""
        raise NotImplementedError

    @staticmethod
    def damping_bias(h, damping, nu_r, dVc_body):
        """Force (FRD) that keeps ``h J^T diag(damping) J`` in the mass matrix from damping the frame's motion.

        The implicit term damps the change of ``nu_r`` over a step, ``h (J a - [omega x v_r + R^T dV_c/dt; 0])``;
        the mass-matrix term alone would also damp the rotation of the world-frame velocity in a turn (the
        centripetal acceleration), so its second part is added back here: ``h d_i [omega x v_r + dVc]_i``, the
        same frame term as :meth:`added_mass_bias`."""
        u, v, w, p, q, r = nu_r
        return (h * damping[0] * (q * w - r * v + dVc_body[0]), h * damping[1] * (r * u - p * w + dVc_body[1]),
                h * damping[2] * (p * v - q * u + dVc_body[2]))

    def tau(self, nu_r, down, act, dVc_body=(0.0, 0.0, 0.0)):
        """Everything the plant adds to MuJoCo's equations, FRD, about CO."""
        t = self.tau_hydro(nu_r, act)
        b = self.buoyancy_force(down)
        a = self.added_mass_bias(nu_r[3:], nu_r[:3], dVc_body)
        return [t[i] + b[i] + a[i] for i in range(6)]
