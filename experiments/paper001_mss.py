"""Paper 001 on the paper's own plant and step: the best architecture of the study trained on
``seafloor_following/paper_mss`` (MSS npsauv.m's rigid-body form, 1 s control step), by the sweep
``experiments/sweeps/paper001-mss-form.yaml``, with PID on the same held-out seeds; the page's "MSS form" section."""

from __future__ import annotations

import json
from pathlib import Path

from auv_mujoco.experiments import release

SWEEP_FILE = Path(__file__).resolve().parent / "sweeps" / "paper001-mss-form.yaml"
COLUMNS = (("paper001_criterion_fraction", "criterion fraction"), ("success_rate", "success rate"),
           ("altitude_error_mse", "altitude MSE (m²)"), ("pitch_error_mse", "pitch MSE (deg²)"),
           ("stern_planes_mse_to_smooth", "control MSE to smooth fit (deg²)"), ("return", "return (1 s steps)"))


def run(out: Path, quick: bool, workers: int | None, best: str | None, trial_progress) -> dict:
    """Run (or continue) the sweep into ``out/sweep_mss``, evaluate PID on its task and seeds, release its trials
    (``paper001-ddpg-mss-<arch>-s<seed>``); returns the page section, the releases and the training clock (min).
    ``best``: the study's best architecture by its rule, which the sweep file must train (the section says so if it
    does not)."""
    from auv_mujoco.train.evaluate import evaluate
    from auv_mujoco.train.sweep import run_sweep

    report = run_sweep(SWEEP_FILE, out=out / "sweep_mss", quick=quick, workers=workers, quiet=False)
    sweep = report["sweep"]
    spec, ev = sweep.spec, sweep.spec["evaluation"]
    pid = evaluate("pid", spec["task"], ev["episodes"], ev["seed_start"], json_path=str(out / "pid_mss.json"),
                   task_kwargs=ev.get("task_kwargs"))
    rows = [json.loads((out / "sweep_mss" / "trials" / t.trial_id / "result.json").read_text())
            for t in sweep.trials]
    released = {}
    for r in (r for r in rows if r["status"] == "ok"):
        trial, arch = out / "sweep_mss" / "trials" / r["trial_id"], r["setting"]["arch"]
        released[r["trial_id"]] = release.release(
            trial, out / "policies" / f"paper001-ddpg-mss-{arch}-s{r['seed']}",
            f"DDPG (paper 001, Table 1) {arch}, seed {r['seed']}, on seafloor following, MSS form at 1 s",
            {f"DDPG {arch}": json.loads((trial / "eval.json").read_text()), "PID": pid}, list(COLUMNS),
            f"Trial `{r['trial_id']}` of `auv-mujoco reproduce paper001` (sweep `{SWEEP_FILE.name}`): see "
            "docs/results/paper001.md.")
    progress = {r["trial_id"]: trial_progress(out / "sweep_mss" / "trials" / r["trial_id"]) for r in rows}
    return dict(section=section(spec, rows, progress, pid["summary"], released, best), released=released,
                failed=report["failed"], training_min=sum(p["training_min"] or 0 for p in progress.values()),
                record=dict(spec=spec, rows=rows, progress=progress, pid=pid["summary"], best=best))


def section(spec: dict, rows: list[dict], progress: dict, pid: dict, released: dict, best: str | None) -> list[str]:
    """The page's "MSS form" section: per trial, steps to the criterion and the held-out columns, PID beside."""
    archs, ev = spec["grid"]["arch"], spec["evaluation"]
    budget = spec["budget"]["timesteps"]
    md = ["## The MSS form at the paper's 1 s step", "",
          f"Task `{spec['task']}` (the rigid-body form of MSS npsauv.m, at the paper's 1 s control step), "
          f"architecture {', '.join(archs)}, seeds {', '.join(map(str, spec['seeds']))}, with the study's "
          f"configuration `{spec['config']}`, budget ({budget} steps) and held-out seeds "
          f"{ev['seed_start']}..{ev['seed_start'] + ev['episodes'] - 1} (sweep `{SWEEP_FILE.name}`).",
          "", ("The study's best architecture by its rule is "
               + (f"{best}: " + ("the one trained here." if best in archs else
                                 f"**not the one trained here** ({', '.join(archs)}); re-run with the sweep file's "
                                 "grid changed to it.")
                  if best else "none (no seed of the study reached the criterion)."))]
    head = ["trial", "steps to the criterion", "training (min)"] + [name for _, name in COLUMNS] + ["released as"]
    md += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in sorted(rows, key=lambda r: r["seed"]):
        m, p = r["metrics"], progress[r["trial_id"]]
        cells = [f"{r['setting']['arch']} seed {r['seed']}",
                 f"not reached in {budget}" if p["criterion_steps"] is None else str(p["criterion_steps"]),
                 "–" if p["training_min"] is None else f"{p['training_min']:.1f}"]
        cells += ["–" if m.get(k) is None else f"{m[k]:.3g} ± {m.get(k + '_std', 0):.2g}" for k, _ in COLUMNS]
        cells.append(f"`{release.PUBLISHED}/{released[r['trial_id']].name}`" if r["trial_id"] in released
                     else r["status"])
        md.append("| " + " | ".join(cells) + " |")
    cells = ["PID", "–", "–"] + [
        "–" if pid.get(k) is None else (f"{pid[k]['mean']:.3g} ± {pid[k]['std']:.2g}" if isinstance(pid[k], dict)
                                        else f"{pid[k]:.3g}") for k, _ in COLUMNS] + ["–"]
    md.append("| " + " | ".join(cells) + " |")
    reached = sum(progress[r["trial_id"]]["criterion_steps"] is not None for r in rows)
    md += ["", f"{reached} of {len(rows)} seeds reached the criterion on the paper's plant and step. At a 1 s step "
           "the stern-plane power above 0.1 Hz reaches the 0.5 Hz Nyquist frequency, so that column of the "
           "study's 0.1 s rows has no counterpart here."]
    return md
