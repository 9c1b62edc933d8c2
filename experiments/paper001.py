"""Paper 001 reproduction: the DDPG architecture study on seafloor following (Table 2, Figures 7 and 8).

Runs the sweep ``experiments/sweeps/paper001-architectures.yaml`` (four architectures x seeds, configuration
``paper001-ddpg``, each trial trained until its evaluations meet our criterion or its budget ends, then
evaluated on held-out seeds), evaluates the PID baseline on the same seeds, and writes the results page with
the paper's numbers beside ours. Every figure and number on the page comes from the run directories.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from auv_mujoco.experiments import common, paper001_figures, paper001_mss, paper001_table2, release

SWEEP_FILE = Path(__file__).resolve().parent / "sweeps" / "paper001-architectures.yaml"
# Paper 001, Table 2 (no 256-256 row; altitude MSE 0.001 for every architecture, in the text).
PAPER_TABLE2 = {"64-64": (0.090, 0.043), "400-300": (0.199, 0.029), "100-50-25": (0.021, 0.020)}
PAPER_ALTITUDE_MSE = 0.001
# Why the criterion is ours: the paper's stop rule cannot be met as the paper states it.
CRITERION_NOTE = (
    "**The criterion is ours.** The paper stops training at a 10-episode average reward of 5,950, but with its 1 s "
    "step and 600 s episodes a return is at most 600 x 2 = 1,200 (the two bonuses are the only positive terms), "
    "so that rule cannot be met as written; nor does the paper judge a trained agent by any other rule. We judge "
    "an episode by the fraction of its last 300 s inside both bonus bands (the paper's |dz| <= 0.1 m and "
    "dtheta² <= 0.00524, i.e. 4.1 deg; we use 4 deg) and call it a success from 90 %. Reward scales: our returns "
    "are at the 0.1 s step, at most 6,000 x 2 = 12,000 per episode; the paper's, at 1 s, at most 1,200, against "
    "its threshold of 5,950 (4.96 times its maximum). Without a crash (-10,000 once), a return at 1 s steps is "
    "about a tenth of ours.")
COLUMNS = (("paper001_criterion_fraction", "criterion fraction"), ("success_rate", "success rate"),
           ("stern_planes_mse_to_smooth", "control MSE to smooth fit (deg²)"),
           ("pitch_error_mse", "pitch MSE (deg²)"), ("altitude_error_mse", "altitude MSE (m²)"),
           ("return", "return (0.1 s steps)"))


def _stats(values):
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if not len(v):
        return None
    return dict(mean=float(v.mean()), std=float(v.std()), n=len(v))


def _fmt(st, digits=3):
    if st is None:
        return "–"
    return f"{st['mean']:.{digits}g} ± {st['std']:.2g}" if st["n"] > 1 else f"{st['mean']:.{digits}g}"


def trial_progress(trial_dir: Path) -> dict:
    """``criterion_steps``: steps at the trial's first training evaluation whose every episode met our criterion
    (where ``stop_on_success`` ended it), or None; ``training_min``: its training clock at its last checkpoint,
    over every resume (the held-out evaluation not included), or None without one."""
    from auv_mujoco.train.rundir import RunDir

    evaluations = RunDir(trial_dir).evaluations()
    return dict(criterion_steps=next((e["timesteps"] for e in evaluations if e.get("success_rate") == 1.0), None),
                training_min=common.training_minutes(trial_dir))


def table(rows, pid_summary, progress: dict) -> list[dict]:
    """One line per architecture (mean ± std over seeds of the per-trial means over held-out episodes) + PID;
    ``progress``: trial id -> :func:`trial_progress`."""
    out = []
    for arch in sorted({r["setting"]["arch"] for r in rows}, key=lambda a: [int(x) for x in a.split("-")]):
        mine = [r for r in rows if r["setting"]["arch"] == arch and r["status"] == "ok"]
        at = [progress[r["trial_id"]]["criterion_steps"] for r in mine]
        at = [n for n in at if n is not None]
        line = dict(policy=f"DDPG {arch}", arch=arch, seeds=len(mine), at_criterion=len(at),
                    criterion_steps_median=float(np.median(at)) if at else None,
                    steps=_stats([r["timesteps"] for r in mine]),
                    training_min=_stats([progress[r["trial_id"]]["training_min"] for r in mine]))
        for key, _ in COLUMNS:
            line[key] = _stats([r["metrics"].get(key) for r in mine])
        out.append(line)
    pid = dict(policy="PID (altitude/pitch cascade)", arch=None, seeds=None, at_criterion=None,
               criterion_steps_median=None, steps=None, training_min=None)
    for key, _ in COLUMNS:
        v = pid_summary.get(key)
        pid[key] = None if v is None else (dict(mean=float(v["mean"]), std=float(v["std"]), n=1)
                                           if isinstance(v, dict) else dict(mean=float(v), std=0.0, n=1))
    return out + [pid]


def best_architecture(lines) -> str | None:
    """Our rule for the study's best architecture: the most seeds at the criterion, then the fewest median steps
    to it (None when no seed reached it)."""
    ranked = [ln for ln in lines if ln["arch"] is not None and ln["at_criterion"]]
    return min(ranked, key=lambda ln: (-ln["at_criterion"], ln["criterion_steps_median"]))["arch"] if ranked else None


def _trial_rows(rows, released: dict, progress: dict, budget: int) -> list[str]:
    head = (["trial", "steps to the criterion", "steps", "training (min)"] + [name for _, name in COLUMNS]
            + ["released as"])
    md = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in sorted(rows, key=lambda r: ([int(x) for x in r["setting"]["arch"].split("-")], r["seed"])):
        m, p = r["metrics"], progress[r["trial_id"]]
        cells = [f"{r['setting']['arch']} seed {r['seed']}",
                 f"not reached in {budget}" if p["criterion_steps"] is None else str(p["criterion_steps"]),
                 str(r["timesteps"]), "–" if p["training_min"] is None else f"{p['training_min']:.1f}"]
        cells += ["–" if m.get(k) is None else f"{m[k]:.3g} ± {m.get(k + '_std', 0):.2g}" for k, _ in COLUMNS]
        cells.append(f"`{release.PUBLISHED}/{released[r['trial_id']].name}`" if r["trial_id"] in released
                     else r["status"])
        md.append("| " + " | ".join(cells) + " |")
    return md


def markdown(lines, report, pid_cmd, wall_s, quick: bool, figures, rows, released, progress, mss=None) -> str:
    """The page; ``mss``: :func:`paper001_mss.run`'s result (its section and training clock), if it ran."""
    sweep = report["sweep"]
    spec, t0 = sweep.spec, sweep.trials[0].spec
    ev = spec["evaluation"]
    head = (["policy", "seeds", "at the criterion", "steps to it (median)"] + [name for _, name in COLUMNS]
            + ["steps", "training (min)"])
    md = ["# Paper 001 reproduced: DDPG architectures for seafloor following" + (" (--quick)" if quick else ""), "",
          f"Task `{spec['task']}` (NPS AUV, 600 s episodes), DDPG with configuration "
          f"`{spec['config']}` (paper 001, Table 1), architectures {', '.join(spec['grid']['arch'])}, seeds "
          f"{', '.join(map(str, spec['seeds']))}. Each trial trains until every evaluation episode meets our "
          "criterion (|dz| <= 0.1 m and pitch within 4 deg of the surface, the paper's bonus bands, for >= 90 % of "
          "the last 300 s; the window and the 90 % are ours, see below) "
          f"or its budget ends ({t0['timesteps']} steps, "
          + (f"{t0['max_minutes']} minutes" if t0.get("max_minutes") else "no wall-clock cap")
          + "), then its best model is evaluated on held-out seeds "
          f"{ev['seed_start']}..{ev['seed_start'] + ev['episodes'] - 1}. Mean ± std over seeds of the per-trial "
          "means over those episodes.", "", CRITERION_NOTE, "",
          "## Table 2 (ours)", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ln in lines:
        cells = [ln["policy"], "" if ln["seeds"] is None else str(ln["seeds"]),
                 "" if ln["seeds"] is None else f"{ln['at_criterion']} of {ln['seeds']}",
                 "–" if ln["criterion_steps_median"] is None else f"{ln['criterion_steps_median']:.0f}"]
        cells += [_fmt(ln[key]) for key, _ in COLUMNS]
        cells += [_fmt(ln["steps"], 4), _fmt(ln["training_min"], 3)]
        md.append("| " + " | ".join(cells) + " |")
    best = best_architecture(lines)
    md += ["", "Best architecture by our rule (the most seeds at the criterion, then the fewest median steps to it): "
           + (f"**{best}**." if best else "none (no seed reached the criterion)."),
           "", "## Per trial", "", "Steps to the criterion: the first training evaluation (on validation seeds) in "
           "which every episode met it, where training stopped. The other columns: mean ± std over the held-out "
           "episodes of the trial's best model; each released policy's README has the `auv-mujoco evaluate` "
           "command that reproduces its line. Training (min): the trial's training clock over every resume.",
           ""] + _trial_rows(rows, released, progress, t0["timesteps"]) + ["", *(mss or {}).get("section", [])]
    md += ["", "## Paper 001, Table 2", "", "| architecture | control MSE | pitch MSE | altitude MSE |",
           "|---|---|---|---|"]
    md += [f"| {a} | {c} | {p} | {PAPER_ALTITUDE_MSE} |" for a, (c, p) in PAPER_TABLE2.items()]
    md += ["", "The paper's control MSE compares the stern-plane signal with one fixed sinusoid it fitted; ours fits "
           "`a + b sin(2 pi f t + phi)` to each episode's signal (deg) and reports the mean squared residual. Its "
           "pitch MSE is taken against the smooth signal's response, ours against the seafloor's slope (deg²). "
           "Units are not stated in the paper.", "", "## Figures", ""]
    md += [f"![{p.stem}]({p.name})" for p in figures]
    hours = (sum(p["training_min"] or 0 for p in progress.values()) + (mss or {}).get("training_min", 0)) / 60
    md += common.how_made(
        "auv-mujoco reproduce paper001" + (" --quick" if quick else ""),
        f"It ran the sweeps `{SWEEP_FILE.name}` (trials: `{report['dir']}`) and `{paper001_mss.SWEEP_FILE.name}` ("
        f"{hours:.1f} hours of training clock in all, on a machine of {len(os.sched_getaffinity(0))} CPUs), then "
        f"`{pid_cmd}`, "
        f"the figures and the releases ({wall_s / 60:.1f} min for this last invocation of the command).")
    return "\n".join(md)


def write_trials_record(path: Path, rows: list, progress: dict, budget: int, mss: dict) -> None:
    """The record of the per-trial table and the MSS section (every number of theirs; the releases hold the
    episodes): the study's trial results, progress and budget, and :func:`paper001_mss.run`'s record."""
    path.write_text(json.dumps(dict(study=dict(rows=rows, progress=progress, budget=budget), mss=mss), indent=1,
                               default=float))


def reproduce(out: Path, quick: bool = False, workers: int | None = None, docs: Path | None = None) -> dict:
    """Run the study into ``out`` (re-running continues it) and write ``out/paper001.md`` with its figures;
    ``docs``: also copy the page and figures there (``docs/results``)."""
    import matplotlib

    matplotlib.use("Agg")
    from auv_mujoco.train.evaluate import evaluate
    from auv_mujoco.train.sweep import run_sweep

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    report = run_sweep(SWEEP_FILE, out=out / "sweep", quick=quick, workers=workers, quiet=False)
    sweep = report["sweep"]
    ev = sweep.spec["evaluation"]
    pid = evaluate("pid", sweep.spec["task"], ev["episodes"], ev["seed_start"], json_path=str(out / "pid.json"),
                   task_kwargs=ev.get("task_kwargs"))
    pid_cmd = (f"auv-mujoco evaluate --policy pid --task {sweep.spec['task']} --episodes {ev['episodes']} "
               f"--seed-start {ev['seed_start']}")
    rows = [json.loads((out / "sweep" / "trials" / t.trial_id / "result.json").read_text()) for t in sweep.trials]
    progress = {t.trial_id: trial_progress(out / "sweep" / "trials" / t.trial_id) for t in sweep.trials}
    lines = table(rows, pid["summary"], progress)
    figures = [out / "paper001_figure7.png", out / "paper001_figure8.png"]
    paper001_figures.figure7(paper001_figures.reward_curves(out / "sweep", rows), figures[0])
    paper001_figures.figure8(paper001_figures.episodes(out / "sweep", rows, sweep.spec["task"], ev["seed_start"],
                                                       ev.get("task_kwargs")), figures[1])
    released = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        trial = out / "sweep" / "trials" / r["trial_id"]
        arch = r["setting"]["arch"]
        released[r["trial_id"]] = release.release(
            trial, out / "policies" / f"paper001-ddpg-{arch}-s{r['seed']}",
            f"DDPG (paper 001, Table 1) {arch}, seed {r['seed']}, on seafloor following",
            {f"DDPG {arch}": json.loads((trial / "eval.json").read_text()), "PID": pid},
            list(COLUMNS),
            f"Trial `{r['trial_id']}` of `auv-mujoco reproduce paper001` (sweep `{SWEEP_FILE.name}`): see "
            "docs/results/paper001.md.")
    table2 = paper001_table2.measure_releases(out / "paper001_table2.json", releases=list(released.values()),
                                              workers=min(workers or 1, len(released) + 1), task=sweep.spec["task"],
                                              seed_start=ev["seed_start"], episodes=ev["episodes"],
                                              task_kwargs=ev.get("task_kwargs"))
    mss = paper001_mss.run(out, quick, workers, best_architecture(lines), trial_progress)
    page = markdown(lines, dict(report, sweep=sweep), pid_cmd, time.time() - t0, quick, figures, rows, released,
                    progress, mss)
    (out / "paper001.md").write_text(page)
    paper001_table2.update_page(out / "paper001.md", table2, PAPER_TABLE2, PAPER_ALTITUDE_MSE)
    (out / "table2.json").write_text(json.dumps(lines, indent=1))
    write_trials_record(out / "paper001_trials.json", rows, progress, sweep.trials[0].spec["timesteps"], mss["record"])
    common.copy_to(docs, [out / "paper001.md", out / "paper001_table2.json", out / "paper001_trials.json", *figures])
    return dict(dir=out, lines=lines, failed=report["failed"] + mss["failed"], page=out / "paper001.md",
                figures=figures, released={**released, **mss["released"]})


def remeasure(out: Path, workers: int | None = None, docs: Path | None = None) -> dict:
    """Table 2 measured again on the published releases (no training): ``out/paper001_table2.json`` and, with
    ``docs``, that file and the Table 2 section of ``docs/paper001.md`` rewritten in place."""
    page = None if docs is None else Path(docs) / "paper001.md"
    if page is not None and not page.is_file():  # before the measurement, not after it
        raise ValueError(f"--docs {docs}: no paper001.md there to update")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = paper001_table2.measure_releases(out / "paper001_table2.json", workers=workers or 1)
    if page is not None:
        common.copy_to(docs, [out / "paper001_table2.json"])
        paper001_table2.update_page(page, data, PAPER_TABLE2, PAPER_ALTITUDE_MSE)
    return dict(dir=out, data=data, failed=[], page=out / "paper001_table2.json", figures=[])
