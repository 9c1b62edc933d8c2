"""Paper 002's obstacle course on batched torch tensors, for the MuJoCo Warp backend: the observation (72 values,
the 225-beam sonar max-pooled), reward terms and ends of :class:`auv_mujoco.tasks.obstacle_course.task.ObstacleCourse`,
written once more on ``(nworld,)`` tensors; the sonar is MuJoCo Warp's rangefinders, cast once per control step.

Episodes are drawn on the host by the CPU task itself (:class:`~auv_mujoco.tasks.warp_episodes.HostEpisodes`):
layout, target, heading, current and the first scan, so world ``i``'s episodes are the CPU env's of seed ``seed +
i``. The current's Gauss-Markov part then runs on the device's draws (its start is the CPU's). The sonar's echo model
(:mod:`auv_mujoco.sensors.echo`) runs on the device on draws taken on the host from each world's own generator, the
CPU task's of that episode, so its scans are the CPU env's (one host synchronisation per control step, and only
where the sonar has noise).
"""

from __future__ import annotations

import math

import torch

from auv_mujoco.hydro.model.fossen import quaternion_rotation
from auv_mujoco.sensors import echo, processing
from auv_mujoco.tasks.obstacle_course import terms
from auv_mujoco.tasks.obstacle_course.scene import beam_weights
from auv_mujoco.tasks.obstacle_course.task import EPISODE_S, ObstacleCourse
from auv_mujoco.tasks.warp_episodes import HostEpisodes
from auv_mujoco.vehicles import eca_fins

_OBS = (("velocity", 3), ("angular_velocity", 3), ("angle_errors", 2))


