"""Named corrections to paper 000's ECA A9 tasks: the reward and action-range changes that the diagnosis and the
ablation of ``docs/results/paper000.md`` measured, each a task option, ``corrections=("arrival_bonus", ...)``.

The tasks as first written are our reading of the paper (which gives no constants); a correction changes reward
weights or the fin range, never the plant, the observations or the errors that judge a policy, so a corrected run
and PID on the task as written compare on the same error signals.

- ``arrival_bonus`` (position): the ``success`` weight 300 (was 10). Lingering near the target out-earned arriving:
  the released DDPG's 5 misses returned 299 on average, its 15 arrivals 179.
- ``progress_reward`` (posture): the ``progress`` weight 1 (was 0). The attitude term's slope, 0.053 per rad, was
  too weak for the critic: the actor collapsed to a corner of the action box.
- ``fin_range`` (all three): ``fin_limit`` 0.15 rad (was 0.35), below the fins' 0.1745 rad stall. PID never uses
  more than 0.22 rad; the released DDPG saturated its fins on 62-91 % of steps.
- ``smooth_control`` (all three): the ``control`` weight 1 (was 0.1), ten times the cost of changing the action
  (bang-bang fins).
"""

from __future__ import annotations

from dataclasses import dataclass, field

ALL_TASKS = ("posture", "position", "trajectory")


@dataclass(frozen=True)
class Correction:
    """Reward weights (term -> weight) and an optional fin limit (rad) that replace the task's defaults."""

    tasks: tuple[str, ...]
    weights: dict = field(default_factory=dict)
    fin_limit: float | None = None


CORRECTIONS = {
    "arrival_bonus": Correction(("position",), weights={"success": 300.0}),
    "progress_reward": Correction(("posture",), weights={"progress": 1.0}),
    "fin_range": Correction(ALL_TASKS, fin_limit=0.15),
    "smooth_control": Correction(ALL_TASKS, weights={"control": 1.0}),
}


def names(corrections) -> tuple[str, ...]:
    """``corrections`` (a name, or a list or tuple of names) as a tuple of known, distinct names; ValueError naming
    the valid ones."""
    if isinstance(corrections, str):
        corrections = (corrections,)
    if not isinstance(corrections, (list, tuple)) or not all(isinstance(c, str) for c in corrections):
        raise ValueError(f"corrections must be a name or a list of names ({', '.join(CORRECTIONS)}), got "
                         f"{corrections!r}")
    unknown = [c for c in corrections if c not in CORRECTIONS]
    if unknown:
        raise ValueError(f"unknown correction(s) {', '.join(map(repr, unknown))}; valid: {', '.join(CORRECTIONS)}")
    if len(set(corrections)) != len(corrections):
        raise ValueError(f"corrections lists a name twice: {list(corrections)!r}")
    return tuple(corrections)


def apply(task: str, corrections, weights: dict | None, fin_limit: float | None) -> tuple[dict, float | None]:
    """The task's ``weights`` and ``fin_limit`` arguments with ``corrections`` applied. ValueError for a correction
    of another task, or one that sets what the caller also set (which would win is not obvious)."""
    weights = dict(weights or {})
    for name in names(corrections):
        c = CORRECTIONS[name]
        if task not in c.tasks:
            raise ValueError(f"correction {name!r} is for the {' and '.join(c.tasks)} task, not {task}")
        both = sorted(set(c.weights) & set(weights))
        if both:
            raise ValueError(f"correction {name!r} sets the weight of {', '.join(both)}, which weights also sets "
                             "(or another correction does): give it once")
        weights.update(c.weights)
        if c.fin_limit is not None:
            if fin_limit is not None:
                raise ValueError(f"correction {name!r} sets fin_limit, which is also given ({fin_limit!r}): give "
                                 "it once")
            fin_limit = c.fin_limit
    return weights, fin_limit
