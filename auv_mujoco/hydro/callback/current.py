"""The ocean current of the passive callback: an :class:`~auv_mujoco.hydro.model.current.OceanCurrent` stepped by the
data's own time, since the callback sees every evaluation and nothing else. One step per physics step (as the
plugin's kernel takes one draw per step, :mod:`auv_mujoco.hydro.plugin.current`); RK4's four evaluations at a step
see one current; time running back (a reset by the user, or by MuJoCo after a bad state) redraws it."""

from __future__ import annotations

#: MuJoCo's warnings are checked every this many steps (and on every reset and detach).
WARNING_CHECK_INTERVAL = 100


class CurrentClock:
    """The time the current was last stepped to, for one handle (``surface(t)``: its MuJoCo warnings by time ``t``)."""

    def __init__(self, t: float, surface):
        self.t, self._surface, self._steps = t, surface, 0

    def advance(self, current, m, d) -> None:
        """``current`` at ``d.time``, and ``m.opt.wind`` with it."""
        t = d.time
        if t < self.t:
            current.reset()
            # d.time is already the reset's: a divergence happened by the last time seen before it
            self._surface(self.t)
            self.t = t
            m.opt.wind[:] = current.velocity
        elif t - self.t >= 0.999 * m.opt.timestep:
            current.step(t - self.t)
            self.t = t
            self._steps += 1
            if self._steps % WARNING_CHECK_INTERVAL == 0:
                self._surface(t)
            if current.stochastic:
                m.opt.wind[:] = current.velocity
