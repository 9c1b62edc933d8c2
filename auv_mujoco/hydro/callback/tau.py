"""One evaluation of the hydrodynamics in the passive callback, by one of two evaluators of the same terms:

* :class:`KernelEvaluation` (where the compiled kernels run, :func:`auv_mujoco.hydro.available`): one call of
  :func:`auv_mujoco.hydro.plugin.apply.evaluate`, the plugin's own arithmetic, with the current this handle steps;
* :class:`PlantEvaluation` (``reference=True``, or where numba cannot run): the readable Python plant, the reference
  the kernels are held to, term by term in Python floats (about twice the time of the whole engine step).

Both read ``nu_r`` (FRD) from the hull's free joint and the current, add ``tau`` to ``qfrc_passive`` (world force at
the body origin, body torque), ``J^T M_A J`` and, off RK4, the implicit damping to the hull's block of ``data.M``,
then redo the factorisation.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from auv_mujoco.hydro.callback import damping
from auv_mujoco.hydro.callback.mass import HullBlock
from auv_mujoco.hydro.handles import block_addresses
from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.fossen import T6


class KernelEvaluation:
    """The compiled evaluation of one vehicle on one data: the plugin's resolved block, built here from the handle
    (which it does not keep: the dispatcher holds handles weakly, and a cycle would outlive their last user)."""

    NAME = "kernels"

    def __init__(self, handle):
        from auv_mujoco.hydro.plugin import abi, apply  # numba's: only where the compiled kernels run

        self._evaluate = apply.evaluate
        self._params = packed.pack(handle.plant)
        ints = np.zeros(abi.NRESOLVED, np.int64)
        ints[abi.R_BODY], ints[abi.R_DOF], ints[abi.R_NACT] = handle.body_id, handle.dof, len(handle.act_adr)
        ints[abi.R_ACT:abi.R_ACT + len(handle.act_adr)] = handle.act_adr
        ints[abi.R_MADR:abi.R_MADR + 21] = block_addresses(handle.model, handle.dof)
        self._ints, self._work = ints, np.zeros(abi.NSCRATCH)
        self._m, self._d = handle.model._address, handle.data._address

    def __call__(self, m, d, current) -> None:
        (cx, cy, cz), (ax, ay, az) = current.velocity, current.rate
        self._evaluate(self._m, self._d, self._params, self._ints, self._work, cx, cy, cz, ax, ay, az,
                       int(damping.IMPLICIT_DAMPING))


class PlantEvaluation:
    """The Python plant's evaluation of one vehicle on one data."""

    NAME = "plant"

    def __init__(self, handle):
        model, data = handle.model, handle.data
        self.plant = handle.plant
        self._xmat = data.xmat[handle.body_id]
        self._qvel = data.qvel[handle.dof:handle.dof + 6]
        self._qfrc = data.qfrc_passive[handle.dof:handle.dof + 6]
        self._act_adr = handle.act_adr
        R = self._xmat.reshape(3, 3)
        self._block = HullBlock(model, data, handle.dof, R, T6 @ self.plant.M_A @ T6)  # M_A in FLU
        self._damping = damping.ImplicitDamping(self.plant, self._block)

    def __call__(self, m, d, current) -> None:
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = self._xmat.tolist()
        vx, vy, vz, p, q, r = self._qvel.tolist()
        cx, cy, cz = current.velocity
        wx, wy, wz = vx - cx, vy - cy, vz - cz
        ax, ay, az = current.rate
        act = d.act.tolist()
        if not math.isfinite(math.fsum(act)):
            return  # a NaN control reached the lag state; MuJoCo warns (BADCTRL) and resets
        # nu_r in FRD: T6 fossen.body_velocity(R, qvel, v_c), unrolled into scalars on this hot path (tests/test_hook.py
        # holds it to the reference).
        nu_r = (r0 * wx + r3 * wy + r6 * wz, -(r1 * wx + r4 * wy + r7 * wz), -(r2 * wx + r5 * wy + r8 * wz),
                p, -q, -r)
        act = [act[i] for i in self._act_adr]
        dVc = (r0 * ax + r3 * ay + r6 * az, -(r1 * ax + r4 * ay + r7 * az), -(r2 * ax + r5 * ay + r8 * az))
        tau = self.plant.tau(nu_r, (-r6, r7, r8), act, dVc)  # (-r6, r7, r8): world z-down axis in body FRD
        self._block.add_added_mass()
        # RK4's stages need the true acceleration; IMPLICIT_DAMPING = False: the explicit damping, for comparisons
        if damping.IMPLICIT_DAMPING and m.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
            self._damping.add(m.opt.timestep, nu_r, act, dVc, tau)
        fx, fy, fz = tau[0], -tau[1], -tau[2]  # FRD -> FLU
        f = self._qfrc  # free joint: world force at the body origin, torque in the body frame
        f[0] += r0 * fx + r1 * fy + r2 * fz
        f[1] += r3 * fx + r4 * fy + r5 * fz
        f[2] += r6 * fx + r7 * fy + r8 * fz
        f[3] += tau[3]
        f[4] -= tau[4]
        f[5] -= tau[5]
        mujoco.mj_factorM(m, d)
        if d.nefc:
            mujoco.mj_projectConstraint(m, d)
