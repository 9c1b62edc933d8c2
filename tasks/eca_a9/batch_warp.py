"""Paper 000's ECA A9 posture, position and trajectory tasks on batched torch tensors, for the MuJoCo Warp backend:
the terms of :mod:`~auv_mujoco.tasks.eca_a9.terms` and the path frame of :mod:`~auv_mujoco.tasks.eca_a9.paths` on
``(nworld,)`` tensors, the episodes (start state, target, path) drawn by the CPU task
(:class:`~auv_mujoco.tasks.warp_episodes.HostEpisodes`).
"""

from __future__ import annotations

import torch

from auv_mujoco.hydro.model.fossen import quaternion_rotation
from auv_mujoco.tasks.eca_a9 import terms
from auv_mujoco.tasks.eca_a9.base import ECATask
from auv_mujoco.tasks.eca_a9.paths import LEMNISCATE_T, path_frame
from auv_mujoco.tasks.eca_a9.task import POSITION_S, POSTURE_S, TRAJECTORY_S, Path, Position, Posture, Trajectory
from auv_mujoco.tasks.hull import Hull
from auv_mujoco.tasks.warp_episodes import HostEpisodes

_COMMON = (("gravity", 3), ("velocity", 3), ("angular_velocity", 3), ("depth", 1), ("fins", 4),
           ("rotor_speed", 1))


class BatchedECATask(HostEpisodes):
    """What :class:`ECATask` shares: actions straight to the fins and thruster, common observations and terms."""

    ACTUATED = ECATask.ACTUATED
    FIXED_CONTROLS: dict = {}
    BATCHED_FIELDS = ()
    CPU_TASK = ECATask
    OWN: tuple = ()  # the task's own observations (name, size), first
    FIELDS = {"target": (3,)}

    def prepare(self, env, plain) -> None:
        self.const = env.task
        self.weights = dict(env.task.weights)
        self.span = torch.as_tensor(env.task.action_spec(env.physics).maximum
                                    - env.task.action_spec(env.physics).minimum, dtype=torch.float32)
        self.act_adr = torch.as_tensor(env.physics.hydro.act_adr, dtype=torch.long)

    def bind(self, venv) -> None:
        super().bind(venv)
        self.span, self.act_adr = self.span.to(venv.device), self.act_adr.to(venv.device)

    def obs_bounds(self):
        bounds = self.CPU_TASK.OBS_BOUNDS
        lo, hi = [], []
        for name, size in (*self.OWN, *_COMMON):
            lo += [bounds[name][0]] * size
            hi += [bounds[name][1]] * size
        return lo, hi

    def read(self, cpu_env) -> dict:
        return {"target": cpu_env.task.target}

    def started(self, mask) -> None:
        pass

    def after_set_state(self) -> None:
        pass

    def map_action(self, physical: torch.Tensor) -> torch.Tensor:
        return physical

    def _hull(self) -> Hull:
        pos, quat, vel, omega = self.env.hull()
        return Hull(pos, quaternion_rotation(quat, torch), vel, omega)

    def observation(self) -> torch.Tensor:
        hull = self._hull()
        common = terms.common_observation(hull, self.env.act[:, self.act_adr], torch)
        return torch.cat([*self.own_observations(hull.pos, hull.R, hull.vel), common], -1)

    def failed(self, pos) -> torch.Tensor:
        return terms.failed(pos, self.const.region_radius)

    def after_step(self, physical, previous, steps, max_steps, diverged):
        hull = self._hull()
        shaped = self.shaping(hull.pos, hull.R, hull.vel)
        failed = self.failed(hull.pos)
        shaped.update(terms.common_shaping(hull.omega, physical, previous, self.span, failed, torch))
        succeeded = self.succeeded(hull.pos)

        def signals(truncated, terminated):
            return {"success": succeeded & terminated, "failure": failed & terminated}

        return terms.weighted(self.weights, shaped), failed | succeeded, signals

    def succeeded(self, pos) -> torch.Tensor:
        return torch.zeros(pos.shape[0], dtype=torch.bool, device=pos.device)


