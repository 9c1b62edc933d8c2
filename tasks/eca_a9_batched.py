"""Paper 000's ECA A9 posture and position tasks on batched torch tensors, for the MuJoCo Warp backend: the
observations, reward terms and ends of :mod:`auv_mujoco.tasks.eca_a9_control` written once more on ``(nworld,)``
tensors, the episodes (start state, target) drawn by the CPU task (:class:`~auv_mujoco.tasks.warp_episodes.
HostEpisodes`). The trajectory task (a moving reference on four kinds of path) is not ported yet.
"""

from __future__ import annotations

import math

import torch

from auv_mujoco.tasks.eca_a9_base import HALF_LENGTH, SEAFLOOR_Z, ECATask
from auv_mujoco.tasks.eca_a9_control import Position, Posture
from auv_mujoco.tasks.seafloor_following_batched import rotation, wrap_angle
from auv_mujoco.tasks.warp_episodes import HostEpisodes

_COMMON = (("gravity", 3), ("velocity", 3), ("angular_velocity", 3), ("depth", 1), ("fins", 4),
           ("rotor_speed", 1))


def euler(R: torch.Tensor):
    """(roll, pitch, yaw) as :meth:`AUVPhysics.euler` (ZYX, pitch bow-up positive)."""
    return (torch.atan2(R[:, 2, 1], R[:, 2, 2]), torch.asin(R[:, 2, 0].clamp(-1.0, 1.0)),
            torch.atan2(R[:, 1, 0], R[:, 0, 0]))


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

    def observation(self) -> torch.Tensor:
        pos, quat, vel, omega = self.env.hull()
        R = rotation(quat)
        act = self.env.act[:, self.act_adr]
        common = [-R[:, 2, :], torch.einsum("nji,nj->ni", R, vel), omega, -pos[:, 2:3], act[:, :4], act[:, 4:5]]
        return torch.cat([*self.own_observations(pos, R, vel), *common], -1)

    def failed(self, pos) -> torch.Tensor:
        x, y, z = pos.unbind(-1)
        return (z > -HALF_LENGTH) | (z < SEAFLOOR_Z + HALF_LENGTH) | (x * x + y * y > self.const.region_radius ** 2)

    def after_step(self, physical, previous, steps, max_steps, diverged):
        pos, quat, vel, omega = self.env.hull()
        R = rotation(quat)
        shaped = self.shaping(pos, R, vel)
        shaped["rates"] = -(omega * omega).sum(-1).clamp(max=1.0)
        shaped["control"] = -(((physical - previous) / self.span) ** 2).mean(-1)
        failed = self.failed(pos)
        shaped["failure"] = -failed.to(pos.dtype)
        terms = {k: self.weights[k] * shaped[k] for k in self.CPU_TASK.TERMS}
        succeeded = self.succeeded(pos)

        def signals(truncated, terminated):
            return {"success": succeeded & terminated, "failure": failed & terminated}

        return terms, failed | succeeded, signals

    def succeeded(self, pos) -> torch.Tensor:
        return torch.zeros(pos.shape[0], dtype=torch.bool, device=pos.device)


class BatchedPosture(BatchedECATask):
    """:class:`Posture`: reach and hold a random attitude at cruise speed."""

    CPU_TASK = Posture
    OWN = (("error_sin", 3), ("error_cos", 3))
    EPISODE_S = 60.0

    def bind(self, venv) -> None:
        super().bind(venv)
        self.last_l1 = torch.zeros(venv.num_envs, device=venv.device)

    def _error(self, R) -> torch.Tensor:
        return wrap_angle(self.live["target"] - torch.stack(euler(R), -1))

    def started(self, mask) -> None:
        _, quat, _, _ = self.env.hull()
        self.last_l1 = torch.where(mask, self._error(rotation(quat)).abs().sum(-1), self.last_l1)

    def own_observations(self, pos, R, vel):
        e = self._error(R)
        return torch.sin(e), torch.cos(e)

    def shaping(self, pos, R, vel) -> dict:
        c = self.const
        e = self._error(R)
        u = torch.einsum("nj,nj->n", R[:, :, 0], vel)
        l1 = e.abs().sum(-1)
        last, self.last_l1 = self.last_l1, l1
        return {"attitude": 1.0 - e.abs().mean(-1) / math.pi,
                "precision": torch.exp(-(e * e).sum(-1) / c.precision_scale ** 2),
                "speed": -((u - c.cruise_speed).abs() / c.cruise_speed).clamp(max=1.0),
                "progress": (c.progress_gain * (last - l1)).clamp(-1.0, 1.0)}


class BatchedPosition(BatchedECATask):
    """:class:`Position`: reach a random 3-D point (success within 2 m ends the episode)."""

    CPU_TASK = Position
    OWN = (("target_direction", 3), ("target_distance", 1))
    EPISODE_S = 90.0

    def _relative(self, pos):
        delta = self.live["target"] - pos
        d = torch.linalg.norm(delta, dim=-1)
        return delta / d.clamp(min=1e-9)[:, None], d

    def own_observations(self, pos, R, vel):
        n, d = self._relative(pos)
        return torch.einsum("nji,nj->ni", R, n), d[:, None]

    def succeeded(self, pos) -> torch.Tensor:
        return self._relative(pos)[1] < self.const.success_radius

    def shaping(self, pos, R, vel) -> dict:
        c = self.const
        n, d = self._relative(pos)
        roll = euler(R)[0]
        return {"approach": ((vel * n).sum(-1) / c.approach_speed).clamp(-1.0, 1.0),
                "heading": 0.5 * (1.0 + (R[:, :, 0] * n).sum(-1)),
                "proximity": torch.exp(-d / c.proximity_scale), "roll": -roll.abs() / math.pi,
                "success": (d < c.success_radius).to(d.dtype)}
