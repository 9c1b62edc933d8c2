"""Batched seafloor following on MuJoCo Warp: ``make_vector_env(4096, "seafloor_following", "fast", backend="warp")``.

A Gymnasium ``VectorEnv`` whose worlds step together in one captured Warp graph per control step (n physics steps
with sensors off, a forward, the divergence check: :meth:`WarpHydrodynamics.control_step`), the Fossen plant inside
MuJoCo Warp's step. Actions, observations, rewards and flags are torch tensors on the env's device (zero-copy views
of MuJoCo Warp's arrays through ``wp.to_torch``), computed by :mod:`auv_mujoco.tasks.seafloor_following_batched`;
nothing goes back to the host in :meth:`step`. Episodes autoreset in the same step (``SAME_STEP``): the ended
worlds' last observations are in ``info["final_obs"]``, and ``info["criterion_fraction"]`` / ``info["success"]``
hold our seafloor criterion of the episodes that ended (the fraction of the last 300 s within the bands; 0 for a
crash, meaningful where ``terminated | truncated``). A world whose state turns non-finite, or that is given a
non-finite action, ends its episode (terminated, ``info["diverged"]``) and is reset; the other worlds never see it.
Start states come from a torch generator on the device seeded by ``reset(seed=...)``: reproducible for one seed
and number of worlds (not the CPU envs' episodes, which draw from the task's ``RandomState``).
"""

from __future__ import annotations

import gymnasium
import mujoco
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from auv_mujoco.tasks.seafloor_following_batched import BatchedSeafloorFollowing
from auv_mujoco.tasks.warp_scene import data_of, load_with_plain_model

#: tasks with a Warp backend: (domain, task) -> batched task class
WARP_TASKS = {("seafloor_following", t): BatchedSeafloorFollowing for t in ("paper", "fast", "paper_mss")}


