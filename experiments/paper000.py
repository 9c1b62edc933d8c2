"""Paper 000 reproduction: DDPG posture, position and trajectory control of the ECA A9, against PID.

For each task (``eca_a9/posture``, ``eca_a9/position``, ``eca_a9/trajectory``): DDPG with ``paper000-ddpg`` trained
to a step / wall-clock budget, then its best model and the PID baseline on the same 20 held-out seeds (400000..),
with the error statistics (attitude, position, path) and one episode of each plotted. The paper reports its
results as figures only (no table), so the page gives ours beside the PID baseline.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from auv_mujoco.experiments import common, release
from auv_mujoco.train.rundir import RunDir

TASKS = ("eca_a9/posture", "eca_a9/position", "eca_a9/trajectory")
SEED_START = 400_000
# A full reproduction: three runs of 55 minutes (3 hours on 2 cores with the evaluations).
FULL = dict(timesteps=400_000, max_minutes=55.0, episodes=20)
QUICK = dict(timesteps=300, max_minutes=None, episodes=1, eval_task_kwargs={"time_limit": 30},
             overrides=("learning_starts=50", "task_kwargs.time_limit=10", "eval_episodes=1", "eval_freq=150"))
# Per task: the error signal that judges it, and its unit on the page.
ERRORS = {"eca_a9/posture": ("attitude_error", "deg"), "eca_a9/position": ("position_error", "m"),
          "eca_a9/trajectory": ("path_error", "m")}
COLUMNS = ("success_rate", "failure_rate", "return")


def _line(name, task, summary) -> dict:
    err, _ = ERRORS[task]
    row = dict(policy=name, task=task)
    for key in (f"{err}_mean_abs", f"{err}_max_abs", f"{err}_mse", "time_to_success_s", *COLUMNS):
        v = summary.get(key)
        row[key] = None if v is None else (v["mean"] if isinstance(v, dict) else v)
        if isinstance(v, dict):
            row[f"{key}_std"] = v["std"]
    return row


def _figure(task, records: dict, path: Path) -> None:
    """The judging error over time for each policy (left) and the plan view of the paths (right)."""
    import matplotlib.pyplot as plt

    err, unit = ERRORS[task]
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for name, h in records.items():
        v = np.asarray(h["signals"][err])
        ax[0].plot(h["t"], np.degrees(v) if unit == "deg" else v, label=name)
        pos = np.asarray(h["position"])
        ax[1].plot(pos[:, 0], pos[:, 1], label=name)
    ax[0].set(xlabel="time (s)", ylabel=f"{err} ({unit})", title=f"{task}: first held-out seed")
    ax[1].set(xlabel="x east (m)", ylabel="y north (m)", title="plan view")
    ax[1].set_aspect("equal", adjustable="datalim")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _records(task, run_dir, seed, task_kwargs=None) -> dict:
    import gymnasium

    from auv_mujoco.train import evaluate
    from auv_mujoco.train.envs import gym_id
    from auv_mujoco.train.policy import load_policy

    env = gymnasium.make(gym_id(task), task_kwargs=task_kwargs)
    out = {"DDPG": evaluate.run_episode(env, load_policy(str(run_dir), env), seed),
           "PID": evaluate.run_episode(env, load_policy("pid", env), seed)}
    env.close()
    return out


def _fmt(v, std=None):
    return "–" if v is None else f"{v:.3g}" + ("" if std is None else f" ± {std:.2g}")


def markdown(lines, runs, quick, figures, plan) -> str:
    n = lines[0]["episodes"]
    md = ["# Paper 000 reproduced: DDPG 6-DOF control of the ECA A9" + (" (--quick)" if quick else ""), "",
          f"DDPG with configuration `paper000-ddpg` on each task, seed 0, budget {plan['timesteps']} steps or "
          f"{plan['max_minutes'] or 'no'} minutes per task; best model (deterministic) and the PID "
          f"baseline on the held-out seeds {SEED_START}..{SEED_START + n - 1}. Errors are means over the episodes "
          "of each episode's mean |error|, max |error| and mean squared error, ± their standard deviation over the "
          "episodes; success and failure are rates over the episodes (success: position, reached within 2 m).", ""]
    for task in TASKS:
        err, unit = ERRORS[task]
        run = runs[task]
        md += [f"## `{task}`", "", f"Training: {run['steps']} steps, {run['episodes']} episodes, "
               f"{run['wall_s'] / 60:.1f} min. Released as `{release.PUBLISHED}/{run['release'].name}`.", "",
               f"| policy | mean \\|{err}\\| ({unit}) | max \\|{err}\\| ({unit}) | MSE ({unit}²) | time to success (s) "
               "| success | failure | return |", "|---|---|---|---|---|---|---|---|"]
        for ln in (x for x in lines if x["task"] == task):
            md.append("| " + " | ".join([ln["policy"]] + [_fmt(ln[k], ln.get(f"{k}_std")) for k in (
                f"{err}_mean_abs", f"{err}_max_abs", f"{err}_mse", "time_to_success_s", *COLUMNS)]) + " |")
        md.append("")
    md += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    md += common.how_made(plan["command"])
    return "\n".join(md)


def reproduce(out: Path, quick: bool = False, workers: int | None = None, docs: Path | None = None,
              max_minutes: float | None = None) -> dict:
    """Train (or continue) the three runs, evaluate them and PID, write ``out/paper000.md`` with its figures;
    ``workers``: evaluation processes (default 2; the three trainings run one after the other)."""
    out, plan = common.start(out, QUICK if quick else FULL, "paper000", quick, max_minutes)
    lines, runs, figures = [], {}, []
    for task in TASKS:
        name = task.split("/")[1]
        run_dir = out / name
        wall = common.train_to_budget(task, "ddpg", "paper000-ddpg", run_dir, plan)
        runs[task] = dict(steps=RunDir(run_dir).steps_done(), wall_s=wall, episodes=common.training_episodes(run_dir))
        jobs = {label: dict(policy=policy, task=task, episodes=plan["episodes"], seed_start=SEED_START,
                            json_path=str(out / f"{name}_{label}.json"), task_kwargs=plan.get("eval_task_kwargs"))
                for label, policy in (("DDPG", str(run_dir)), ("PID", "pid"))}
        results = common.evaluate_all(jobs, workers=1 if quick else (workers or 2))
        lines += [dict(_line(label, task, res["summary"]), episodes=plan["episodes"]) for label, res in results.items()]
        err, unit = ERRORS[task]
        runs[task]["release"] = release.release(
            run_dir, out / "policies" / f"paper000-ddpg-{name}-s0", f"DDPG (paper 000) on `{task}`", results,
            [(f"{err}_mean_abs", f"mean \\|{err}\\| ({unit})"), (f"{err}_max_abs", f"max \\|{err}\\| ({unit})"),
             (f"{err}_mse", f"{err} MSE ({unit}²)"), ("time_to_success_s", "time to success (s)"),
             ("success_rate", "success rate"), ("failure_rate", "failure rate"), ("return", "return")],
            f"From `{plan['command']}`: see docs/results/paper000.md.")
        figures.append(out / f"paper000_{name}.png")
        _figure(task, _records(task, run_dir, SEED_START, plan.get("eval_task_kwargs")), figures[-1])
    (out / "paper000.md").write_text(markdown(lines, runs, quick, figures, plan))
    (out / "table.json").write_text(json.dumps(lines, indent=1))
    common.copy_to(docs, [out / "paper000.md", *figures])
    return dict(dir=out, lines=lines, failed=[], page=out / "paper000.md", figures=figures)
