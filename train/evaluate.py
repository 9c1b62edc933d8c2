"""``auv-mujoco evaluate``: a trained run or a baseline on held-out seeds, with metrics, JSON and plots."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import gymnasium
import numpy as np
import yaml

from auv_mujoco.train import baselines, metrics
from auv_mujoco.train.tasks import gym_id, task_name

# Signals in rad reported in degrees (as paper 001's tables); controls named here likewise.
DEGREES = ("pitch_error", "attitude_error", "roll_error", "yaw_error", "heading_error", "stern_planes")


class TrainedPolicy:
    """A stable-baselines3 model (best or latest checkpoint) of a run directory, deterministic."""

    def __init__(self, run_dir: Path, env):
        from auv_mujoco.train.runner import ALGO_CLASSES

        run_dir = Path(run_dir)
        cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
        path = run_dir / "best" / "best_model.zip"
        if not path.exists():
            path = run_dir / "checkpoints" / "latest.zip"
        if not path.exists():
            raise ValueError(f"'{run_dir}' holds no model (best/best_model.zip or checkpoints/latest.zip)")
        try:
            self.model = ALGO_CLASSES[cfg["algo"]].load(path, device="cpu")
        except (zipfile.BadZipFile, EOFError, KeyError, ValueError) as exc:
            raise ValueError(f"cannot read the checkpoint {path}: {exc}") from exc
        if self.model.observation_space.shape != env.observation_space.shape or \
                self.model.action_space.shape != env.action_space.shape:
            raise ValueError(f"checkpoint {path} was trained on observations {self.model.observation_space.shape} "
                             f"and actions {self.model.action_space.shape}, but task has "
                             f"{env.observation_space.shape} and {env.action_space.shape}")
        self.obs_rms = None
        vn = path.parent / "vecnormalize.pkl"
        if cfg.get("normalize") and vn.exists():
            import pickle

            with open(vn, "rb") as f:
                vec_normalize = pickle.load(f)
            self.obs_rms = vec_normalize.obs_rms if vec_normalize.norm_obs else None
        self.env = env

    def reset(self):
        pass

    def act_normalised(self, flat_obs):
        if self.obs_rms is not None:
            flat_obs = np.clip((flat_obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + 1e-8), -10, 10)
        action, _ = self.model.predict(flat_obs.astype(np.float32), deterministic=True)
        return action


def run_episode(env, policy, seed: int) -> dict:
    """One episode; returns the per-step record used by :func:`metrics.episode_metrics`."""
    flat, info = env.reset(seed=seed)
    policy.reset()
    base = env.unwrapped
    hist = dict(t=[], reward=[], action=[], signals={}, terms={}, position=[], euler=[])
    if hasattr(base.physics, "obstacles"):  # the course of this episode, for the trajectory plots
        centres, radii = base.physics.obstacles()
        hist["obstacles"] = dict(centres=centres.tolist(), radii=radii.tolist(), target=base.physics.target().tolist(),
                                 start=base.physics.position().tolist())
    done = False
    while not done:
        if isinstance(policy, TrainedPolicy):
            a = np.asarray(policy.act_normalised(flat), dtype=float)
        else:
            a = base.to_normalised(policy(base.last_observation))
        a = np.clip(a, -1.0, 1.0)
        flat, reward, terminated, truncated, info = env.step(a)
        done = terminated or truncated
        ph = base.physics
        hist["t"].append(ph.time())
        hist["reward"].append(reward)
        hist["action"].append(base.to_physical(a))
        hist["position"].append(ph.position())
        hist["euler"].append(ph.euler())
        for k, v in info.items():
            if k.startswith("reward/"):
                hist["terms"].setdefault(k[7:], []).append(v)
            elif k != "diverged":
                hist["signals"].setdefault(k, []).append(v)
        hist["diverged"] = bool(info.get("diverged", False))
    hist["terminated"] = bool(terminated)
    return hist


def evaluate(policy: str, task: str | None = None, episodes: int = 10, seed_start: int = 100_000,
             json_path=None, plots_dir=None, task_kwargs=None) -> dict:
    """Evaluate a run directory or a baseline (``pid``, ``zero``, ``random``) on seeds ``seed_start..``;
    ``task_kwargs``: the task's constructor arguments (e.g. a shorter ``time_limit``), default the task's own."""
    run_dir = None
    if policy not in ("pid", "zero", "random"):
        run_dir = Path(policy)
        if not (run_dir / "config.yaml").exists():
            raise ValueError(f"'{policy}' is neither a run directory (with config.yaml) nor one of pid, zero, random")
        trained_task = yaml.safe_load((run_dir / "config.yaml").read_text())["task"]
        task = task or trained_task
    if task is None:
        raise ValueError("--task is required with a baseline policy")
    name = task_name(task)
    domain = name.split("/")[0]
    env = gymnasium.make(gym_id(name), task_kwargs=task_kwargs)
    base = env.unwrapped
    if run_dir is not None:
        pol = TrainedPolicy(run_dir, env)
    else:
        pol = baselines.make(policy, domain, base._lo, base._hi, base.control_dt, seed=seed_start)
    n_actions = base.action_space.shape[0]
    names = (base.env.action_spec().name or "").split("\t")  # the task's action names, in action order
    controls = names if len(names) == n_actions else [f"a{i}" for i in range(n_actions)]
    episodes_out, records = [], []
    for k in range(episodes):
        hist = run_episode(env, pol, seed_start + k)
        m = metrics.episode_metrics(hist, controls, degrees=DEGREES)
        m.update(metrics.task_criterion(hist["t"], hist["signals"]))
        m["diverged"] = hist["diverged"]
        m["seed"] = seed_start + k
        episodes_out.append(m)
        records.append(hist)
    env.close()
    summary = _summarise(episodes_out)
    result = dict(policy=str(policy), task=name, episodes=episodes, seed_start=seed_start, summary=summary,
                  per_episode=episodes_out, task_kwargs=dict(task_kwargs or {}))
    if json_path:
        Path(json_path).write_text(json.dumps(result, indent=1, default=float))
    if plots_dir:
        from auv_mujoco.train import plots

        plots.episode_plots(records[0], name, Path(plots_dir), controls)
        if run_dir is not None:
            plots.training_curves(run_dir, Path(plots_dir))
    return result


def _summarise(rows):
    """Mean, std, min, max of every metric (rates for flags); a metric only some episodes have (the time to
    success) is summarised over those."""
    out = {}
    keys = list(dict.fromkeys(k for r in rows for k in r))
    for key in keys:
        if key == "seed":
            continue
        vals = [r[key] for r in rows if key in r]
        if isinstance(vals[0], bool):
            out[f"{key}_rate"] = float(np.mean(vals))
        else:
            v = np.asarray(vals, dtype=float)
            out[key] = dict(mean=float(v.mean()), std=float(v.std()), min=float(v.min()), max=float(v.max()))
    return out
