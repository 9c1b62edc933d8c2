"""Training environments: task names (any name :func:`auv_mujoco.tasks.resolve` takes) and monitored envs, one per
factory (:func:`make_env`, for SB3's ``DummyVecEnv`` / ``SubprocVecEnv``) or batched in one process
(:func:`make_batched_env`)."""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium
from stable_baselines3.common.monitor import Monitor

from auv_mujoco import tasks
from auv_mujoco.registration import GYM_IDS
from auv_mujoco.tasks import registry

_BY_TASK = {f"{d}/{t}": i for i, (d, t) in GYM_IDS.items()}


def task_names() -> list[str]:
    return sorted(_BY_TASK)


def task_name(task: str) -> str:
    """Canonical ``domain/task`` of a Gymnasium id, a ``domain/task`` or a domain (its first task)."""
    return "/".join(tasks.resolve(task))


def gym_id(task: str) -> str:
    """Gymnasium id of a task name; ValueError listing the valid names."""
    return _BY_TASK[task_name(task)]


def check_task_kwargs(task: str, task_kwargs, where: str = "task_kwargs") -> None:
    """ValueError naming ``where`` when ``task_kwargs`` is not a mapping or the task does not take one of its keys
    or values (builds the task once: a bad key fails here, not after hours of training)."""
    if not task_kwargs:
        return
    if not isinstance(task_kwargs, dict):
        raise ValueError(f"{where} must be a mapping, got {task_kwargs!r}")
    domain, name = tasks.resolve(task)
    try:
        tasks.load(domain, name, task_kwargs=task_kwargs).physics.free()
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _monitored(env, monitor_path, monitor_elapsed_s: float):
    """``env`` in SB3's ``Monitor`` (episode rows in ``monitor_path.monitor.csv``; ``None``: no file), appending to
    an existing file when ``monitor_elapsed_s`` > 0, its times continuing from there."""
    env = Monitor(env, monitor_path, info_keywords=(), override_existing=monitor_elapsed_s == 0.0)
    env.t_start = time.time() - monitor_elapsed_s
    return env


def make_env(task: str, seed: int, task_kwargs=None, monitor_path=None, monitor_elapsed_s: float = 0.0):
    """A picklable factory (for SubprocVecEnv) of the monitored Gymnasium environment. A monitor file that exists
    is appended to (a resumed run continues its history); its times continue from ``monitor_elapsed_s``."""
    env_id = gym_id(task)

    def _make():
        env = _monitored(gymnasium.make(env_id, task_kwargs=task_kwargs), monitor_path, monitor_elapsed_s)
        env.reset(seed=seed)
        return env

    return _make


def make_batched_env(task: str, seed: int, n_envs: int, task_kwargs=None, monitor_dir=None,
                     monitor_elapsed_s: float = 0.0, nthread: int | None = None):
    """The SB3 vector env of ``n_envs`` monitored environments in one process, their physics on ``nthread``
    threads: the CPU batched env (:class:`~auv_mujoco.train.batch_adapter.BatchVecEnv`) where the task has one, else
    :class:`~auv_mujoco.train.vec_adapter.BatchedVecEnv`. Either gives the transitions, monitor files
    (``monitor_dir/worker<i>.monitor.csv``) and episode infos of a ``DummyVecEnv`` of :func:`make_env` factories
    with seeds ``seed + i`` (each environment is reset once with its seed, as those factories do)."""
    domain, name = tasks.resolve(task)
    if registry.entry(domain, name).batch is not None:  # no per-world Python on the step
        from auv_mujoco.tasks.batch_env import BatchVectorEnv
        from auv_mujoco.train.batch_adapter import BatchVecEnv

        batch = BatchVectorEnv(n_envs, domain, name, task_kwargs, nthread=nthread, autoreset_mode="SameStep")
        env = BatchVecEnv(batch, monitor_dir, monitor_elapsed_s, env_id=gym_id(task))
        env.seed(seed)
        env.reset()
        return env
    from auv_mujoco.train.vec_adapter import BatchedVecEnv

    venv = gymnasium.make_vec(gym_id(task), num_envs=n_envs, vectorization_mode="vector_entry_point",
                              task_kwargs=task_kwargs, nthread=nthread)
    paths = [None if monitor_dir is None else str(Path(monitor_dir) / f"worker{i}") for i in range(n_envs)]
    env = BatchedVecEnv(venv, [lambda e, p=p: _monitored(e, p, monitor_elapsed_s) for p in paths])
    env.seed(seed)
    env.reset()
    return env
