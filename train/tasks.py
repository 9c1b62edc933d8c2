"""Task names for training: ``domain/task`` (e.g. ``seafloor_following/paper``) or a Gymnasium id."""

from __future__ import annotations

import gymnasium
from stable_baselines3.common.monitor import Monitor

from auv_mujoco.registration import GYM_IDS

_BY_TASK = {f"{d}/{t}": i for i, (d, t) in GYM_IDS.items()}


def task_names() -> list[str]:
    return sorted(_BY_TASK)


def gym_id(task: str) -> str:
    """Gymnasium id of a task name or id; ValueError listing the valid names."""
    if task in _BY_TASK:
        return _BY_TASK[task]
    if task in GYM_IDS:
        return task
    raise ValueError(f"unknown task '{task}'; valid tasks: {', '.join(task_names())}")


def check_task_kwargs(task: str, task_kwargs, where: str = "task_kwargs") -> None:
    """ValueError naming ``where`` when ``task_kwargs`` is not a mapping or the task does not take one of its keys
    (builds the task once: a bad key fails here, not after hours of training)."""
    if not task_kwargs:
        return
    if not isinstance(task_kwargs, dict):
        raise ValueError(f"{where} must be a mapping, got {task_kwargs!r}")
    from auv_mujoco import tasks

    domain, name = task_name(task).split("/")
    try:
        tasks.load(domain, name, task_kwargs=task_kwargs)
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None


def task_name(task: str) -> str:
    """Canonical ``domain/task`` of a task name or Gymnasium id."""
    d, t = GYM_IDS[gym_id(task)]
    return f"{d}/{t}"


def make_env(task: str, seed: int, task_kwargs=None, monitor_path=None):
    """A picklable factory (for SubprocVecEnv) of the monitored Gymnasium environment."""
    env_id = gym_id(task)

    def _make():
        env = gymnasium.make(env_id, task_kwargs=task_kwargs)
        env = Monitor(env, monitor_path, info_keywords=())
        env.reset(seed=seed)
        return env

    return _make
