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


CONE_RAYS = 7  # the beam cone: the axis and 6 rays on a ring at half the paper's 10 deg opening (sensors.Multibeam)
MODELS = (("PPO", "best"), ("PPO final", "final"))  # (label, which model of the run)


def _sonar_label(rays: int) -> str:
    return "1 ray per beam" if rays == 1 else f"{rays}-ray cone"


def _validation(run_dir: Path) -> dict:
    """The run's checkpoint evaluations (on its validation courses) and the one the selected model came from."""
    from auv_mujoco.train import trust, yamlio

    run = RunDir(run_dir)
    cfg = yamlio.load(run.config_path, "configuration")
    evals = run.evaluations()
    best = (trust.read_manifest(run.best) or {}).get("evaluation", {}).get("timesteps")
    return dict(seed_start=cfg.get("eval_seed_start"), episodes=cfg.get("eval_episodes"), selected_steps=best,
                history=[dict(timesteps=e["timesteps"], success_rate=e.get("success_rate"),
                              mean_return=e["mean_return"]) for e in evals])


def markdown(rows, plan, wall, quick, run_dir, figures, releases, validation) -> str:
    steps, episodes = RunDir(run_dir).steps_done(), common.training_episodes(run_dir)
    head = ["policy", "sonar", "courses"] + [name for _, name in COLUMNS]
    n20, n100 = plan["episodes"]
    val = validation
    md = ["# Paper 002 reproduced: PPO path planning with a multibeam sonar" + (" (--quick)" if quick else ""), "",
          f"Task `{TASK}` (ECA A9, 10 spheres, 400 m to the target, 0.1 s step), PPO with configuration "
          f"`paper002-ppo` (Table V), seed 0 (training courses seeded from 0), {plan['n_envs']} environment(s), "
          f"budget {plan['timesteps']} steps or {plan['max_minutes'] or 'no'} minutes: {steps} steps, {episodes} "
          f"training episodes, {wall / 60:.1f} min. The checkpoint is selected on {val['episodes']} validation "
          f"courses (seeds {val['seed_start']}..{val['seed_start'] + val['episodes'] - 1}, the same at every "
          f"evaluation): the model of {val['selected_steps']} steps. It and the run's final model are evaluated "
          f"(deterministic) on the paper's {n20} test environments (seeds {SEEDS_20}..{SEEDS_20 + n20 - 1}) and "
          f"{n100} held-out courses (seeds {SEEDS_100}..{SEEDS_100 + n100 - 1}), with the sonar as trained (one "
          f"ray per beam) and with a {CONE_RAYS}-ray beam cone, and the PID baseline on the same courses.", "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        md.append("| " + " | ".join([r["policy"], r["sonar"], str(r["courses"])] +
                                    ["–" if r[k] is None else f"{r[k]:.3g}" for k, _ in COLUMNS]) + " |")
    md += ["", f"Paper 002: {PAPER_SUCCESS:.0%} success (19 of 20 environments) after {PAPER_EPISODES} training "
           "episodes (its step count is not given).", "", "## Checkpoint selection", "",
           f"Success on the {val['episodes']} validation courses at each evaluation during training (ranked by "
           "success, then return; the selected one in bold):", "", "| steps | success | return |", "|---|---|---|"]
    for e in val["history"]:
        cells = [str(e["timesteps"]), "–" if e["success_rate"] is None else f"{e['success_rate']:.3g}",
                 f"{e['mean_return']:.4g}"]
        if e["timesteps"] == val["selected_steps"]:
            cells = [f"**{c}**" for c in cells]
        md.append("| " + " | ".join(cells) + " |")
    md += ["", "## Figures", ""]
    md += [f"![{p.stem}]({p.name})" for p in figures]
    md += common.how_made(plan["command"], f"Training run: `{run_dir}`, released as " + " and ".join(
        f"`{release.PUBLISHED}/{r.name}`" for r in releases) + "; every number above is in `paper002.json` and the "
                          "releases' evaluation files.")
    return "\n".join(md)


