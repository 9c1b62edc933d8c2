"""Paper 000 reproduction: 6-DOF posture, position and trajectory control of the ECA A9, learned, against PID.

The study (:func:`study`): the paper's algorithm, DDPG (``paper000-ddpg``), on each task as written; then DDPG, TD3,
SAC and PPO (``paper000-<algo>``, the same network and observation normalisation) with the task's corrections
(:data:`CORRECTED`, from :mod:`auv_mujoco.tasks.eca_a9.corrections`). Each run trains to its step budget with no
wall-clock cap, on 8 batched worlds (off-policy: sbx, the SB3 algorithms in JAX), keeping the model that did best on
the validation seeds (500000..); that model and PID are then evaluated on the held-out seeds 400000..400099 and released
with its ``study.json``. Each task's judging quantity (:data:`JUDGED`) decides the bar (:func:`verdicts`). The runs
that beat PID are then trained again from other seeds (:data:`SEEDS_AGAIN`). The paper gives its results as figures
only, so the page sets ours beside PID's; its record (:data:`RECORD`) holds every number it quotes.

The study takes many hours: a re-run keeps every run already released under the same plan (in the results
directory or published in ``experiments/policies``), so it goes on from its committed releases in a later session,
and the page is built from the releases alone.
"""

from __future__ import annotations

import json
import os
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
RECORD = "paper000_table.json"  #: the page's record: its lines, verdicts, runs, plan and releases
STUDY_FILE = "study.json"  #: in each release: the plan it was made under, its steps and training clock
#: The seeds each run that beats PID at seed 0 trains again from: one seed does not settle a verdict within a few
#: per cent (two position runs under one plan and seed reached 62 and 100 of 100 targets).
SEEDS_AGAIN = (1, 2)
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
    seed: int = 0

    @property
    def corrections(self) -> tuple[str, ...]:
        return CORRECTED[self.task] if self.corrected else ()

    @property
    def name(self) -> str:
        """Its run directory: ``<task>-<algo>[-corrected][-s<seed>]`` (seed 0 unmarked)."""
        return f"{self.task.split('/')[1]}-{self.algo}" + ("-corrected" if self.corrected else "") + \
            (f"-s{self.seed}" if self.seed else "")

    @property
    def label(self) -> str:
        return self.algo.upper() + (" + " + ", ".join(self.corrections) if self.corrected else " (paper)")

    def overrides(self, plan: dict) -> tuple[str, ...]:
        """The configuration's overrides: the plan's, the learning library (off-policy: sbx, but for --quick, which
        tests the study and not the library) and the corrections."""
        lib = ("lib=sbx",) if self.algo in OFF_POLICY and not plan.get("quick") else ()
        fixes = (f"task_kwargs.corrections=[{', '.join(self.corrections)}]",) if self.corrected else ()
        return (*plan.get("overrides", ()), *plan.get("algo_overrides", {}).get(self.algo, ()), *lib, *fixes)

    def release_name(self, plan: dict) -> str:
        """``paper000-<algo>-<task>[-corrected]-<budget>-s<seed>``: the budget (``300k``, ``1m``) tells the study's
        releases from the earlier 60-minute ones (``paper000-ddpg-<task>-s0``)."""
        steps = plan["timesteps"][self.algo]
        budget = f"{steps // 1_000_000}m" if steps % 1_000_000 == 0 else \
            f"{steps // 1000}k" if steps % 1000 == 0 else str(steps)
        return (f"paper000-{self.algo}-{self.task.split('/')[1]}{'-corrected' if self.corrected else ''}-{budget}"
                f"-s{self.seed}")


def study(quick: bool = False) -> list[Run]:
    """The runs, in the order they train: the paper's DDPG on each task, then each algorithm corrected (PPO first,
    the fastest per step; DDPG last: with the other three it tells the corrections' part from the algorithms').
    ``quick``: one run per task, each with another algorithm, for the tests."""
    if quick:
        return [Run(TASKS[0], "ddpg", False), Run(TASKS[1], "sac", True), Run(TASKS[2], "ppo", True)]
    return [Run(t, "ddpg", False) for t in TASKS] + [Run(t, a, True) for a in CORRECTED_ORDER for t in TASKS]


