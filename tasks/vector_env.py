"""Batched environments in one process: a Gymnasium ``VectorEnv`` over N :class:`~auv_mujoco.tasks.gym_env.AUVEnv`.

    envs = gymnasium.make_vec("auv_mujoco/ObstacleCourse-v0", num_envs=16)              # nthread: the CPU count
    envs = gymnasium.make_vec("auv_mujoco/ObstacleCourse-v0", num_envs=16, nthread=1)   # one thread
    obs, infos = envs.reset(seed=0)          # env i seeded with 0 + i, as SyncVectorEnv does

Each step checks and maps every action in Python, steps the physics of all worlds on a pool of threads (the C work
runs with the GIL released; :mod:`auv_mujoco.tasks.env_batch`), then computes rewards, observations and terminations
in Python. Observations, rewards, terminations, truncations, infos and autoresets are those of ``SyncVectorEnv`` over
``gymnasium.make(id)`` with the same seeds, bit for bit. ``autoreset_mode``: ``NEXT_STEP`` (Gymnasium's default),
``SAME_STEP`` or ``DISABLED``, as in ``SyncVectorEnv``; ``reset(options={"reset_mask": mask})`` resets some.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from auv_mujoco.tasks import arguments, registry
from auv_mujoco.tasks.env_batch import EnvBatch, thread_count
from auv_mujoco.tasks.gym_env import AUVEnv

__all__ = ["AUVVectorEnv", "make_vector_env"]


class AUVVectorEnv(VectorEnv):
    """``envs`` (:class:`AUVEnv` objects with equal spaces) stepped as one batch; see the module docstring.

    nthread: threads for the physics (``None``: ``os.cpu_count()``, capped at ``len(envs)``; 1: no pool).
    ``close()`` closes every environment; a vector env dropped unclosed frees them with it.
    """

    def __init__(self, envs: Sequence[AUVEnv], nthread: int | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP):
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.batch = EnvBatch(envs, nthread)
        self.envs = self.batch.envs
        self.num_envs = len(self.envs)
        first = self.envs[0]
        for i, env in enumerate(self.envs):
            if env.observation_space != first.observation_space or env.action_space != first.action_space:
                raise ValueError(f"environment {i} has other spaces than environment 0; batch one task's envs")
        self.single_observation_space, self.single_action_space = first.observation_space, first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = dict(first.metadata, autoreset_mode=self.autoreset_mode)
        self.render_mode = first.render_mode
        self._obs = create_empty_array(self.single_observation_space, n=self.num_envs, fn=np.zeros)
        self._env_obs: list[Any] = [None] * self.num_envs
        self._rewards = np.zeros(self.num_envs, dtype=np.float64)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)
        self._ended = np.zeros(self.num_envs, dtype=np.bool_)  # ended last step: autoreset now (NEXT_STEP)
        self._started = False

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    # -- episodes ---------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        """Reset every environment (or those of ``options["reset_mask"]``); ``seed``: None, an int (env i gets
        ``seed + i``) or one seed per environment. Returns the batched observations and infos."""
        self._check_open("reset")
        seed = arguments.vector_seeds(seed, self.num_envs)
        options = arguments.check_options(options, ("reset_mask",), "AUVVectorEnv.reset")
        mask = arguments.reset_mask(options, self.num_envs, self._started, "AUVVectorEnv.reset")
        infos: dict = {}
        for i in np.flatnonzero(mask):
            self._env_obs[i], info = self.envs[i].reset(seed=seed[i], options=options or None)
            self._terminations[i] = self._truncations[i] = self._ended[i] = False
            infos = self._add_info(infos, info, i)
        self._started = True
        return self._observations(), infos

    def step(self, actions):
        """One control step of every environment (NEXT_STEP: those whose episode ended are reset instead, with
        reward 0). ``actions``: shape ``(num_envs, action size)`` in [-1, 1]."""
        self._check_open("step")
        if not self._started:
            raise ResetNeeded("AUVVectorEnv.step() called before reset(); call reset() to start the episodes")
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions have shape {actions.shape}, expected {self.action_space.shape} "
                             f"(num_envs, action size)")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._ended.any():
            raise ResetNeeded(f"environments {np.flatnonzero(self._ended).tolist()} ended: reset them "
                              "(options={'reset_mask': ...}) before stepping, autoreset_mode is DISABLED")
        resetting = self._ended if mode == AutoresetMode.NEXT_STEP else np.zeros(self.num_envs, dtype=np.bool_)
        stepped = np.flatnonzero(~resetting)
        results = dict(zip(stepped.tolist(), self.batch.step(stepped, actions[stepped])))
        infos: dict = {}
        for i in range(self.num_envs):
            if resetting[i]:
                self._env_obs[i], info = self.envs[i].reset()
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            else:
                self._env_obs[i], self._rewards[i], self._terminations[i], self._truncations[i], info = results[i]
                if mode == AutoresetMode.SAME_STEP and (self._terminations[i] or self._truncations[i]):
                    infos = self._add_info(infos, {"final_obs": self._env_obs[i], "final_info": info}, i)
                    self._env_obs[i], info = self.envs[i].reset()
            infos = self._add_info(infos, info, i)
        self._ended = self._terminations | self._truncations
        return (self._observations(), self._rewards.copy(), self._terminations.copy(), self._truncations.copy(),
                infos)

    def _check_open(self, method: str) -> None:
        if self.closed:  # as WarpVectorEnv: its environments' physics are freed
            raise RuntimeError(f"AUVVectorEnv.{method}() called after close()")

    def _observations(self) -> np.ndarray:
        self._obs = concatenate(self.single_observation_space, self._env_obs, self._obs)
        return self._obs.copy()

    # -- the environments -------------------------------------------------------------------------------------
    def render(self) -> tuple:
        """Each environment's ``render()`` (``render_mode="rgb_array"``: frames; otherwise ``None`` s)."""
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args, **kwargs) -> tuple:
        """Each environment's method ``name`` called with the arguments (an attribute: its value)."""
        out = []
        for env in self.envs:
            value = env.get_wrapper_attr(name)
            out.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(out)

    def get_attr(self, name: str) -> tuple:
        return self.call(name)

    def set_attr(self, name: str, values) -> None:
        """Set ``name`` on every environment: one value for all, or a list / tuple of one per environment."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr takes one value or {self.num_envs} values, got {len(values)}")
        for env, value in zip(self.envs, values):
            env.set_wrapper_attr(name, value)

    def close_extras(self, **kwargs) -> None:
        self.batch.close()


def make_vector_env(num_envs: int, domain: str, task: str, nthread: int | None = None,
                    autoreset_mode: str | AutoresetMode | None = None, backend: str = "cpu",
                    batched: bool | None = None, **env_kwargs) -> VectorEnv:
    """The ``vector_entry_point`` of every ``auv_mujoco/*`` id: ``num_envs`` :class:`AUVEnv` ``(domain, task,
    **env_kwargs)`` (``task_kwargs``, ``environment_kwargs``, ``render_mode``, ...) in an :class:`AUVVectorEnv`.
    ``backend="warp"``: a :class:`~auv_mujoco.tasks.warp_env.WarpVectorEnv` instead (torch tensors on ``device``,
    ``SAME_STEP`` autoreset; ``task_kwargs`` and ``device`` only). ``autoreset_mode`` None: NEXT_STEP on the CPU,
    SAME_STEP on Warp. ``batched``: the CPU batched env (:class:`~auv_mujoco.tasks.batch_env.BatchVectorEnv`, no
    per-world Python on the step; ``task_kwargs`` only); None (the default): it, where the task has one and no other
    env argument is given, else an :class:`AUVVectorEnv`."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    if backend == "warp":
        from auv_mujoco.tasks.warp_env import WarpVectorEnv

        other = sorted(set(env_kwargs) - {"task_kwargs", "device"}) + (["nthread"] if nthread is not None else [])
        if other:
            raise ValueError(f"the warp backend takes task_kwargs and device only; got {', '.join(other)}")
        if autoreset_mode is not None and AutoresetMode(autoreset_mode) != AutoresetMode.SAME_STEP:
            raise ValueError(f"the warp backend autoresets in the same step (SAME_STEP), not {autoreset_mode}")
        return WarpVectorEnv(int(num_envs), domain, task, device=env_kwargs.get("device", "cpu"),
                             task_kwargs=env_kwargs.get("task_kwargs"))
    if backend != "cpu":
        raise ValueError(f"unknown backend {backend!r}; valid: 'cpu', 'warp'")
    thread_count(nthread, int(num_envs))  # a bad nthread fails before any environment is built
    autoreset_mode = AutoresetMode(autoreset_mode or AutoresetMode.NEXT_STEP)
    other = sorted(set(env_kwargs) - {"task_kwargs"})
    if batched is None:
        batched = registry.entry(domain, task).batch is not None and not other
    if batched:
        from auv_mujoco.tasks.batch_env import BatchVectorEnv

        if other:
            raise ValueError(f"the batched env takes task_kwargs only; got {', '.join(other)} (batched=False takes "
                             "them)")
        venv = BatchVectorEnv(int(num_envs), domain, task, env_kwargs.get("task_kwargs"), nthread, autoreset_mode)
        venv.spec = _spec(domain, task, env_kwargs)
        return venv
    envs = [AUVEnv(domain, task, **env_kwargs) for _ in range(int(num_envs))]
    spec = _spec(domain, task, env_kwargs)
    for env in envs:
        env.spec = spec  # as gymnasium.make sets it (a Monitor names its file's env_id from it)
    try:
        return AUVVectorEnv(envs, nthread, autoreset_mode)
    except Exception:
        for env in envs:
            env.close()
        raise


def _spec(domain: str, task: str, env_kwargs: dict):
    env_id = registry.entry(domain, task).gym_id
    if env_id is None or env_id not in gymnasium.registry:
        return None
    spec = gymnasium.registry[env_id]
    return dataclasses.replace(spec, kwargs=dict(spec.kwargs, **env_kwargs))
