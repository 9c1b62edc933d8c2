"""Paper 001's figures from the sweep's run directories: Figure 7 (the paper's average reward during training) and
Figure 8 (the control signal and response of each architecture's best seed and PID on one held-out seed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def reward_curves(sweep_dir: Path, rows) -> dict:
    """Per architecture: the paper's average reward (10-episode window) against the episode, for each seed."""
    from auv_mujoco.train.plots import monitor_episodes

    curves = {}
    for r in rows:
        returns = [x for rs, _ in monitor_episodes(sweep_dir / "trials" / r["trial_id"]).values() for x in rs]
        if returns:
            window = np.array([np.mean(returns[max(0, i - 9): i + 1]) for i in range(len(returns))])
            curves.setdefault(r["setting"]["arch"], []).append(window)
    return curves


def figure7(curves, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for i, (arch, per_seed) in enumerate(sorted(curves.items())):
        colour = f"C{i}"
        for k, c in enumerate(per_seed):
            ax.plot(np.arange(1, len(c) + 1), c, color=colour, lw=1.2, alpha=0.8, label=arch if k == 0 else None)
    ax.set(xlabel="training episode", ylabel="average reward (10-episode window)",
           title="Figure 7 (ours): average reward during training, one line per seed")
    ax.set_yscale("symlog", linthresh=1000)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure8(records: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    n = len(records)
    fig, axes = plt.subplots(3, n, figsize=(4.2 * n, 7.5), sharex=True, squeeze=False)
    for j, (label, h) in enumerate(records.items()):
        t = np.asarray(h["t"])
        axes[0, j].plot(t, np.degrees(np.asarray(h["action"])[:, 0]), lw=0.9)
        axes[0, j].set(title=label, ylabel="stern planes (deg)" if j == 0 else None)
        axes[1, j].plot(t, np.degrees(h["signals"]["pitch_error"]), lw=0.9, color="C1")
        axes[1, j].set(ylabel="pitch error (deg)" if j == 0 else None)
        axes[2, j].plot(t, h["signals"]["altitude_error"], lw=0.9, color="C2")
        axes[2, j].axhspan(-0.1, 0.1, color="C2", alpha=0.15)
        axes[2, j].set(ylabel="altitude error (m)" if j == 0 else None, xlabel="time (s)")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    fig.suptitle("Figure 8 (ours): control signal and response on the first held-out seed (band: ±0.1 m)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def episodes(sweep_dir: Path, rows, task: str, seed: int, task_kwargs=None) -> dict:
    """One held-out episode per architecture (its best seed by criterion, then return) and PID, for Figure 8."""
    import gymnasium

    from auv_mujoco.train import evaluate
    from auv_mujoco.train.envs import gym_id
    from auv_mujoco.train.policy import load_policy

    env = gymnasium.make(gym_id(task), task_kwargs=task_kwargs)
    out = {}
    for arch in sorted({r["setting"]["arch"] for r in rows}, key=lambda a: [int(x) for x in a.split("-")]):
        ok = [r for r in rows if r["setting"]["arch"] == arch and r["status"] == "ok"]
        if not ok:
            continue
        best = max(ok, key=lambda r: (r["metrics"].get("paper001_criterion_fraction", 0.0), r["metrics"]["return"]))
        pol = load_policy(str(sweep_dir / "trials" / best["trial_id"]), env)
        out[f"DDPG {arch} (seed {best['seed']})"] = evaluate.run_episode(env, pol, seed)
    out["PID"] = evaluate.run_episode(env, load_policy("pid", env, seed=seed), seed)
    env.close()
    return out
