"""Paper 002's obstacle course over N worlds in numpy, for the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`):
the registry's ``batch`` column of the task."""

from __future__ import annotations

import mujoco
import numpy as np

from auv_mujoco.tasks.obstacle_course import terms
from auv_mujoco.tasks.obstacle_course.scene import beam_weights
from auv_mujoco.tasks.obstacle_course.task import sense
from auv_mujoco.vehicles import eca_fins


class BatchTerms:
    """The task over N worlds in numpy, for the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`): each world's
    spheres, target and sensing state, and the terms of :mod:`~auv_mujoco.tasks.obstacle_course.terms`."""

    #: the terms read the rangefinders (position stage); the velocity stage runs the hydrodynamics plugin, whose
    #: current then advances as in the single env's mj_forward
    SENSOR_STAGE = int(mujoco.mjtStage.mjSTAGE_VEL)
    #: model fields an episode draws, per world: the spheres and the target
    MODEL_FIELDS = ("geom_pos", "geom_size", "geom_rbound", "geom_aabb", "site_pos", "site_size")

    def __init__(self, env, num_envs: int):
        self.task, physics = env.task, env.physics
        if physics.imaging is not None:
            raise ValueError("the batched env has no imaging sonar yet: use one env per world (task_kwargs imaging)")
        self.sonar, self.weights = physics.sonar, beam_weights(physics)
        self.k_rotor = physics.hydro.plant.rotor_constant
        n, k = num_envs, len(physics.obstacle_ids)
        self.centres, self.radii, self.target = np.zeros((n, k, 3)), np.zeros((n, k)), np.zeros((n, 3))
        self.d_now, self.d_last, self.gap, self.episode_return = (np.zeros(n) for _ in range(4))
        self.normalised = np.zeros((n, *self.sonar.shape))
        self.rngs: list = [None] * n

    def episode(self, i: int, env) -> None:
        task, physics = env.task, env.physics
        self.centres[i], self.radii[i] = physics.obstacles()
        self.target[i] = physics.target()
        self.d_now[i], self.d_last[i], self.gap[i] = task._d_now, task._d_last, task._clearance
        self.normalised[i], self.episode_return[i], self.rngs[i] = task._normalised, task.episode_return, \
            task._sonar_rng

    def map_action(self, physical):
        """:meth:`ObstacleCourse.map_action` of every world's (thrust, rudder, elevator)."""
        thrust, rudder, elevator = physical.T
        fins = np.clip(np.stack(eca_fins(0.0, -elevator, rudder), axis=-1), -self.task.fin_max, self.task.fin_max)
        return np.concatenate([fins, np.sqrt(thrust / self.k_rotor)[:, None]], axis=-1)

    def step(self, state, physical, previous, diverged):
        """``(reward terms, signals, observation)`` of every world after a control step; a diverged world keeps its
        last readings, as the single task does."""
        hull, sensordata, current = state.hull, state.sensordata, state.current
        ok = ~diverged
        d = np.linalg.norm(self.target - hull.pos, axis=-1)
        self.d_last, self.d_now = np.where(ok, self.d_now, self.d_last), np.where(ok, d, self.d_now)
        self.gap = np.where(ok, terms.clearance(hull.pos, hull.R[:, :, 0], self.centres, self.radii, np), self.gap)
        worlds = np.flatnonzero(ok)
        self.normalised[worlds] = sense(self.sonar, sensordata[worlds], [self.rngs[i] for i in worlds])
        nu_r = terms.relative_velocity(hull.R, hull.vel, current)
        reward = terms.reward_terms(self.task, self.weights, self.normalised, np.linalg.norm(nu_r, axis=-1),
                                    self.d_last, self.d_now, self.gap, np)
        e_h, e_v = terms.angle_errors(hull.pos, hull.R, self.target, np)
        signals = {"target_distance": self.d_now, "clearance": self.gap, "heading_error": e_h, "elevation_error": e_v,
                   "success": (self.d_now <= self.task.target_radius) * 1.0, "collision": (self.gap <= 0.0) * 1.0}
        return reward, signals, terms.observation(nu_r, hull.omega, (e_h, e_v), self.normalised, np)

    def ended(self, reward):
        """The task's ends, the step's ``reward`` counted in the episode's return first."""
        self.episode_return = self.episode_return + reward
        return terms.ended(self.task, self.d_now, self.gap, self.episode_return)
