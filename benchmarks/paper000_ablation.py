"""Issue #18: why paper 000's DDPG falls short of PID, as an ablation of one change at a time.

Each configuration is ``paper000-ddpg`` (the released runs' configuration) with one change, trained on one task for
the released runs' budget (20 minutes of one core, seed 0), then its best model evaluated on the released runs'
held-out seeds 400000..400019 with the task's error metric and compared with the stored evaluation of the released
policy and of PID on the same seeds (``experiments/policies/paper000-ddpg-<task>-s0/eval_*_400000_20.json``).

    nice -n 5 .venv/bin/python benchmarks/paper000_ablation.py [--only position-success300 ...]
        [--minutes 20] [--runs results/ablations] [--out benchmarks/paper000_ablation.json]

A configuration whose run directory already used its budget is evaluated again, not retrained; the JSON is
rewritten after each configuration, so an interrupted sweep keeps what it has. The diagnosis these test is in
``benchmarks/paper000_diagnosis.py`` (the posture actor collapses to a saturated corner; the attitude reward's
slope is 0.053 per rad; reaching the position target ends a lucrative episode for a bonus of 10).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "experiments" / "policies"
SEED_START, EPISODES = 400_000, 20
ERRORS = {"eca_a9/posture": "attitude_error", "eca_a9/position": "position_error",
          "eca_a9/trajectory": "path_error"}
# name: (task, --set overrides, what it tests)
CONFIGS = {
    "position-success300": ("eca_a9/position", ("task_kwargs.weights.success=300",),
                            "reaching the target worth 300 (was 10): more than lingering near it earns"),
    "posture-progress": ("eca_a9/posture", ("task_kwargs.weights.progress=1.0",),
                         "a progress term, 10 x the attitude error closed per step, clipped to +-1"),
    "trajectory-fin015": ("eca_a9/trajectory", ("task_kwargs.fin_limit=0.15", "task_kwargs.weights.control=1.0"),
                          "fins limited to 0.15 rad (below the 0.1745 rad stall; PID uses <= 0.22) and a 10x "
                          "control-change weight"),
}


def _stored(task: str, which: str) -> dict:
    name = task.split("/")[1]
    return json.loads((POLICIES / f"paper000-ddpg-{name}-s0" / f"eval_{which}_{SEED_START}_{EPISODES}.json")
                      .read_text())


def _summary(result: dict, task: str) -> dict:
    err, s = ERRORS[task], result["summary"]
    out = {k: (s[k]["mean"] if isinstance(s.get(k), dict) else s.get(k))
           for k in (f"{err}_mean_abs", "success_rate", "failure_rate", "return", "time_to_success_s")}
    out[f"{err}_mean_abs_std"] = s[f"{err}_mean_abs"]["std"]
    return out


def run_config(name: str, minutes: float, runs: Path) -> dict:
    """Train ``name`` (unless its run already used the budget) and evaluate its best model."""
    from auv_mujoco.experiments import common
    from auv_mujoco.train.evaluate import evaluate

    task, overrides, what = CONFIGS[name]
    run_dir = runs / name
    plan = dict(timesteps=400_000, max_minutes=minutes, overrides=overrides,
                command=f"python benchmarks/paper000_ablation.py --only {name} --minutes {minutes:g}")
    wall = common.train_to_budget(task, "ddpg", "paper000-ddpg", run_dir, plan)
    res = evaluate(str(run_dir), episodes=EPISODES, seed_start=SEED_START,
                   json_path=str(runs / f"{name}_eval_{SEED_START}_{EPISODES}.json"))
    return dict(task=task, change=what, overrides=list(overrides), train_minutes=round(wall / 60, 1),
                steps=json.loads((run_dir / "budget.json").read_text())["steps"], task_kwargs=res["task_kwargs"],
                ablation=_summary(res, task), released=_summary(_stored(task, "ddpg"), task),
                pid=_summary(_stored(task, "pid"), task))


def table(data: dict) -> list[str]:
    """The results page's ablation table (markdown lines) from this script's JSON."""
    md = ["| task | change | steps in 20 min | error: this run | released DDPG | PID | success: this run | "
          "released | PID |", "|---|---|---|---|---|---|---|---|---|"]
    for c in data["configs"].values():
        err, unit = ERRORS[c["task"]], "deg" if c["task"].endswith("posture") else "m"
        key = f"{err}_mean_abs"
        cells = [f"`{c['task']}`", c["change"], f"{c['steps']:,}"]
        cells += [f"{c[w][key]:.3g} ± {c[w][key + '_std']:.2g} {unit}" for w in ("ablation", "released", "pid")]
        cells += ["–" if c[w]["success_rate"] is None else f"{c[w]['success_rate']:.0%}"
                  for w in ("ablation", "released", "pid")]
        md.append("| " + " | ".join(cells) + " |")
    return md


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", nargs="+", choices=sorted(CONFIGS), help="these configurations (default: all)")
    p.add_argument("--minutes", type=float, default=20.0, help="training wall-clock budget per configuration")
    p.add_argument("--runs", type=Path, default=ROOT / "results" / "ablations")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "paper000_ablation.json")
    args = p.parse_args(argv)
    out = json.loads(args.out.read_text()) if args.out.is_file() else {}
    out.update(machine=f"{platform.machine()}, {platform.processor() or 'cpu'}", python=platform.python_version(),
               seeds=[SEED_START, SEED_START + EPISODES - 1], configs=out.get("configs", {}))
    for name in args.only or CONFIGS:
        t0 = time.perf_counter()
        out["configs"][name] = dict(run_config(name, args.minutes, args.runs),
                                    wall_s=round(time.perf_counter() - t0, 1))
        args.out.write_text(json.dumps(out, indent=1))
        print(name, json.dumps(out["configs"][name]["ablation"]), flush=True)
    print("\n".join(table(out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
