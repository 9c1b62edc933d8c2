"""The implicit damping on the Python plant's evaluation: ``h J^T D_theta J`` into the hull's block of ``data.M``
(``D_theta = diag(theta_i d_i)``, ``d`` = ``plant.damping_diagonal``, ``theta_i`` = ``implicit_weight`` of the axis'
stiffness) with its frame term ``plant.damping_bias`` into ``tau``, as :mod:`auv_mujoco.hydro.plugin.apply` does.
"""

from __future__ import annotations

from auv_mujoco.hydro.model.plant import IMPLICIT_FROM, implicit_weight

#: False: the damping stays explicit in the callback, both evaluators (benchmarks/stability_sweep.py compares); the
#: plugin always makes it implicit.
IMPLICIT_DAMPING = True


class ImplicitDamping:
    """The stiff damping terms of ``plant`` into ``block`` (a :class:`~auv_mujoco.hydro.callback.mass.HullBlock`)."""

    def __init__(self, plant, block):
        self.plant, self._block = plant, block
        self._inertia_floor = None  # half the axis inertia at the first evaluation (data.M is unset before it)
        self._bound = getattr(plant, "damping_bound", None)  # cheap, where the diagonal is costly

    def add(self, h, nu_r, act, dVc, tau) -> None:
        """Skipped, as the plugin's weights would be exactly 0, while every axis is below half the threshold
        stiffness against half its inertia at the first evaluation (moving fins change it by far less)."""
        if self._inertia_floor is None:
            self._inertia_floor = [0.5 * IMPLICIT_FROM * mk for mk in self._block.axis_inertia()]
        bound = self._bound
        if bound is not None and all(h * bk <= fk for bk, fk in zip(bound(nu_r), self._inertia_floor)):
            return
        damping = self.plant.damping_diagonal(nu_r, act)
        if all(h * dk <= fk for dk, fk in zip(damping, self._inertia_floor)):
            return
        damping = [implicit_weight(h * dk / mk) * dk for dk, mk in zip(damping, self._block.axis_inertia())]
        bx, by, bz = self.plant.damping_bias(h, damping, nu_r, dVc)
        tau[0] += bx
        tau[1] += by
        tau[2] += bz
        self._block.add_damping(h, damping)
