"""Batched tasks on MuJoCo Warp: ``make_vector_env(4096, "seafloor_following", "fast", backend="warp")``.

A Gymnasium ``VectorEnv`` whose worlds step together in one captured Warp graph per control step (n physics steps
with sensors off, a forward with them on, the divergence check: :meth:`WarpHydrodynamics.control_step`), the Fossen
plant inside MuJoCo Warp's step. Actions, observations, rewards and flags are torch tensors on the env's device
(zero-copy views of MuJoCo Warp's arrays through ``wp.to_torch``), computed by the task's batched twin
(:mod:`~auv_mujoco.tasks.seafloor_following.batch_warp`, :mod:`~auv_mujoco.tasks.obstacle_course.batch_warp`). Episodes
autoreset in the same step (``SAME_STEP``): the ended worlds' last observations are in ``info["final_obs"]``; the
task's criterion of the ended episodes is in ``info["success"]`` (and ``info["criterion_fraction"]`` for seafloor
following). A world whose state turns non-finite, or that is given a non-finite action, ends its episode
(terminated, ``info["diverged"]``, the CPU task's ``diverged_terms`` as its reward) and restarts; the other worlds
never see it.
"""

from __future__ import annotations

import inspect

import gymnasium
import mujoco
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from auv_mujoco.tasks import arguments, registry
from auv_mujoco.tasks.warp_scene import data_of, free, load_with_plain_model

#: tasks with a Warp backend: (domain, task)
WARP_TASKS = tuple((e.domain, e.task) for e in registry.TASKS if e.warp)


