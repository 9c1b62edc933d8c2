"""Paper 000 reproduction: 6-DOF posture, position and trajectory control of the ECA A9, learned, against PID.

The study (:func:`study`): the paper's algorithm, DDPG (``paper000-ddpg``), on each task as written; then DDPG, TD3,
SAC and PPO (``paper000-<algo>``, the same network and observation normalisation) with the task's corrections
(:data:`CORRECTED`, from :mod:`auv_mujoco.tasks.eca_a9.corrections`). Each run trains to its step budget with no
wall-clock cap, on 8 batched worlds (off-policy: sbx, the SB3 algorithms in JAX), keeping the model that did best on
the validation seeds (500000..); that model and PID are then evaluated on the held-out seeds 400000..400099. Each
task's judging quantity (:data:`JUDGED`) decides the bar (:func:`verdicts`). The paper gives its results as figures
only, so the page sets ours beside PID's.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

from auv_mujoco.experiments import common, paper000_page, release
from auv_mujoco.tasks.eca_a9.task import POSITION_S
from auv_mujoco.train.rundir import RunDir

TASKS = ("eca_a9/posture", "eca_a9/position", "eca_a9/trajectory")
ALGOS = ("ddpg", "td3", "sac", "ppo")
OFF_POLICY = ("ddpg", "td3", "sac")
CORRECTED_ORDER = ("ppo", "sac", "td3", "ddpg")
SEED_START = 400_000
#: Per task, the corrections its corrected runs train with (tasks/eca_a9/corrections.py gives each one's reason).
#: The trajectory takes the action-range correction alone: the ablation paired it with ``smooth_control`` and,
#: within 72k steps, both together did worse than neither.
CORRECTED = {"eca_a9/posture": ("progress_reward",), "eca_a9/position": ("arrival_bonus",),
             "eca_a9/trajectory": ("fin_range",)}
#: Per task: the error signal, its unit, and the number the bar compares (lower is better).
ERRORS = {"eca_a9/posture": ("attitude_error", "deg"), "eca_a9/position": ("position_error", "m"),
          "eca_a9/trajectory": ("path_error", "m")}
JUDGED = {"eca_a9/posture": "mean |attitude error| (deg)", "eca_a9/position": "time to the target (s), a miss "
          "counted at the time limit", "eca_a9/trajectory": "mean |path error| (m)"}
WITHIN = 0.10  #: the bar: within 10 % of PID's judged number on every task, and better than PID on 2 of the 3
# A full reproduction: steps per algorithm (on-policy PPO needs more samples), 100 held-out episodes per policy.
FULL = dict(timesteps={"ddpg": 300_000, "td3": 300_000, "sac": 300_000, "ppo": 1_000_000}, max_minutes=None,
            n_envs=8, episodes=100)
QUICK = dict(timesteps={a: 300 for a in ALGOS}, max_minutes=None, n_envs=2, episodes=1,
             eval_task_kwargs={"time_limit": 30},
             overrides=("task_kwargs.time_limit=10", "eval_episodes=1", "eval_freq=150"),
             algo_overrides={"ppo": ("n_steps=64",), **{a: ("learning_starts=50",) for a in OFF_POLICY}})


@dataclass(frozen=True)
class Run:
    """One training run of the study: an algorithm on a task, with or without that task's corrections."""

    task: str
    algo: str
    corrected: bool

    @property
    def corrections(self) -> tuple[str, ...]:
        return CORRECTED[self.task] if self.corrected else ()

    @property
    def name(self) -> str:
        """Its run directory and release: ``<task>-<algo>[-corrected]``."""
        return f"{self.task.split('/')[1]}-{self.algo}" + ("-corrected" if self.corrected else "")

    @property
    def label(self) -> str:
        return self.algo.upper() + (" + " + ", ".join(self.corrections) if self.corrected else " (paper)")

    def overrides(self, plan: dict) -> tuple[str, ...]:
        """The configuration's overrides: the plan's, the learning library (off-policy: sbx, but for --quick, which
        tests the study and not the library) and the corrections."""
        lib = ("lib=sbx",) if self.algo in OFF_POLICY and not plan.get("quick") else ()
        fixes = (f"task_kwargs.corrections=[{', '.join(self.corrections)}]",) if self.corrected else ()
        return (*plan.get("overrides", ()), *plan.get("algo_overrides", {}).get(self.algo, ()), *lib, *fixes)

    def release_name(self) -> str:
        return f"paper000-{self.algo}-{self.task.split('/')[1]}{'-corrected' if self.corrected else ''}-s0"


def study(quick: bool = False) -> list[Run]:
    """The runs, in the order they train: the paper's DDPG on each task, then each algorithm corrected (PPO first,
    the fastest per step; DDPG last: with the other three it tells the corrections' part from the algorithms').
    ``quick``: one run per task, each with another algorithm, for the tests."""
    if quick:
        return [Run(TASKS[0], "ddpg", False), Run(TASKS[1], "sac", True), Run(TASKS[2], "ppo", True)]
    return [Run(t, "ddpg", False) for t in TASKS] + [Run(t, a, True) for a in CORRECTED_ORDER for t in TASKS]


def _train(run: Run, run_dir: str, plan: dict) -> float:
    own = dict(plan, timesteps=plan["timesteps"][run.algo], overrides=run.overrides(plan))
    return common.train_to_budget(run.task, run.algo, f"paper000-{run.algo}", Path(run_dir), own)


