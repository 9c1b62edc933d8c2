"""Paper 002 reproduction: PPO path planning among spheres with the multibeam sonar (Figs. 7-9, success rate).

Trains PPO with ``paper002-ppo`` (Table V) on ``obstacle_course/paper`` (Table VI), then evaluates the best model
on the paper's "20 randomly generated environments" (seeds 200000..200019) and on 100 further held-out courses
(300000..300099), with the line-of-sight PID baseline on the same courses. Paper: 19 of 20 (95 %) after 5000
training episodes.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from auv_mujoco.experiments import common, release
from auv_mujoco.train.rundir import RunDir

TASK = "obstacle_course/paper"
SEEDS_20, SEEDS_100 = 200_000, 300_000
PAPER_SUCCESS, PAPER_EPISODES = 0.95, 5000
# A full reproduction: the step budget and wall-clock cap that fit 3 hours on 2 cores (PPO, 2 environments).
FULL = dict(timesteps=3_000_000, max_minutes=150.0, n_envs=2, episodes=(20, 100))
QUICK = dict(timesteps=256, max_minutes=None, n_envs=1, episodes=(1, 2),
             eval_task_kwargs={"target_distance": 60.0, "time_limit": 90},
             overrides=("n_steps=64", "batch_size=32", "task_kwargs.time_limit=10", "eval_episodes=1",
                        "eval_freq=128"))
# The evaluations (PPO and PID, two course sets) run in this many processes once training is over.
EVAL_WORKERS = 2
COLUMNS = (("success_rate", "success"), ("collision_rate", "collision"), ("return", "return"),
           ("length", "steps"), ("duration_s", "time (s)"))


def _row(name, summary) -> dict:
    row = dict(policy=name)
    for key, _ in COLUMNS:
        v = summary.get(key)
        row[key] = v["mean"] if isinstance(v, dict) else v
    return row


def _episodes_for_figure9(run_dir: Path, seeds, task_kwargs=None) -> list[dict]:
    import gymnasium

    from auv_mujoco.train import evaluate
    from auv_mujoco.train.envs import gym_id
    from auv_mujoco.train.policy import load_policy

    env = gymnasium.make(gym_id(TASK), task_kwargs=task_kwargs)
    pol = load_policy(str(run_dir), env)
    out = []
    for s in seeds:
        h = evaluate.run_episode(env, pol, s)
        reached = max(h["signals"]["success"]) > 0
        h["label"] = f"seed {s}: " + ("target reached" if reached else "target not reached") + \
            f" in {h['t'][-1]:.0f} s"
        out.append(h)
    env.close()
    return out


def _figure8(per_episode, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    k = np.arange(1, len(per_episode) + 1)
    ok = np.array([bool(e.get("success")) for e in per_episode])
    ax[0].bar(k, [e["return"] for e in per_episode], color=np.where(ok, "C0", "C3"))
    ax[0].set(ylabel="episode return",
              title=f"Fig. 8 (ours): the {len(per_episode)} test environments (red: target not reached)")
    ax[1].bar(k, [e["length"] for e in per_episode], color=np.where(ok, "C0", "C3"))
    ax[1].set(ylabel="steps", xlabel="environment")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def markdown(rows, plan, wall, quick, run_dir, figures, rel) -> str:
    steps, episodes = RunDir(run_dir).steps_done(), common.training_episodes(run_dir)
    head = ["policy", "courses"] + [name for _, name in COLUMNS]
    md = ["# Paper 002 reproduced: PPO path planning with a multibeam sonar" + (" (--quick)" if quick else ""), "",
          f"Task `{TASK}` (ECA A9, 10 spheres, 400 m to the target, 0.1 s step), PPO with configuration "
          f"`paper002-ppo` (Table V), seed 0, {plan['n_envs']} environment(s), budget {plan['timesteps']} steps or "
          f"{plan['max_minutes'] or 'no'} minutes: {steps} steps, {episodes} training episodes, {wall / 60:.1f} min. "
          f"Evaluation of the best model (deterministic) on the {plan['episodes'][0]} "
          f"courses of seeds {SEEDS_20}.. (the paper's 20 test environments) and the {plan['episodes'][1]} of seeds "
          f"{SEEDS_100}.., the PID baseline on the same courses.", "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        md.append("| " + " | ".join([r["policy"], str(r["courses"])] +
                                    ["–" if r[k] is None else f"{r[k]:.3g}" for k, _ in COLUMNS]) + " |")
    md += ["", f"Paper 002: {PAPER_SUCCESS:.0%} success (19 of 20 environments) after {PAPER_EPISODES} training "
           "episodes (its step count is not given).", "", "## Figures", ""]
    md += [f"![{p.stem}]({p.name})" for p in figures]
    md += common.how_made(plan["command"], f"Training run: `{run_dir}`, released as `{release.PUBLISHED}/{rel.name}`.")
    return "\n".join(md)


def reproduce(out: Path, quick: bool = False, workers: int | None = None, docs: Path | None = None,
              max_minutes: float | None = None) -> dict:
    """Train, evaluate and write ``out/paper002.md`` with its figures (re-running continues the training)."""
    from auv_mujoco.train import plots

    out, plan = common.start(out, QUICK if quick else FULL, "paper002", quick, max_minutes)
    if workers is not None and not quick:
        plan["n_envs"] = workers
        plan["command"] += f" --workers {workers}"
    run_dir = out / "ppo"
    wall = common.train_to_budget(TASK, "ppo", "paper002-ppo", run_dir, plan)
    n20, n100 = plan["episodes"]
    jobs = {(name, n, start): dict(policy=policy, task=TASK, episodes=n, seed_start=start,
                                   json_path=str(out / f"{name.split()[0]}_{start}_{n}.json"),
                                   task_kwargs=plan.get("eval_task_kwargs"))
            for name, policy in (("PPO", str(run_dir)), ("PID (line of sight + sonar avoidance)", "pid"))
            for n, start in ((n20, SEEDS_20), (n100, SEEDS_100))}
    results = common.evaluate_all(jobs, workers=1 if quick else EVAL_WORKERS)
    rows = [dict(_row(name, r["summary"]), courses=n) for (name, n, _), r in results.items()]
    figures = [out / "paper002_training.png", out / "paper002_fig8.png", out / "paper002_fig9.png"]
    shutil.copy(plots.training_curves(run_dir, out / "plots"), figures[0])
    e20 = results[("PPO", n20, SEEDS_20)]["per_episode"]
    _figure8(e20, figures[1])
    plots.path_plot(_episodes_for_figure9(run_dir, [SEEDS_20 + k for k in range(min(3, n20))],
                                          plan.get("eval_task_kwargs")), figures[2],
                    "Fig. 9 (ours): paths on test courses (top: plan view, bottom: side view)")
    rel = release.release(
        run_dir, out / "policies" / "paper002-ppo-s0", "PPO (paper 002) on the obstacle course",
        {k[0]: results[k] for k in results if k[1:] == (n100, SEEDS_100)},
        [("success_rate", "success rate"), ("collision_rate", "collision rate"), ("return", "return"),
         ("length", "steps"), ("duration_s", "time (s)")], f"From `{plan['command']}`: see docs/results/paper002.md.")
    (out / "paper002.md").write_text(markdown(rows, plan, wall, quick, run_dir, figures, rel))
    (out / "table.json").write_text(json.dumps(rows, indent=1))
    common.copy_to(docs, [out / "paper002.md", *figures])
    return dict(dir=out, rows=rows, failed=[], page=out / "paper002.md", figures=figures)
