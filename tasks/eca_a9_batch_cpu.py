"""Paper 000's ECA A9 posture and position tasks over N worlds in numpy, for the CPU batched env
(:mod:`~auv_mujoco.tasks.batch_env`): the registry's ``batch`` column of the tasks."""

from __future__ import annotations

import numpy as np

from auv_mujoco.tasks import eca_a9_terms as terms
from auv_mujoco.tasks.eca_a9_control import Position, Posture


class BatchTerms:
    """:class:`Posture` and :class:`Position` over N worlds in numpy, for the CPU batched env
    (:mod:`~auv_mujoco.tasks.batch_env`): each world's target and the terms of :mod:`eca_a9_terms`. The trajectory
    task has none yet (its path frame is written for one world)."""

    READS_SENSORS = False  # the state alone: the batch computes no sensor

    def __init__(self, env, num_envs: int):
        self.task = task = env.task
        if not isinstance(task, (Posture, Position)):
            raise ValueError(f"the CPU batched env has no {type(task).__name__} yet: use the per-world vector env")
        self.span = task.span(env.physics)
        self.target, self.last_l1 = np.zeros((num_envs, 3)), np.zeros(num_envs)

    def episode(self, i: int, env) -> None:
        self.target[i] = env.task.target
        if isinstance(self.task, Posture):
            self.last_l1[i] = env.task._last_error_l1

    def map_action(self, physical):
        return physical

    def step(self, state, physical, previous, diverged):
        """``(reward terms, signals, observation)`` of every world after a control step."""
        task, hull = self.task, state.hull
        failed = terms.failed(hull.pos, task.region_radius)
        if isinstance(task, Posture):
            e = terms.posture_error(hull.R, self.target, np)
            shaped = terms.posture_shaping(task, e, terms.to_body(hull.R, hull.vel)[:, 0], self.last_l1, np)
            self.last_l1 = np.abs(e).sum(-1)
            own, signals, self._success = terms.posture_observation(e, np), terms.posture_signals(e, np), None
        else:
            n, d = terms.relative(hull.pos, self.target, np)
            shaped = terms.position_shaping(task, hull, n, d, np)
            own, signals = terms.position_observation(hull.R, n, d, np), {"position_error": d}
            self._success = d < task.success_radius
            signals = {"success": self._success * 1.0, **signals}
        self._failed = failed
        shaped.update(terms.common_shaping(hull.omega, physical, previous, self.span, failed, np))
        signals = {**({"success": signals.pop("success")} if "success" in signals else {}),
                   "failure": failed * 1.0, **signals}
        obs = np.concatenate([own, terms.common_observation(hull, state.act, np)], axis=-1)
        return terms.weighted(task.weights, shaped), signals, obs

    def ended(self, reward):
        return self._failed if self._success is None else self._failed | self._success