class WarpVectorEnv(VectorEnv):
    """``num_envs`` worlds of ``domain/task`` on MuJoCo Warp (``device``: a Warp device name, ``"cpu"`` or
    ``"cuda:0"``); see the module docstring. ``task_kwargs``: the task's constants (``c``, ``depth_offset``,
    ``pitch_offset``, ``time_limit``)."""

    def __init__(self, num_envs: int, domain: str = "seafloor_following", task: str = "fast", device: str = "cpu",
                 task_kwargs: dict | None = None):
        import warp as wp

        from auv_mujoco.hydro.warp_hydro import WarpHydrodynamics

        if (domain, task) not in WARP_TASKS:
            raise ValueError(f"no Warp backend for {domain}/{task}; it has: "
                             f"{', '.join(f'{d}/{t}' for d, t in WARP_TASKS)}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        kwargs = dict(task_kwargs or {})
        time_limit = float(kwargs.pop("time_limit", 600.0))
        cpu_kwargs = {k: v for k, v in kwargs.items() if k in ("c", "depth_offset", "pitch_offset")}
        unknown = set(kwargs) - set(cpu_kwargs)
        if unknown:
            raise ValueError(f"unknown task_kwargs for the Warp backend: {', '.join(sorted(unknown))}")
        self.task = WARP_TASKS[domain, task](**cpu_kwargs)
        env, plain = load_with_plain_model(domain, task, {"random": 0, **cpu_kwargs})
        try:
            self.control_dt = float(env.control_timestep())
            self._n_sub = int(env._n_sub_steps)
            spec = env.action_spec()
            start = data_of(env, plain)
        finally:
            env.close()
        self.num_envs, self.domain, self.task_name = int(num_envs), domain, task
        self.max_steps = int(round(time_limit / self.control_dt))
        self.hydro = WarpHydrodynamics(plain, self.num_envs, start, device=device)
        self.device = torch.device(wp.device_to_torch(self.hydro.device))
        t = wp.to_torch
        d = self.hydro.d
        self._qpos, self._qvel, self._act, self._ctrl = t(d.qpos), t(d.qvel), t(d.act), t(d.ctrl)
        self._time, self._diverged = t(d.time), t(self.hydro.diverged)
        qadr, dof = int(plain.jnt_qposadr[plain.body_jntadr[self.hydro.body_ids[0]]]), self.hydro.dofs[0]
        self._pos, self._quat = slice(qadr, qadr + 3), slice(qadr + 3, qadr + 7)
        self._vel, self._omega = slice(dof, dof + 3), slice(dof + 3, dof + 6)
        ids = lambda names: [mujoco.mj_name2id(plain, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names]  # noqa: E731
        self._actuated = ids(self.task.ACTUATED)
        fixed = self.task.FIXED_CONTROLS
        self._ctrl[:, ids(fixed)] = torch.tensor(list(fixed.values()), dtype=torch.float32, device=self.device)
        self._start_act = [(int(plain.actuator_actadr[a]), v) for a, v in zip(ids(self.task.START_ACT),
                                                                                self.task.START_ACT.values())]
        self._lo = torch.tensor(spec.minimum, dtype=torch.float32, device=self.device)
        self._hi = torch.tensor(spec.maximum, dtype=torch.float32, device=self.device)
        lo, hi = zip(*(self.task.OBS_BOUNDS[n] for n in self.task.OBS_NAMES))
        self._obs_lo = torch.tensor(lo, dtype=torch.float32, device=self.device)
        self._obs_hi = torch.tensor(hi, dtype=torch.float32, device=self.device)
        self.single_observation_space = gymnasium.spaces.Box(np.array(lo, np.float32), np.array(hi, np.float32))
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=spec.shape, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "backend": "warp"}
        n = self.num_envs
        self._steps = torch.zeros(n, dtype=torch.int64, device=self.device)
        # our criterion's window: the steps whose time is within the last 300 s of a full episode
        self._window = min(self.max_steps, int(round(self.task.CRITERION_WINDOW_S / self.control_dt)) + 1)
        self._in_band = torch.zeros(n, dtype=torch.int64, device=self.device)
        self._previous = torch.zeros((n, len(self._actuated)), dtype=torch.float32, device=self.device)
        self._first = torch.ones(n, dtype=torch.bool, device=self.device)
        self._obs = torch.zeros((n, len(self.task.OBS_NAMES)), dtype=torch.float32, device=self.device)
        self._generator = torch.Generator(device=self.device)
        self._stream = wp.stream_from_torch(torch.cuda.current_stream(self.device)) \
            if self.device.type == "cuda" else None
        with wp.ScopedStream(self._stream), wp.ScopedCapture(device=self.hydro.device) as capture:
            self.hydro.control_step(self._n_sub)  # records the launches; runs nothing
        self._graph = capture.graph
        self._started = False

    # -- state ------------------------------------------------------------------------------------------------
    def _hull(self):
        q, v = self._qpos, self._qvel
        return q[:, self._pos], q[:, self._quat], v[:, self._vel], v[:, self._omega]

    def _observe(self) -> torch.Tensor:
        pos, quat, vel, omega = self._hull()
        return torch.clamp(self.task.observation(pos, quat, vel, omega), self._obs_lo, self._obs_hi)

    def set_state(self, qpos, qvel, act) -> None:
        """Every world's state (host arrays or tensors (num_envs, nq / nv / na)): e.g. the CPU env's, to compare."""
        for view, value in ((self._qpos, qpos), (self._qvel, qvel), (self._act, act)):
            view.copy_(torch.as_tensor(np.asarray(value), dtype=torch.float32).to(self.device))
        self._obs = self._observe()

    def _restart(self, mask: torch.Tensor) -> None:
        """New episodes in the worlds of ``mask``, without a host synchronisation (draws for every world)."""
        uniform = torch.rand((self.num_envs, 2), generator=self._generator, device=self.device) * 2 - 1
        pos, quat, vel = self.task.start(uniform)
        m = mask[:, None]
        self._qpos[:, self._pos] = torch.where(m, pos, self._qpos[:, self._pos])
        self._qpos[:, self._quat] = torch.where(m, quat, self._qpos[:, self._quat])
        self._qvel[:] = torch.where(m, 0.0, self._qvel)
        self._qvel[:, self._vel] = torch.where(m, vel, self._qvel[:, self._vel])
        self._act[:] = torch.where(m, 0.0, self._act)
        for adr, value in self._start_act:
            self._act[:, adr] = torch.where(mask, value, self._act[:, adr])
        self._time[:] = torch.where(mask, 0.0, self._time)
        self._diverged[:] = torch.where(mask, 0, self._diverged)
        self._steps[:] = torch.where(mask, 0, self._steps)
        self._in_band[:] = torch.where(mask, 0, self._in_band)
        self._first |= mask

    # -- the Gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Every world restarted (``seed``: the start-state generator's); returns ``(obs, {})``."""
        if seed is not None:
            self._generator.manual_seed(int(seed))
        elif not self._started:
            self._generator.seed()
        self._restart(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))
        self._obs = self._observe()
        self._started = True
        return self._obs.clone(), {}

    def step(self, actions: torch.Tensor):
        """``actions`` (num_envs, 1) in [-1, 1] (a tensor or array) -> ``(obs, reward, terminated, truncated,
        info)``, tensors on the device."""
        import warp as wp

        if not self._started:
            raise gymnasium.error.ResetNeeded("WarpVectorEnv.step() called before reset()")
        a = torch.as_tensor(actions, dtype=torch.float32, device=self.device)
        if a.shape != (self.num_envs, len(self._actuated)):
            raise ValueError(f"actions have shape {tuple(a.shape)}, expected ({self.num_envs}, "
                             f"{len(self._actuated)})")
        invalid = ~torch.isfinite(a).all(-1)
        a = torch.where(invalid[:, None], 0.0, a).clamp(-1.0, 1.0)
        physical = self._lo + (a + 1.0) * 0.5 * (self._hi - self._lo)
        previous = torch.where(self._first[:, None], physical, self._previous)
        self._ctrl[:, self._actuated] = physical
        with wp.ScopedStream(self._stream):
            wp.capture_launch(self._graph)
        self._steps += 1
        pos, quat, vel, omega = self._hull()
        diverged = (self._diverged != 0) | invalid
        terms = self.task.reward_terms(pos, quat, omega, physical, previous)
        reward = torch.where(diverged, 0.0, sum(terms.values()))
        obs = torch.where(diverged[:, None], self._obs, self._observe())
        terminated = diverged | self.task.crashed(pos)
        truncated = ~terminated & (self._steps >= self.max_steps)
        counted = self._steps > self.max_steps - self._window
        self._in_band += (counted & self.task.in_band(pos, quat)).to(self._in_band.dtype)
        fraction = torch.where(truncated, self._in_band / self._window, 0.0)  # a crash scores 0
        info = {f"reward/{k}": v for k, v in terms.items()}
        info.update(diverged=diverged, final_obs=obs, episode_steps=self._steps.clone(),
                    criterion_fraction=fraction, success=fraction >= self.task.CRITERION_FRACTION)
        self._previous, self._first = physical, torch.zeros_like(self._first)
        done = terminated | truncated
        self._restart(done)
        self._obs = torch.where(done[:, None], self._observe(), obs)
        return self._obs.clone(), reward, terminated, truncated, info

    def close(self, **kwargs):
        self._graph = None
        self.hydro = None
