"""What to film: a task by name and a policy (a training run directory or a baseline)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

BASELINES = ("pid", "zero", "random")


def resolve_task(name: str) -> tuple[str, str]:
    """``(domain, task)`` of a Gymnasium id, a ``domain/task`` or a domain (its first task); ValueError otherwise."""
    from auv_mujoco import tasks
    from auv_mujoco.registration import GYM_IDS

    if name in GYM_IDS:
        return GYM_IDS[name]
    if "/" in name:
        domain, task = name.split("/", 1)
        if task not in tasks.tasks_of(domain):
            raise ValueError(f"unknown task '{task}' of domain '{domain}'; valid tasks: "
                             f"{', '.join(tasks.tasks_of(domain))}")
        return domain, task
    try:
        return name, tasks.tasks_of(name)[0]
    except ValueError:
        valid = sorted({f"{d}/{t}" for d, t in tasks.ALL_TASKS} | set(GYM_IDS) | {d for d, _ in tasks.ALL_TASKS})
        raise ValueError(f"unknown task '{name}'; valid: {', '.join(valid)}") from None


def run_task(run_dir) -> str:
    """The task a run directory was trained on (its ``config.yaml``)."""
    import yaml

    cfg = Path(run_dir) / "config.yaml"
    if not cfg.exists():
        raise ValueError(f"'{run_dir}' is neither a run directory (with config.yaml) nor one of {', '.join(BASELINES)}")
    return yaml.safe_load(cfg.read_text())["task"]


class Policy:
    """``policy(env, flat_obs) -> action in [-1, 1]`` for an :class:`~auv_mujoco.tasks.gym_env.AUVEnv`, as
    ``auv-mujoco evaluate`` acts: trained models on the flat observation, baselines on the observation dict."""

    def __init__(self, name: str, env, domain: str, seed: int = 0):
        self.name = str(name)
        if self.name in BASELINES:
            from auv_mujoco.train import baselines

            self._baseline = baselines.make(self.name, domain, env._lo, env._hi, env.control_dt, seed=seed)
            self._trained = None
        else:
            run_task(self.name)
            from auv_mujoco.train.evaluate import TrainedPolicy

            self._trained, self._baseline = TrainedPolicy(Path(self.name), env), None

    def reset(self) -> None:
        (self._trained or self._baseline).reset()

    def __call__(self, env, flat_obs) -> np.ndarray:
        if self._trained is not None:
            a = np.asarray(self._trained.act_normalised(flat_obs), dtype=float)
        else:
            a = env.to_normalised(self._baseline(env.last_observation))
        return np.clip(a, -1.0, 1.0)
