"""The released paper-002 policies and PID under the sonar's echo model (issue #30): 100 held-out courses at each
preset of :data:`auv_mujoco.sensors.echo.PRESETS`.

    python benchmarks/sonar_robustness.py [--run] [--markdown]

The courses are the releases' own held-out set (seeds 300000..300099, ``obstacle_course/paper``); ``ideal`` is the
sensor they were trained and released with, whose evaluations the releases already hold. ``--run`` evaluates what is
missing (``auv-mujoco evaluate ... --task-kwarg sonar=<preset>``) into the release folders as
``eval_<ppo|ppo_final|pid>_<preset>_300000_100.json``; the table is made from those files alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

POLICIES = ROOT / "experiments" / "policies"
TASK, EPISODES, SEED_START = "obstacle_course/paper", 100, 300000
EPISODE_S = 400.0  # the task's time limit (tasks/obstacle_course/terms.py)
PRESETS = ("ideal", "typical", "harsh")
#: row label -> (release folder the files live in, evaluated policy: that folder or a baseline, file label)
WHO = {"paper002-ppo-s0 (PPO, selected on validation)": ("paper002-ppo-s0", "paper002-ppo-s0", "ppo"),
       "paper002-ppo-s0-final (PPO, final model)": ("paper002-ppo-s0-final", "paper002-ppo-s0-final", "ppo_final"),
       "pid (line of sight + sonar avoidance)": ("paper002-ppo-s0", "pid", "pid")}


def path(who: str, preset: str) -> Path:
    folder, _, label = WHO[who]
    if preset == "ideal":  # the release's own main evaluations (the final model's are named after its label too)
        label = "ppo" if label == "ppo_final" else label
        return POLICIES / folder / f"eval_{label}_{SEED_START}_{EPISODES}.json"
    return POLICIES / folder / f"eval_{label}_{preset}_{SEED_START}_{EPISODES}.json"


def counts(result: dict) -> dict:
    """Successes, collisions, time-outs (the episode ran to the task's 400 s) and the other ends (the return below the
    task's ``min_reward`` of -500, or too far from the target) of a stored evaluation."""
    eps = result["per_episode"]
    success = sum(bool(e["success"]) for e in eps)
    collision = sum(bool(e["collision"]) for e in eps)
    limit = (result.get("task_kwargs") or {}).get("time_limit", EPISODE_S)
    timeout = sum(not e["success"] and not e["collision"] and e["duration_s"] >= limit - 1e-6 for e in eps)
    return dict(episodes=len(eps), success=success, collision=collision, timeout=timeout,
                other=len(eps) - success - collision - timeout)


def table(results: dict) -> list[str]:
    """Markdown rows: each policy at each preset (``results``: ``{(who, preset): stored evaluation}``)."""
    rows = ["| policy | sonar | success | collisions | time-outs | return below -500 | return (mean ± std) |",
            "|---|---|---|---|---|---|---|"]
    for who in WHO:
        for preset in PRESETS:
            r = results[who, preset]
            c, ret = counts(r), r["summary"]["return"]
            rows.append(f"| {who} | {preset} | {c['success']} / {c['episodes']} | {c['collision']} | {c['timeout']} | "
                        f"{c['other']} | {ret['mean']:.0f} ± {ret['std']:.0f} |")
    return rows


def stored() -> dict:
    return {(who, p): json.loads(path(who, p).read_text()) for who in WHO for p in PRESETS}


def run_missing() -> None:
    from auv_mujoco.train.evaluate import evaluate

    for who, (folder, policy, _) in WHO.items():
        for preset in PRESETS[1:]:
            out = path(who, preset)
            if out.exists():
                continue
            source = policy if policy == "pid" else str(POLICIES / folder)
            evaluate(source, TASK, EPISODES, SEED_START, str(out), None, task_kwargs={"sonar": preset})
            print(f"wrote {out.relative_to(ROOT)}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", action="store_true", help="evaluate what the release folders lack first")
    p.add_argument("--markdown", action="store_true", help="print the table only")
    args = p.parse_args(argv)
    if args.run:
        run_missing()
    print("\n".join(table(stored())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
