"""Paper 001's seafloor following over N worlds in numpy, for the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`):
the registry's ``batch`` column of the task."""

from __future__ import annotations

import numpy as np

from auv_mujoco.tasks.seafloor_following import terms
from auv_mujoco.tasks.seafloor_following.terms import paper_seafloor


class BatchTerms:
    """The task over N worlds in numpy, for the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`): each world's
    seafloor, the observation, the reward terms, the crash and the signals of :mod:`.terms`."""

    READS_SENSORS = False  # the state alone: the batch computes no sensor

    def __init__(self, env, num_envs: int):
        task = env.task
        self.c, self.terrain = task.c, task.terrain
        #: model fields an episode draws, per world: the random seafloor's heightfield
        self.MODEL_FIELDS = ("hfield_data",) if self.terrain else ()
        self.amp, self.k, self.phase = (np.zeros((num_envs, 3)) for _ in range(3))

    def episode(self, i: int, env) -> None:
        if self.terrain:
            t = env.physics.seafloor
            self.amp[i], self.k[i], self.phase[i] = t.amp, t.k, t.phase

    def seafloor(self, x):
        if self.terrain:
            return terms.sines_seafloor(x, self.amp, self.k, self.phase, np)
        return paper_seafloor(x, np)

    def map_action(self, physical):
        return physical

    def step(self, state, physical, previous, diverged):
        """``(reward terms, signals, observation)`` of every world after a control step."""
        hull = state.hull
        errs = terms.errors(hull, self.seafloor, np)
        dz, dtheta = errs[:2]
        self._crash = crash = terms.crashed(hull, self.seafloor)
        reward = terms.reward_terms(dz, dtheta, hull.omega[:, 1], physical[:, 0], previous[:, 0], self.c, crash)
        signals = {"altitude_error": dz, "pitch_error": dtheta, "crash": crash * 1.0}
        return reward, signals, terms.observation(hull, self.seafloor, np, errs)

    def ended(self, reward):
        return self._crash