class BatchedObstacleCourse(HostEpisodes):
    """The task on the worlds' state (see :class:`~auv_mujoco.tasks.warp_env.WarpVectorEnv` for the interface)."""

    ACTUATED = ObstacleCourse.ACTUATED
    OBS_BOUNDS = ObstacleCourse.OBS_BOUNDS
    FIXED_CONTROLS: dict = {}
    EPISODE_S = EPISODE_S
    BATCHED_FIELDS = ("geom_pos", "geom_size", "geom_rbound", "geom_aabb")  # per-world spheres
    REFILL_EVERY = 16  # control steps between host refills: an episode is far longer (>= 20 m to any sphere)

    # -- the env's interface ----------------------------------------------------------------------------------
    def prepare(self, env, plain) -> None:
        sonar = env.physics.sonar.sonar
        if env.physics.imaging is not None:
            raise ValueError("the warp backend has no imaging sonar yet: leave task_kwargs imaging unset")
        task = env.task
        self.sonar = sonar  # its echo model draws on the host, from each world's CPU-task generator
        self.const = task
        self.shape = sonar.shape
        self.max_range = float(sonar.max_range)
        self.ray_adr = torch.as_tensor(env.physics.sonar.ray_adr, dtype=torch.long)
        self.obstacle_ids = torch.as_tensor(env.physics.obstacle_ids, dtype=torch.long)
        self.weights = torch.as_tensor(beam_weights(env.physics), dtype=torch.float32)
        self.k_rotor = float(env.physics.hydro.plant.rotor_constant)
        self.mix = torch.tensor([eca_fins(0.0, 1.0, 0.0), eca_fins(0.0, 0.0, 1.0)], dtype=torch.float32)  # pitch, yaw

    def bind(self, venv) -> None:
        import warp as wp

        k = len(self.obstacle_ids)
        self._rng, self._next_rng = [None] * venv.num_envs, [None] * venv.num_envs  # each world's sonar generator
        self.FIELDS = {"centres": (k, 3), "radii": (k,), "target": (3,), "mean": (3,), "sigma": (3,), "mu": (),
                       "gm": (3,), "normalised": self.shape, "d": ()}
        super().bind(venv)
        dev, n = venv.device, venv.num_envs
        for name in ("ray_adr", "obstacle_ids", "weights", "mix"):
            setattr(self, name, getattr(self, name).to(dev))
        self.vector_index = echo.vector_index(self.sonar, self.ray_adr, torch)  # on the device, once
        m, h = venv.hydro.m, venv.hydro
        self.geom_pos, self.geom_size = wp.to_torch(m.geom_pos), wp.to_torch(m.geom_size)
        self.geom_rbound, self.geom_aabb = wp.to_torch(m.geom_rbound), wp.to_torch(m.geom_aabb)
        self.geom_xpos = wp.to_torch(h.d.geom_xpos)
        self.cur_mean, self.cur_sigma, self.cur_gm = (wp.to_torch(a)[:, 0] for a in (h.mean, h.sigma, h.gm))
        self.cur_mu = wp.to_torch(h.mu)[:, 0]
        f = dict(dtype=torch.float32, device=dev)
        self.d_last = torch.zeros(n, **f)
        self.episode_return = torch.zeros(n, **f)
        self.clearance = torch.zeros(n, **f)

    def obs_bounds(self):
        lo, hi = [], []
        for name, size in (*_OBS, ("sonar", self.pooled_cells())):
            lo += [self.OBS_BOUNDS[name][0]] * size
            hi += [self.OBS_BOUNDS[name][1]] * size
        return lo, hi

    def pooled_cells(self) -> int:
        return math.prod((n + 1) // 2 for n in self.shape)

    def refill(self) -> None:
        worlds = torch.nonzero(~self.full).flatten().tolist()
        self._read_rngs = []
        super().refill()
        for w, rng in zip(worlds, self._read_rngs):  # each next episode's sonar generator, taken on its start
            self._next_rng[w] = rng

    def read(self, cpu_env) -> dict:
        p, task = cpu_env.physics, cpu_env.task
        self._read_rngs.append(task._sonar_rng)
        c = p.hydro.current
        centres, radii = p.obstacles()
        return {"centres": centres, "radii": radii, "target": p.target(), "mean": c.mean, "sigma": c.sigma,
                "mu": c.mu, "gm": c.gm, "normalised": task._normalised, "d": task._d_now}

    def started(self, mask: torch.Tensor) -> None:
        if echo.is_noisy(self.sonar):
            for w in torch.nonzero(mask).flatten().tolist():
                self._rng[w] = self._next_rng[w]
        live, m = self.live, mask[:, None]
        g = self.obstacle_ids
        self.geom_pos[:, g] = torch.where(mask[:, None, None], live["centres"], self.geom_pos[:, g])
        # MuJoCo Warp computes the world's (static) geoms' poses once, in make_data: move them there too
        self.geom_xpos[:, g] = torch.where(mask[:, None, None], live["centres"], self.geom_xpos[:, g])
        radii = live["radii"]
        self.geom_size[:, g, 0] = torch.where(m, radii, self.geom_size[:, g, 0])
        self.geom_rbound[:, g] = torch.where(m, radii, self.geom_rbound[:, g])
        self.geom_aabb[:, g, 0] = torch.where(mask[:, None, None], 0.0, self.geom_aabb[:, g, 0])
        self.geom_aabb[:, g, 1] = torch.where(mask[:, None, None], radii[..., None], self.geom_aabb[:, g, 1])
        for view, name in ((self.cur_mean, "mean"), (self.cur_sigma, "sigma"), (self.cur_gm, "gm")):
            view[:] = torch.where(m, live[name].double(), view)
        self.cur_mu[:] = torch.where(mask, live["mu"].double(), self.cur_mu)
        self.d_last = torch.where(mask, live["d"], self.d_last)
        self.episode_return = torch.where(mask, 0.0, self.episode_return)
        self.clearance = torch.where(mask, self._clearance(), self.clearance)

    def after_set_state(self) -> None:
        self.live["d"] = self._distance()
        self.clearance = self._clearance()

    def map_action(self, physical: torch.Tensor) -> torch.Tensor:
        thrust, rudder, elevator = physical.unbind(-1)
        fins = (-elevator[:, None] * self.mix[0] + rudder[:, None] * self.mix[1]).clamp(-self.const.fin_max,
                                                                                        self.const.fin_max)
        return torch.cat([fins, torch.sqrt(thrust.clamp(min=0.0) / self.k_rotor)[:, None]], -1)

    # -- the task's terms -------------------------------------------------------------------------------------
    def _current(self) -> torch.Tensor:
        return (self.cur_mean + self.cur_gm).float()

    def _distance(self) -> torch.Tensor:
        return torch.linalg.norm(self.live["target"] - self.env.hull()[0], dim=-1)

    def _clearance(self) -> torch.Tensor:
        """Hull capsule to the nearest sphere surface (m), as :meth:`Physics.clearance`."""
        pos, quat, _, _ = self.env.hull()
        axis = quaternion_rotation(quat, torch)[:, :, 0]
        return terms.clearance(pos, axis, self.live["centres"], self.live["radii"], torch)

    def _scan(self) -> torch.Tensor:
        s = self.sonar
        if not echo.is_noisy(s):
            raw = self.env.sensordata[:, self.ray_adr]  # (N, beams, rays); a miss reads -1
            return processing.normalised(terms.echo_ranges(raw, self.max_range, self.shape, torch), self.max_range)
        # the model's arithmetic in the CPU's precision, on draws from each world's generator
        e = echo.read(s, self.env.sensordata.double(), self.ray_adr, self.shape, torch, self.vector_index)
        draws = echo.stack([echo.draw(s, rng, self.shape) for rng in self._rng])
        draws = echo.Draws(*(None if a is None else torch.as_tensor(a, dtype=torch.float64, device=e.ranges.device)
                             for a in draws))
        return processing.normalised(echo.apply(s, e, draws, torch), self.max_range).float()

    def observation(self) -> torch.Tensor:
        pos, quat, vel, omega = self.env.hull()
        R = quaternion_rotation(quat, torch)
        nu_r = terms.relative_velocity(R, vel, self._current())
        errors = terms.angle_errors(pos, R, self.live["target"], torch)
        return terms.observation(nu_r, omega, errors, self.live["normalised"], torch)

    def after_step(self, physical, previous, steps, max_steps, diverged):
        c = self.const
        ok = ~diverged  # a diverged world keeps its last readings, as the CPU task does
        d_now = torch.where(ok, self._distance(), self.live["d"])
        self.d_last, self.live["d"] = torch.where(ok, self.live["d"], self.d_last), d_now
        self.clearance = torch.where(ok, self._clearance(), self.clearance)
        self.live["normalised"] = torch.where(ok[:, None, None], self._scan(), self.live["normalised"])
        _, quat, vel, _ = self.env.hull()
        speed = torch.linalg.norm(vel - self._current(), dim=-1)
        reward = terms.reward_terms(c, self.weights, self.live["normalised"], speed, self.d_last, d_now,
                                    self.clearance, torch)
        zero = torch.zeros_like(d_now)
        reward = {k: torch.where(ok, v, zero) for k, v in reward.items()}
        self.episode_return = self.episode_return + sum(reward.values())
        reached = d_now <= c.target_radius
        ended = terms.ended(c, d_now, self.clearance, self.episode_return)

        def signals(truncated, terminated):
            return {"success": reached & terminated, "collision": (self.clearance <= 0.0) & terminated}

        return reward, ended, signals