def seed_runs(runs: list[Run], lines: list[dict], quick: bool = False) -> list[Run]:
    """The runs of ``runs`` that beat PID (by the table's ``lines``: :func:`table`), again from each of
    :data:`SEEDS_AGAIN`, every run's first other seed before any second; none for ``quick``."""
    if quick:
        return []
    pid = {ln["task"]: ln["judged"] for ln in lines if ln["policy"] == "PID"}
    won = [r for r in runs for ln in lines if (ln["task"], ln["policy"]) == (r.task, r.label)
           and ln["judged"] < pid[r.task]]
    return [Run(r.task, r.algo, r.corrected, s) for s in SEEDS_AGAIN for r in won]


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


def table(runs: list[Run], folders: dict, plan: dict) -> tuple[list[dict], dict]:
    """The page's lines, from the releases (run name -> folder): per task PID (from its first run's release), then
    each run; and each run's training record (its ``study.json`` but the plan)."""
    lines, trained = [], {}
    for task in dict.fromkeys(r.task for r in runs):
        own = [r for r in runs if r.task == task]
        lines.append(_line("PID", None, task, release_evaluation(folders[own[0].name], "pid", plan)))
        for r in own:
            lines.append(_line(r.label, r.algo, task, release_evaluation(folders[r.name], r.algo, plan)))
            trained[r.name] = {k: v for k, v in json.loads((folders[r.name] / STUDY_FILE).read_text()).items()
                               if k != "plan"}
    return lines, trained


def seed_table(again: list[Run], folders: dict, plan: dict) -> list[dict]:
    """Per run trained from other seeds (:func:`seed_runs`), after its seed-0 run's: its line (as :func:`table`'s),
    with ``seed``, ``release`` and its training record."""
    out = []
    for r in again:
        for run in (Run(r.task, r.algo, r.corrected), r):
            if not any(x["release"] == run.release_name(plan) for x in out):
                folder = folders[run.name]
                record = {k: v for k, v in json.loads((folder / STUDY_FILE).read_text()).items() if k != "plan"}
                out.append(dict(_line(run.label, run.algo, run.task, release_evaluation(folder, run.algo, plan)),
                                seed=run.seed, release=run.release_name(plan), trained=record))
    return out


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


def plan_record(run: Run, plan: dict) -> dict:
    """What a release of ``run`` is made under (``study.json``'s ``plan``): a study reuses a release only when its
    own is the same."""
    record = dict(task=run.task, algo=run.algo, config=f"paper000-{run.algo}", corrections=list(run.corrections),
                  timesteps=plan["timesteps"][run.algo], max_minutes=plan.get("max_minutes"),
                  n_envs=plan["n_envs"], overrides=list(run.overrides(plan)), episodes=plan["episodes"],
                  seed_start=SEED_START, eval_task_kwargs=plan.get("eval_task_kwargs"))
    return record if not run.seed else dict(record, seed=run.seed)  # seed 0's releases predate the key


def find_release(run: Run, plan: dict, out: Path) -> Path | None:
    """``run``'s release made under ``plan``: in ``out/policies``, else the published one; None if neither."""
    from auv_mujoco import policies

    for folder in (out / "policies" / run.release_name(plan), policies.folder() / run.release_name(plan)):
        record = folder / STUDY_FILE
        if record.is_file() and json.loads(record.read_text()).get("plan") == plan_record(run, plan):
            return folder
    return None


def release_evaluation(folder: Path, who: str, plan: dict) -> dict:
    """The held-out evaluation of ``who`` (an algorithm, or ``pid``) stored in a study release."""
    return json.loads((folder / f"eval_{who}_{SEED_START}_{plan['episodes']}.json").read_text())


def _pid(task: str, out: Path, plan: dict) -> dict:
    """PID on the held-out seeds, evaluated once per results directory (an interrupted write leaves none)."""
    from auv_mujoco.train.evaluate import evaluate

    path = out / f"{task.split('/')[1]}-pid_eval.json"
    if path.is_file():
        return json.loads(path.read_text())
    res = json.loads(json.dumps(evaluate("pid", task, plan["episodes"], SEED_START,
                                         task_kwargs=plan.get("eval_task_kwargs")), default=float))
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(path)
    return res


