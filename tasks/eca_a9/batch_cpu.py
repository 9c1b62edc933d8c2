"""Paper 000's ECA A9 tasks over N worlds in numpy, for the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`):
the registry's ``batch`` column of the tasks."""

from __future__ import annotations

import numpy as np

from auv_mujoco.tasks.eca_a9 import terms
from auv_mujoco.tasks.eca_a9.paths import path_frame
from auv_mujoco.tasks.eca_a9.task import Position, Posture, Trajectory


class BatchTerms:
    """:class:`Posture`, :class:`Position` and :class:`Trajectory` over N worlds in numpy: each world's target (or
    path) and the terms of :mod:`~auv_mujoco.tasks.eca_a9.terms`."""

    READS_SENSORS = False  # the state alone: the batch computes no sensor

    def __init__(self, env, num_envs: int):
        self.task = task = env.task
        if not isinstance(task, (Posture, Position, Trajectory)):
            raise ValueError(f"the CPU batched env has no {type(task).__name__}: use the per-world vector env")
        self.span = task.span(env.physics)
        self.target, self.last_l1 = np.zeros((num_envs, 3)), np.zeros(num_envs)
        self.paths: dict = {}  # Path.parameters() entry -> (N, ...), the trajectory's

    def episode(self, i: int, env) -> None:
        task = env.task
        if isinstance(task, Trajectory):
            for k, v in task.path.parameters().items():
                v = np.asarray(v, dtype=float)
                if k not in self.paths:
                    self.paths[k] = np.zeros((len(self.last_l1), *v.shape))
                self.paths[k][i] = v
            return
        self.target[i] = task.target
        if isinstance(task, Posture):
            self.last_l1[i] = task._last_error_l1

    def map_action(self, physical):
        return physical

    def step(self, state, physical, previous, diverged):
        """``(reward terms, signals, observation)`` of every world after a control step."""
        task, hull = self.task, state.hull
        failed, self._success = terms.failed(hull.pos, task.region_radius), None
        if isinstance(task, Posture):
            e = terms.posture_error(hull.R, self.target, np)
            shaped = terms.posture_shaping(task, e, terms.to_body(hull.R, hull.vel)[:, 0], self.last_l1, np)
            self.last_l1 = np.abs(e).sum(-1)
            own, signals = terms.posture_observation(e, np), terms.posture_signals(e, np)
        elif isinstance(task, Position):
            n, d = terms.relative(hull.pos, self.target, np)
            shaped = terms.position_shaping(task, hull, n, d, np)
            own, signals = terms.position_observation(hull.R, n, d, np), {"position_error": d}
            self._success = d < task.success_radius
            signals = {"success": self._success * 1.0, **signals}
        else:
            s = task.path_speed * state.time  # as the single task's reference(): the arc length at the world's time
            p, t = path_frame(self.paths, s, np)
            failed = failed | terms.lost(hull.pos, p, task.max_path_error, np)
            shaped = terms.trajectory_shaping(task, hull, p, t, np)
            own = terms.trajectory_observation(hull.R, hull.pos, p, t, path_frame(self.paths, s + task.lookahead,
                                                                                  np)[1], np)
            signals = terms.trajectory_signals(hull, p, t, np)
        self._failed = failed
        shaped.update(terms.common_shaping(hull.omega, physical, previous, self.span, failed, np))
        signals = {**({"success": signals.pop("success")} if "success" in signals else {}),
                   "failure": failed * 1.0, **signals}
        obs = np.concatenate([own, terms.common_observation(hull, state.act, np)], axis=-1)
        return terms.weighted(task.weights, shaped), signals, obs

    def ended(self, reward):
        return self._failed if self._success is None else self._failed | self._success