class BatchedPosture(BatchedECATask):
    """:class:`Posture`: reach and hold a random attitude at cruise speed."""

    CPU_TASK = Posture
    OWN = (("error_sin", 3), ("error_cos", 3))
    EPISODE_S = POSTURE_S

    def bind(self, venv) -> None:
        super().bind(venv)
        self.last_l1 = torch.zeros(venv.num_envs, device=venv.device)

    def _error(self, R) -> torch.Tensor:
        return terms.posture_error(R, self.live["target"], torch)

    def started(self, mask) -> None:
        _, quat, _, _ = self.env.hull()
        self.last_l1 = torch.where(mask, self._error(quaternion_rotation(quat, torch)).abs().sum(-1), self.last_l1)

    def own_observations(self, pos, R, vel):
        return (terms.posture_observation(self._error(R), torch),)

    def shaping(self, pos, R, vel) -> dict:
        e = self._error(R)
        shaped = terms.posture_shaping(self.const, e, terms.to_body(R, vel)[:, 0], self.last_l1, torch)
        self.last_l1 = e.abs().sum(-1)
        return shaped


class BatchedPosition(BatchedECATask):
    """:class:`Position`: reach a random 3-D point (success within 2 m ends the episode)."""

    CPU_TASK = Position
    OWN = (("target_direction", 3), ("target_distance", 1))
    EPISODE_S = POSITION_S

    def _relative(self, pos):
        return terms.relative(pos, self.live["target"], torch)

    def own_observations(self, pos, R, vel):
        n, d = self._relative(pos)
        return (terms.position_observation(R, n, d, torch),)

    def succeeded(self, pos) -> torch.Tensor:
        return self._relative(pos)[1] < self.const.success_radius

    def shaping(self, pos, R, vel) -> dict:
        n, d = self._relative(pos)
        return terms.position_shaping(self.const, Hull(pos, R, vel, None), n, d, torch)


class BatchedTrajectory(BatchedECATask):
    """:class:`Trajectory`: follow the reference point moving along a random :class:`Path` at ``path_speed``; each
    world holds its path's parameters (:meth:`Path.parameters`, the figure eight's arc-length table among them)."""

    CPU_TASK = Trajectory
    OWN = (("reference", 3), ("tangent", 3), ("tangent_ahead", 3))
    EPISODE_S = TRAJECTORY_S
    FIELDS = {"kind": (), "origin": (3,), "R": (3, 3), "turn": (), "dir": (3,), "radius": (), "climb": (), "A": (),
              "H": (), "s_table": (Path.TABLE_POINTS,)}

    def bind(self, venv) -> None:
        super().bind(venv)
        self.grid = torch.as_tensor(LEMNISCATE_T, dtype=torch.float32, device=venv.device)

    def read(self, cpu_env) -> dict:
        return cpu_env.task.path.parameters()

    def frame(self, s: torch.Tensor):
        """World point (m) and unit tangent of every world's path at arc length ``s`` (N,), as :meth:`Path.frame`."""
        return path_frame(self.live, s, torch, self.grid)

    def _reference(self):
        s = self.const.path_speed * self.env._steps.to(torch.float32) * self.env.control_dt
        return s, *self.frame(s)

    def own_observations(self, pos, R, vel):
        s, p, t = self._reference()
        return (terms.trajectory_observation(R, pos, p, t, self.frame(s + self.const.lookahead)[1], torch),)

    def failed(self, pos) -> torch.Tensor:
        return super().failed(pos) | terms.lost(pos, self._reference()[1], self.const.max_path_error, torch)

    def shaping(self, pos, R, vel) -> dict:
        _, p, t = self._reference()
        return terms.trajectory_shaping(self.const, Hull(pos, R, vel, None), p, t, torch)