def _run(run: Run, out: str, plan: dict) -> str:
    """Train ``run`` to its budget (continuing an unfinished run), evaluate it and PID on the held-out seeds and
    release it in ``out/policies`` with its ``study.json``; a release already made under the same plan is kept
    (:func:`find_release`), so a study spans sessions through its committed releases. Returns the release."""
    from auv_mujoco.train.evaluate import evaluate

    out = Path(out)
    found = find_release(run, plan, out)
    if found is not None:
        return str(found)
    run_dir = out / run.name
    own = dict(plan, timesteps=plan["timesteps"][run.algo], overrides=run.overrides(plan))
    common.train_to_budget(run.task, run.algo, f"paper000-{run.algo}", run_dir, own, seed=run.seed)
    res = evaluate(str(run_dir), run.task, plan["episodes"], SEED_START, json_path=out / f"{run.name}_eval.json",
                   task_kwargs=plan.get("eval_task_kwargs"))
    record = dict(plan=plan_record(run, plan), steps=RunDir(run_dir).steps_done(),
                  training_min=common.training_minutes(run_dir), episodes=common.training_episodes(run_dir))
    return str(_release(run, out, res, _pid(run.task, out, plan), plan, record))


def reproduce(out: Path, quick: bool = False, workers: int | None = None, docs: Path | None = None,
              max_minutes: float | None = None) -> dict:
    """Train, evaluate and release the study's runs not yet released under this plan, ``workers`` at a time
    (default 2), then write ``out/paper000.md`` and its figures from the releases."""
    out, plan = common.start(out, QUICK if quick else FULL, "paper000", quick, max_minutes)
    plan["quick"] = quick
    runs, workers = study(quick), 1 if quick else (workers or 2)
    folders = {k: Path(v) for k, v in common.run_all(
        _run, {r.name: dict(run=r, out=str(out), plan=plan) for r in runs}, workers=workers).items()}
    lines, trained = table(runs, folders, plan)
    again = seed_runs(runs, lines, quick)  # known once the study's own runs are judged
    folders.update({k: Path(v) for k, v in common.run_all(
        _run, {r.name: dict(run=r, out=str(out), plan=plan) for r in again}, workers=workers).items()})
    seeds = seed_table(again, folders, plan)
    figures = [paper000_page.figure(task, {r.label: str(folders[r.name]) for r in runs if r.task == task},
                                    out / f"paper000_{task.split('/')[1]}.png", SEED_START,
                                    plan.get("eval_task_kwargs"), ERRORS[task])
               for task in dict.fromkeys(r.task for r in runs)]
    verdict = verdicts(lines)
    record = out / RECORD
    record.write_text(json.dumps(dict(lines=lines, verdicts=verdict, runs=trained, plan=plan, seeds=seeds,
                                      releases={r.name: folders[r.name].name for r in runs + again}), indent=1))
    (out / "paper000.md").write_text(paper000_page.markdown(lines, runs, trained, verdict, quick, figures, plan,
                                                                 sys.modules[__name__], seeds))
    common.copy_to(docs, [out / "paper000.md", record, *figures])
    return dict(dir=out, lines=lines, failed=[], page=out / "paper000.md", figures=figures)


def _release(run: Run, out: Path, res: dict, pid: dict, plan: dict, record: dict) -> Path:
    err, unit = ERRORS[run.task]
    return release.release(
        out / run.name, out / "policies" / run.release_name(plan), f"{run.label} (paper 000) on `{run.task}`",
        {run.algo.upper(): res, "PID": pid},
        [(f"{err}_mean_abs", f"mean \\|{err}\\| ({unit})"), (f"{err}_max_abs", f"max \\|{err}\\| ({unit})"),
         ("time_to_success_s", "time to success (s)"), ("success_rate", "success rate"),
         ("failure_rate", "failure rate"), ("return", "return")],
        _notes(run, plan), study=record)


def _notes(run: Run, plan: dict) -> str:
    """The release README's closing lines: where the page is, and for a corrected run what its return row means."""
    notes = f"From `{plan['command']}`: see docs/results/paper000.md."
    if run.corrected:
        notes += (f" The return rows are two rewards: {run.algo.upper()}'s is the corrected task's "
                  f"({', '.join(run.corrections)}), PID's the paper's task's (PID is evaluated on the task as the "
                  f"paper sets it); the error, success and failure rows are the same quantities for both.")
    return notes