def judged(task: str, result: dict) -> list[float]:
    """The bar's number of each held-out episode of ``result`` (an evaluate() result)."""
    if task == "eca_a9/position":
        limit = float((result.get("task_kwargs") or {}).get("time_limit", POSITION_S))
        return [e["time_to_success_s"] if e.get("success") else limit for e in result["per_episode"]]
    key = f"{ERRORS[task][0]}_mean_abs"
    return [e[key] for e in result["per_episode"]]


def verdicts(lines: list[dict]) -> dict:
    """The bar over the table's lines: per task, the best learned policy's ratio to PID and whether it is within
    :data:`WITHIN`; per algorithm (with or without corrections), the tasks on which one of its runs beats PID; and
    whether the bar is met: within it on every task, and one algorithm better than PID on 2 of 3."""
    out, beats = {}, {}
    for task in TASKS:
        rows = [ln for ln in lines if ln["task"] == task]
        if not rows:
            continue
        pid = next(ln["judged"] for ln in rows if ln["policy"] == "PID")
        learned = [ln for ln in rows if ln["policy"] != "PID"]
        best = min(learned, key=lambda ln: ln["judged"])
        out[task] = dict(best=best["policy"], ratio=best["judged"] / pid, within=best["judged"] <= (1 + WITHIN) * pid)
        for ln in learned:
            beats.setdefault(ln["algo"], []).extend([task] if ln["judged"] < pid else [])
    two = sorted(a for a, ts in beats.items() if len(set(ts)) >= 2)
    return dict(tasks=out, beats=beats, beats_two=two, met=bool(out) and all(v["within"] for v in out.values())
                and bool(two))


def _line(run_label: str, algo: str | None, task: str, res: dict) -> dict:
    import numpy as np

    err, _ = ERRORS[task]
    s, values = res["summary"], judged(task, res)
    row = dict(policy=run_label, algo=algo, task=task, episodes=res["episodes"], judged=float(np.mean(values)),
               judged_std=float(np.std(values)))
    for key in (f"{err}_mean_abs", f"{err}_max_abs", "time_to_success_s", "return"):
        v = s.get(key)
        row[key], row[f"{key}_std"] = (None, None) if v is None else (v["mean"], v["std"])
    for key in ("success_rate", "failure_rate"):
        row[key] = s.get(key)
    return row


def reproduce(out: Path, quick: bool = False, workers: int | None = None, docs: Path | None = None,
              max_minutes: float | None = None) -> dict:
    """Train (or continue) the study's runs, ``workers`` at a time (default 2), evaluate them and PID on the
    held-out seeds, release each run and write ``out/paper000.md`` with its figures."""
    out, plan = common.start(out, QUICK if quick else FULL, "paper000", quick, max_minutes)
    plan["quick"] = quick
    runs = study(quick)
    common.run_all(_train, {r.name: dict(run=r, run_dir=str(out / r.name), plan=plan) for r in runs},
                   workers=1 if quick else (workers or 2))
    jobs = {r.name: dict(policy=str(out / r.name), task=r.task, episodes=plan["episodes"], seed_start=SEED_START,
                         json_path=str(out / f"{r.name}_eval.json"), task_kwargs=plan.get("eval_task_kwargs"))
            for r in runs}
    for task in dict.fromkeys(r.task for r in runs):
        jobs[f"pid-{task}"] = dict(policy="pid", task=task, episodes=plan["episodes"], seed_start=SEED_START,
                                   json_path=str(out / f"{task.split('/')[1]}-pid_eval.json"),
                                   task_kwargs=plan.get("eval_task_kwargs"))
    results = common.evaluate_all(jobs, workers=1 if quick else (workers or 2))
    lines, trained = [], {}
    for task in dict.fromkeys(r.task for r in runs):
        lines.append(_line("PID", None, task, results[f"pid-{task}"]))
        for r in (r for r in runs if r.task == task):
            lines.append(_line(r.label, r.algo, task, results[r.name]))
            trained[r.name] = dict(steps=RunDir(out / r.name).steps_done(),
                                   training_min=common.training_minutes(out / r.name),
                                   episodes=common.training_episodes(out / r.name))
            _release(r, out, results[r.name], results[f"pid-{task}"], plan)
    figures = [paper000_page.figure(task, {r.label: str(out / r.name) for r in runs if r.task == task},
                                    out / f"paper000_{task.split('/')[1]}.png", SEED_START,
                                    plan.get("eval_task_kwargs"), ERRORS[task])
               for task in dict.fromkeys(r.task for r in runs)]
    verdict = verdicts(lines)
    (out / "table.json").write_text(json.dumps(dict(lines=lines, verdicts=verdict, runs=trained), indent=1))
    (out / "paper000.md").write_text(paper000_page.markdown(lines, runs, trained, verdict, quick, figures, plan,
                                                                 sys.modules[__name__]))
    common.copy_to(docs, [out / "paper000.md", *figures])
    return dict(dir=out, lines=lines, failed=[], page=out / "paper000.md", figures=figures)


def _release(run: Run, out: Path, res: dict, pid: dict, plan: dict) -> Path:
    err, unit = ERRORS[run.task]
    return release.release(
        out / run.name, out / "policies" / run.release_name(), f"{run.label} (paper 000) on `{run.task}`",
        {run.algo.upper(): res, "PID": pid},
        [(f"{err}_mean_abs", f"mean \\|{err}\\| ({unit})"), (f"{err}_max_abs", f"max \\|{err}\\| ({unit})"),
         ("time_to_success_s", "time to success (s)"), ("success_rate", "success rate"),
         ("failure_rate", "failure rate"), ("return", "return")],
        f"From `{plan['command']}`: see docs/results/paper000.md.")