class WarpVectorEnv(VectorEnv):
    """``num_envs`` worlds of ``domain/task`` on MuJoCo Warp (``device``: a Warp device name, ``"cpu"`` or
    ``"cuda:0"``); see the module docstring. ``task_kwargs``: the task's constants and ``time_limit`` (s)."""

    def __init__(self, num_envs: int, domain: str = "seafloor_following", task: str = "fast", device: str = "cpu",
                 task_kwargs: dict | None = None):
        import warp as wp

        from auv_mujoco.hydro.mjwarp.handle import WarpHydrodynamics

        if (domain, task) not in WARP_TASKS:
            raise ValueError(f"no Warp backend for {domain}/{task}; it has: "
                             f"{', '.join(f'{d}/{t}' for d, t in WARP_TASKS)}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs, self.domain, self.task_name = int(num_envs), domain, task
        kwargs = arguments.check_task_kwargs(task_kwargs)  # the CPU task's checks, before anything is built
        time_limit = kwargs.pop("time_limit", None)
        cls = registry.constructor(registry.entry(domain, task).warp)
        accepted = inspect.signature(cls).parameters
        if not any(p.kind == p.VAR_KEYWORD for p in accepted.values()):
            unknown = sorted(set(kwargs) - set(accepted))
            if unknown:
                raise ValueError(f"unknown task_kwargs for the Warp backend: {', '.join(unknown)}")
        try:
            self.task = cls(self.num_envs, **kwargs)
            env, plain = load_with_plain_model(domain, task, {"random": 0, **self.task.cpu_kwargs})
        except TypeError as e:  # the task's own refusal of an unknown argument
            raise ValueError(f"bad task_kwargs for {domain}/{task}: {e}") from None
        try:
            self.control_dt = float(env.control_timestep())
            self._n_sub = int(env._n_sub_steps)
            spec = env.action_spec()
            start = data_of(env, plain)
            self.task.prepare(env, plain)
            self._diverged_terms = env.task.diverged_terms()  # the CPU task's: one definition for both engines
        finally:
            free(env)
        self.max_steps = int(round((self.task.EPISODE_S if time_limit is None else float(time_limit))
                                   / self.control_dt))
        self.hydro = WarpHydrodynamics(plain, self.num_envs, start, device=device,
                                       batch_sizes={k: self.num_envs for k in self.task.BATCHED_FIELDS} or None)
        self.device = torch.device(wp.device_to_torch(self.hydro.device))
        t = wp.to_torch
        d = self.hydro.d
        self.qpos, self.qvel, self.act, self.ctrl = t(d.qpos), t(d.qvel), t(d.act), t(d.ctrl)
        self.sensordata, self._time, self._diverged = t(d.sensordata), t(d.time), t(self.hydro.diverged)
        qadr, dof = int(plain.jnt_qposadr[plain.body_jntadr[self.hydro.body_ids[0]]]), self.hydro.dofs[0]
        self.pos_slice, self.quat_slice = slice(qadr, qadr + 3), slice(qadr + 3, qadr + 7)
        self.vel_slice, self.omega_slice = slice(dof, dof + 3), slice(dof + 3, dof + 6)
        self._actuated = self.actuator_ids(self.task.ACTUATED)
        fixed = self.task.FIXED_CONTROLS
        if fixed:
            self.ctrl[:, self.actuator_ids(fixed)] = torch.tensor(list(fixed.values()), dtype=torch.float32,
                                                                  device=self.device)
        self._lo = torch.tensor(spec.minimum, dtype=torch.float32, device=self.device)
        self._hi = torch.tensor(spec.maximum, dtype=torch.float32, device=self.device)
        lo, hi = self.task.obs_bounds()
        self._obs_lo, self._obs_hi = (torch.tensor(b, dtype=torch.float32, device=self.device) for b in (lo, hi))
        self.single_observation_space = gymnasium.spaces.Box(np.array(lo, np.float32), np.array(hi, np.float32))
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=spec.shape, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "backend": "warp"}
        n = self.num_envs
        self._steps = torch.zeros(n, dtype=torch.int64, device=self.device)
        self._previous = torch.zeros((n, len(self._lo)), dtype=torch.float32, device=self.device)
        self._first = torch.ones(n, dtype=torch.bool, device=self.device)
        self._obs = torch.zeros((n, len(lo)), dtype=torch.float32, device=self.device)
        self.generator = torch.Generator(device=self.device)
        self.task.bind(self)
        self._stream = wp.stream_from_torch(torch.cuda.current_stream(self.device)) \
            if self.device.type == "cuda" else None
        with wp.ScopedStream(self._stream), wp.ScopedCapture(device=self.hydro.device) as capture:
            self.hydro.control_step(self._n_sub)  # records the launches; runs nothing
        self._graph = capture.graph
        self._started = False

    # -- state ------------------------------------------------------------------------------------------------
    def actuator_ids(self, names) -> list[int]:
        return [mujoco.mj_name2id(self.hydro.mjm, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names]

    def hull(self):
        """``(pos, quat, vel, omega)`` of every hull: world position, MuJoCo quaternion, world velocity, body rate."""
        q, v = self.qpos, self.qvel
        return q[:, self.pos_slice], q[:, self.quat_slice], v[:, self.vel_slice], v[:, self.omega_slice]

    def _observe(self) -> torch.Tensor:
        return torch.clamp(self.task.observation(), self._obs_lo, self._obs_hi)

    def set_state(self, qpos, qvel, act) -> None:
        """Every world's state (host arrays or tensors (num_envs, nq / nv / na)): e.g. the CPU env's, to compare."""
        for view, value in ((self.qpos, qpos), (self.qvel, qvel), (self.act, act)):
            view.copy_(torch.as_tensor(np.asarray(value), dtype=torch.float32).to(self.device))
        self.task.after_set_state()
        self._obs = self._observe()

    def _restart(self, mask: torch.Tensor) -> None:
        """New episodes in the worlds of ``mask``, without a host synchronisation."""
        m = mask[:, None]
        self.qvel[:] = torch.where(m, 0.0, self.qvel)
        self.act[:] = torch.where(m, 0.0, self.act)
        self.task.restart(mask)
        self._time[:] = torch.where(mask, 0.0, self._time)
        self._diverged[:] = torch.where(mask, 0, self._diverged)
        self._steps[:] = torch.where(mask, 0, self._steps)
        self._first |= mask

    # -- the Gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Every world restarted (``seed``: the episodes' generators, in [0, 2**32); no options); returns
        ``(obs, {})``."""
        if self._graph is None:
            raise RuntimeError("WarpVectorEnv.reset() called after close()")
        seed = arguments.check_base_seed(seed, self.num_envs)  # world i's episodes: the CPU task's of seed + i
        arguments.check_options(options, owner="WarpVectorEnv.reset")
        if seed is not None:
            self.generator.manual_seed(int(seed))
        elif not self._started:
            self.generator.seed()
        self.task.seed(seed)
        self._restart(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))
        self._obs = self._observe()
        self._started = True
        return self._obs.clone(), {}

    def step(self, actions: torch.Tensor):
        """``actions`` (num_envs, n) in [-1, 1] (a tensor or array) -> ``(obs, reward, terminated, truncated,
        info)``, tensors on the device."""
        import warp as wp

        if self._graph is None:
            raise RuntimeError("WarpVectorEnv.step() called after close()")
        if not self._started:
            raise gymnasium.error.ResetNeeded("WarpVectorEnv.step() called before reset()")
        a = torch.as_tensor(actions, dtype=torch.float32, device=self.device)
        if a.shape != (self.num_envs, len(self._lo)):
            raise ValueError(f"actions have shape {tuple(a.shape)}, expected ({self.num_envs}, {len(self._lo)})")
        invalid = ~torch.isfinite(a).all(-1)
        a = torch.where(invalid[:, None], 0.0, a).clamp(-1.0, 1.0)
        physical = self._lo + (a + 1.0) * 0.5 * (self._hi - self._lo)
        previous = torch.where(self._first[:, None], physical, self._previous)
        self.ctrl[:, self._actuated] = self.task.map_action(physical)
        self.task.before_step()
        with wp.ScopedStream(self._stream):
            wp.capture_launch(self._graph)
        self._steps += 1
        diverged = (self._diverged != 0) | invalid
        terms, ended, signals = self.task.after_step(physical, previous, self._steps, self.max_steps, diverged)
        terms = {k: torch.where(diverged, self._diverged_terms[k], v) for k, v in terms.items()}
        reward = sum(terms.values())
        obs = torch.where(diverged[:, None], self._obs, self._observe())
        terminated = diverged | ended
        truncated = ~terminated & (self._steps >= self.max_steps)
        info = {f"reward/{k}": v for k, v in terms.items()}
        info.update(signals(truncated, terminated))
        info.update(diverged=diverged, final_obs=obs, episode_steps=self._steps.clone())
        self._previous, self._first = physical, torch.zeros_like(self._first)
        done = terminated | truncated
        self._restart(done)
        self._obs = torch.where(done[:, None], self._observe(), obs)
        return self._obs.clone(), reward, terminated, truncated, info

    def close(self, **kwargs):
        """Free the graph and the task's host side (its CPU env); the worlds' arrays go with the env."""
        self._graph = None
        close = getattr(self.task, "close", None)
        if close is not None:
            close()