def evaluation_jobs(out: Path, run_dir: Path, plan: dict) -> dict:
    """``{(label, cone rays, courses, first seed): evaluate() arguments}``: the selected and final models with one
    ray per beam and the cone, PID, on the test and held-out courses; each written to ``out/<stem>.json``."""
    n20, n100 = plan["episodes"]
    sources = {"best": str(run_dir), "final": str(RunDir(run_dir).latest_checkpoint())}
    base_kwargs = dict(plan.get("eval_task_kwargs") or {})
    jobs = {}
    for (label, which), rays in [(m, r) for m in MODELS for r in (1, CONE_RAYS)] + [(("PID", "pid"), 1)]:
        kwargs = dict(base_kwargs, **({"sonar": {"cone_rays": rays}} if rays != 1 else {}))
        for n, start in ((n20, SEEDS_20), (n100, SEEDS_100)):
            stem = f"eval_{label.split()[0].lower()}{'' if which in ('best', 'pid') else '_' + which}" \
                   f"{'' if rays == 1 else f'_cone{rays}'}_{start}_{n}"
            jobs[(label, rays, n, start)] = dict(policy=sources.get(which, "pid"), task=TASK, episodes=n,
                                                 seed_start=start, json_path=str(out / f"{stem}.json"),
                                                 task_kwargs=kwargs or None)
    return jobs


def publish(out: Path, run_dir: Path, plan: dict, jobs: dict, results: dict) -> tuple[list[dict], list[Path]]:
    """Release the selected and the final model with their evaluations (``out/policies``); the page's rows, each
    naming the release and file that hold its numbers."""
    n20, n100 = plan["episodes"]
    names = {"PPO": "PPO (selected on validation)", "PPO final": "PPO (final model)",
             "PID": "PID (line of sight + sonar avoidance)"}
    rows = {k: dict(_row(names[k[0]], r["summary"]), sonar=_sonar_label(k[1]), courses=k[2], seed_start=k[3])
            for k, r in results.items()}
    metrics = [("success_rate", "success rate"), ("collision_rate", "collision rate"), ("return", "return"),
               ("length", "steps"), ("duration_s", "time (s)")]
    releases = []
    pid_main = ("PID", 1, n100, SEEDS_100)
    for (label, which), dest, title in (
            (MODELS[0], "paper002-ppo-s0", "PPO (paper 002) on the obstacle course, selected on validation courses"),
            (MODELS[1], "paper002-ppo-s0-final", "PPO (paper 002) on the obstacle course: the final model")):
        main = (label, 1, n100, SEEDS_100)
        extra_keys = [k for k in results if k[0] == label and k != main]
        if which == "best":  # PID's other course set is stored with the selected model
            extra_keys += [k for k in results if k[0] == "PID" and k != pid_main]
        rel = release.release(
            run_dir, out / "policies" / dest, title, {names[label]: results[main], "PID": results[pid_main]},
            metrics, f"From `{plan['command']}`: see docs/results/paper002.md.", model=which,
            extra={Path(jobs[k]["json_path"]).stem: results[k] for k in extra_keys})
        releases.append(rel)
        # where each row's numbers are stored (release() names its main files after the label's first word)
        rows[main].update(release=rel.name, file=f"eval_{names[label].split()[0].lower()}_{SEEDS_100}_{n100}.json")
        if which == "best":
            rows[pid_main].update(release=rel.name, file=f"eval_pid_{SEEDS_100}_{n100}.json")
        for k in extra_keys:
            rows[k].update(release=rel.name, file=Path(jobs[k]["json_path"]).name)
    rows = list(rows.values())
    return rows, releases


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
    jobs = evaluation_jobs(out, run_dir, plan)
    results = common.evaluate_all(jobs, workers=1 if quick else EVAL_WORKERS)
    validation = _validation(run_dir)
    figures = [out / "paper002_training.png", out / "paper002_fig8.png", out / "paper002_fig9.png"]
    shutil.copy(plots.training_curves(run_dir, out / "plots"), figures[0])
    _figure8(results[("PPO", 1, n20, SEEDS_20)]["per_episode"], figures[1])
    plots.path_plot(_episodes_for_figure9(run_dir, [SEEDS_20 + k for k in range(min(3, n20))],
                                          plan.get("eval_task_kwargs")), figures[2],
                    "Fig. 9 (ours): paths on test courses (top: plan view, bottom: side view)")
    rows, releases = publish(out, run_dir, plan, jobs, results)
    (out / "paper002.md").write_text(markdown(rows, plan, wall, quick, run_dir, figures, releases, validation))
    (out / "paper002.json").write_text(json.dumps(dict(rows=rows, validation=validation), indent=1))
    common.copy_to(docs, [out / "paper002.md", out / "paper002.json", *figures])
    return dict(dir=out, rows=rows, failed=[], page=out / "paper002.md", figures=figures)
