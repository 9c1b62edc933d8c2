"""dm-control tasks and Gymnasium environments (installed as ``auv_mujoco.tasks``).

``load(domain, task, task_kwargs=None, environment_kwargs=None)`` and ``ALL_TASKS``, as dm_control's suite.
"""

from __future__ import annotations

import importlib

#: domain name -> module that defines its ``SUITE``.
_DOMAINS = {
    "seafloor_following": "auv_mujoco.tasks.seafloor_following",
    "obstacle_course": "auv_mujoco.tasks.obstacle_course",
    "eca_a9": "auv_mujoco.tasks.eca_a9_control",
}


def _suite(domain: str):
    if domain not in _DOMAINS:
        raise ValueError(f"unknown domain '{domain}'; valid domains: {', '.join(sorted(_DOMAINS))}")
    return importlib.import_module(_DOMAINS[domain]).SUITE


def tasks_of(domain: str) -> tuple[str, ...]:
    return tuple(_suite(domain))


def all_tasks() -> tuple[tuple[str, str], ...]:
    """Every (domain, task) pair."""
    return tuple((d, t) for d in _DOMAINS for t in tasks_of(d))


def load(domain: str, task: str, task_kwargs=None, environment_kwargs=None):
    """A dm_control ``control.Environment``; ``task_kwargs`` may hold ``random`` (seed) and task constants."""
    suite = _suite(domain)
    if task not in suite:
        raise ValueError(f"unknown task '{task}' of domain '{domain}'; valid tasks: {', '.join(suite)}")
    return suite[task](environment_kwargs=environment_kwargs, **dict(task_kwargs or {}))


ALL_TASKS = all_tasks()


def hook_free_count() -> int:
    """Number of MjData with hydrodynamics attached in this process (for leak checks)."""
    from auv_mujoco.hydro import hook

    return len(hook._HANDLES)
