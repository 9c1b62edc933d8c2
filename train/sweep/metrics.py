"""The metric columns of a trial: ``evaluate()``'s summary flattened, and the columns a task's evaluation has."""

from __future__ import annotations


def flatten_summary(summary: dict) -> dict:
    """evaluate()'s summary as flat columns: ``metric`` (mean over episodes), ``metric_std``, ``*_rate``."""
    out = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            out[key] = float(value["mean"])
            out[f"{key}_std"] = float(value["std"])
        else:
            out[key] = float(value)
    return out


def metric_names(task: str, task_kwargs=None) -> set[str]:
    """The columns a trial's evaluation of ``task`` reports (one short episode of the zero policy shows them all;
    ``time_to_success_s`` only comes with successful episodes, so it is added where the task signals success)."""
    from auv_mujoco.train.evaluate import evaluate

    res = evaluate("zero", task, episodes=1, seed_start=0, task_kwargs=dict(task_kwargs or {}, time_limit=1.0))
    names = set(flatten_summary(res["summary"]))
    if "success_rate" in names:
        names |= {"time_to_success_s", "time_to_success_s_std"}
    return names
