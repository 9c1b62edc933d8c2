"""Paper 000's ECA A9 posture and position tasks on batched torch tensors, for the MuJoCo Warp backend: the
observations, reward terms and ends of :mod:`auv_mujoco.tasks.eca_a9_control` written once more on ``(nworld,)``
tensors, the episodes (start state, target, path) drawn by the CPU task (:class:`~auv_mujoco.tasks.warp_episodes.
HostEpisodes`).
"""

from __future__ import annotations

import math

import torch

from auv_mujoco.tasks import eca_a9_terms as terms
from auv_mujoco.tasks.eca_a9_base import ECATask
from auv_mujoco.tasks.eca_a9_control import POSITION_S, POSTURE_S, TRAJECTORY_S, Path, Position, Posture, Trajectory
from auv_mujoco.tasks.seafloor_following_batched import rotation
from auv_mujoco.tasks.seafloor_terms import Hull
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
        return Hull(pos, rotation(quat), vel, omega)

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
        self.last_l1 = torch.where(mask, self._error(rotation(quat)).abs().sum(-1), self.last_l1)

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


_LEMNISCATE_T = torch.linspace(0.0, 2 * math.pi, Path.TABLE_POINTS, dtype=torch.float64)  # Path's table's grid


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
        self.grid = _LEMNISCATE_T.to(device=venv.device, dtype=torch.float32)

    def read(self, cpu_env) -> dict:
        return cpu_env.task.path.parameters()

    def frame(self, s: torch.Tensor):
        """World point (m) and unit tangent of every world's path at arc length ``s`` (N,), as :meth:`Path.frame`."""
        live = self.live
        kind, turn = live["kind"].round().long(), live["turn"]
        # line
        p_line, d_line = s[:, None] * live["dir"], live["dir"]
        # circle and helix
        r, g = live["radius"], live["climb"]
        cg, sg = torch.cos(g), torch.sin(g)
        th = s * cg / r
        p_circ = torch.stack([r * torch.sin(th), turn * r * (1 - torch.cos(th)), s * sg], -1)
        d_circ = torch.stack([cg * torch.cos(th), turn * cg * torch.sin(th), sg], -1)
        # Gerono's figure eight: t from the arc-length table, linearly interpolated as np.interp
        table = live["s_table"]
        x = torch.remainder(s, table[:, -1].clamp(min=1e-9))[:, None]
        k = torch.searchsorted(table, x).clamp(1, table.shape[1] - 1)
        s0, s1 = table.gather(1, k - 1), table.gather(1, k)
        t0, t1 = self.grid[k - 1], self.grid[k]
        t = (t0 + (t1 - t0) * (x - s0) / (s1 - s0).clamp(min=1e-12))[:, 0]
        A, H = live["A"], live["H"]
        p_lem = torch.stack([A * torch.sin(t), turn * A / 2 * torch.sin(2 * t), H * torch.sin(t)], -1)
        d_lem = torch.stack([A * torch.cos(t), turn * A * torch.cos(2 * t), H * torch.cos(t)], -1)
        d_lem = d_lem / torch.linalg.norm(d_lem, dim=-1, keepdim=True).clamp(min=1e-12)
        line, lemniscate = Path.KINDS.index("line"), Path.KINDS.index("lemniscate")
        pick = lambda a, b, c: torch.where((kind == line)[:, None], a, torch.where((kind == lemniscate)[:, None], c, b))  # noqa: E731
        p, d = pick(p_line, p_circ, p_lem), pick(d_line, d_circ, d_lem)
        R = live["R"]
        return live["origin"] + torch.einsum("nij,nj->ni", R, p), torch.einsum("nij,nj->ni", R, d)

    def _reference(self):
        s = self.const.path_speed * self.env._steps.to(torch.float32) * self.env.control_dt
        return s, *self.frame(s)

    def own_observations(self, pos, R, vel):
        s, p, t = self._reference()
        ahead = self.frame(s + self.const.lookahead)[1]
        body = lambda v: torch.einsum("nji,nj->ni", R, v)  # noqa: E731
        return body(p - pos), body(t), body(ahead)

    def _path_error(self, pos):
        return torch.linalg.norm(self._reference()[1] - pos, dim=-1)

    def failed(self, pos) -> torch.Tensor:
        return super().failed(pos) | (self._path_error(pos) > self.const.max_path_error)

    def shaping(self, pos, R, vel) -> dict:
        c = self.const
        _, p, t = self._reference()
        e = torch.linalg.norm(p - pos, dim=-1)
        return {"tracking": torch.exp(-e / c.tracking_scale), "progress": (1.0 - e / c.max_path_error).clamp(min=0.0),
                "alignment": 0.5 * (1.0 + (R[:, :, 0] * t).sum(-1)), "roll": -terms.euler(R, torch)[0].abs() / math.pi}
