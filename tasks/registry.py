"""Every task in one table: domain, task, Gymnasium id, the CPU factory and the MuJoCo Warp batched task.

:func:`auv_mujoco.tasks.load`, the Gymnasium ids (:mod:`auv_mujoco.registration`) and the Warp backend
(:mod:`~auv_mujoco.tasks.warp_env`) all read :data:`TASKS`. Constructors are named as ``"module:attribute"`` and
imported when first used, so that ``import auv_mujoco`` imports no task module and no Warp.
"""

from __future__ import annotations

import importlib
from typing import NamedTuple


class TaskEntry(NamedTuple):
    """One task. ``cpu``: a factory ``(time_limit=..., random=None, environment_kwargs=None, **task_kwargs)`` of a
    dm_control environment; ``warp``: its batched task class, or None where the task has no Warp backend; ``batch``: the
    terms over N worlds in numpy of the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`), or None."""

    domain: str
    task: str
    gym_id: str
    cpu: str
    warp: str | None
    batch: str | None = None


_SF, _OC, _ECA = "auv_mujoco.tasks.seafloor_following", "auv_mujoco.tasks.obstacle_course", "auv_mujoco.tasks.eca_a9"

TASKS: tuple[TaskEntry, ...] = (
    TaskEntry("seafloor_following", "paper", "auv_mujoco/SeafloorFollowing-v0", f"{_SF}.task:paper",
              f"{_SF}.batch_warp:BatchedSeafloorFollowing", f"{_SF}.batch_cpu:BatchTerms"),
    TaskEntry("seafloor_following", "fast", "auv_mujoco/SeafloorFollowingFast-v0", f"{_SF}.task:fast",
              f"{_SF}.batch_warp:BatchedSeafloorFollowing", f"{_SF}.batch_cpu:BatchTerms"),
    TaskEntry("seafloor_following", "paper_mss", "auv_mujoco/SeafloorFollowingMSS-v0", f"{_SF}.task:paper_mss",
              f"{_SF}.batch_warp:BatchedSeafloorFollowing", f"{_SF}.batch_cpu:BatchTerms"),
    TaskEntry("seafloor_following", "terrain", "auv_mujoco/SeafloorFollowingTerrain-v0", f"{_SF}.task:terrain",
              f"{_SF}.batch_warp:BatchedSeafloorTerrain", f"{_SF}.batch_cpu:BatchTerms"),
    TaskEntry("obstacle_course", "paper", "auv_mujoco/ObstacleCourse-v0", f"{_OC}.task:paper",
              f"{_OC}.batch_warp:BatchedObstacleCourse", f"{_OC}.batch_cpu:BatchTerms"),
    TaskEntry("obstacle_course", "dense", "auv_mujoco/ObstacleCourseDense-v0", f"{_OC}.task:dense",
              f"{_OC}.batch_warp:BatchedObstacleCourse", f"{_OC}.batch_cpu:BatchTerms"),
    TaskEntry("obstacle_course", "current", "auv_mujoco/ObstacleCourseCurrent-v0", f"{_OC}.task:current",
              f"{_OC}.batch_warp:BatchedObstacleCourse", f"{_OC}.batch_cpu:BatchTerms"),
    TaskEntry("eca_a9", "posture", "auv_mujoco/Posture-v0", f"{_ECA}.task:posture", f"{_ECA}.batch_warp:BatchedPosture",
              f"{_ECA}.batch_cpu:BatchTerms"),
    TaskEntry("eca_a9", "position", "auv_mujoco/Position-v0", f"{_ECA}.task:position",
              f"{_ECA}.batch_warp:BatchedPosition", f"{_ECA}.batch_cpu:BatchTerms"),
    TaskEntry("eca_a9", "trajectory", "auv_mujoco/Trajectory-v0", f"{_ECA}.task:trajectory",
              f"{_ECA}.batch_warp:BatchedTrajectory", f"{_ECA}.batch_cpu:BatchTerms"),
)

#: domain -> its tasks, in table order (a domain's first task is its default, as in dm_control's suite)
DOMAINS: dict[str, tuple[str, ...]] = {}
for _entry in TASKS:
    DOMAINS[_entry.domain] = DOMAINS.get(_entry.domain, ()) + (_entry.task,)
_BY_NAME = {(e.domain, e.task): e for e in TASKS}
#: Gymnasium id -> (domain, task)
GYM_IDS: dict[str, tuple[str, str]] = {e.gym_id: (e.domain, e.task) for e in TASKS}


def entry(domain: str, task: str) -> TaskEntry:
    """The row of ``domain/task``; ValueError naming the valid domains or tasks."""
    if domain not in DOMAINS:
        raise ValueError(f"unknown domain '{domain}'; valid domains: {', '.join(sorted(DOMAINS))}")
    if (domain, task) not in _BY_NAME:
        raise ValueError(f"unknown task '{task}' of domain '{domain}'; valid tasks: {', '.join(DOMAINS[domain])}")
    return _BY_NAME[(domain, task)]


def constructor(path: str):
    """The object a ``"module:attribute"`` of the table names."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)
