"""Training environments: task names (any name :func:`auv_mujoco.tasks.resolve` takes) and monitored envs."""

from __future__ import annotations

import gymnasium
from stable_baselines3.common.monitor import Monitor

from auv_mujoco import tasks
from auv_mujoco.registration import GYM_IDS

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


def make_env(task: str, seed: int, task_kwargs=None, monitor_path=None, monitor_elapsed_s: float = 0.0):
    """A picklable factory (for SubprocVecEnv) of the monitored Gymnasium environment. A monitor file that exists
    is appended to (a resumed run continues its history); its times continue from ``monitor_elapsed_s``."""
    env_id = gym_id(task)

    def _make():
        import time

        env = gymnasium.make(env_id, task_kwargs=task_kwargs)
        env = Monitor(env, monitor_path, info_keywords=(), override_existing=monitor_elapsed_s == 0.0)
        env.t_start = time.time() - monitor_elapsed_s
        env.reset(seed=seed)
        return env

    return _make
