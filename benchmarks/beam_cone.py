"""Issue #18: does paper 002's PPO policy depend on the beam cone? Success and collisions with one ray per beam (as
released and trained) and with a 7-ray cone (axis + 6 on a ring at 5 deg, the paper's 10 deg opening), plus the
cost of a sonar reading per control step.

    nice -n 10 .venv/bin/python benchmarks/beam_cone.py [--policies paper002-ppo-s0-final] [--suites test heldout]
        [--cones 1 7] [--workers 2] [--out benchmarks/beam_cone.json]

Courses: ``test`` = seeds 200000..200019 (the paper's 20 test environments, as the released policies' README),
``heldout`` = 300000..300099 (the released ``eval_ppo_300000_100.json``). The policy saw single rays in training, so
the cone changes its inputs (a sphere between beams now fills the cells it overlaps). The JSON is rewritten after
every finished evaluation, so an interrupted run keeps what it has.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np

from auv_mujoco.sensors import compute_sensors

ROOT = Path(__file__).resolve().parents[1]
SUITES = {"test": (200_000, 20), "heldout": (300_000, 100)}


def _sonar(cone_rays: int):
    """The released sonar (paper 002 defaults) with ``cone_rays`` rays per beam."""
    from auv_mujoco.sensors import Multibeam

    return Multibeam(cone_rays=cone_rays)


def _evaluate_chunk(policy: str, cone_rays: int, seed_start: int, episodes: int) -> list[dict]:
    from auv_mujoco.train.evaluate import evaluate

    out = evaluate(str(ROOT / "experiments" / "policies" / policy), episodes=episodes, seed_start=seed_start,
                   task_kwargs={"sonar": _sonar(cone_rays)})
    keep = ("seed", "success", "collision", "return", "length")
    return [{k: e[k] for k in keep} for e in out["per_episode"]]


def evaluate_suite(pool, policy: str, cone_rays: int, suite: str, workers: int) -> dict:
    """Success and collision counts of ``policy`` on ``suite`` with ``cone_rays`` rays per beam."""
    start, n = SUITES[suite]
    bounds = [int(b) for b in np.linspace(0, n, workers + 1)]  # evaluate() takes Python ints only
    t0 = time.perf_counter()
    jobs = [pool.submit(_evaluate_chunk, policy, cone_rays, start + a, b - a) for a, b in zip(bounds, bounds[1:])
            if b > a]
    episodes = [e for j in jobs for e in j.result()]
    return dict(policy=policy, cone_rays=cone_rays, suite=suite, seed_start=start, episodes=len(episodes),
                successes=sum(e["success"] for e in episodes), collisions=sum(e["collision"] for e in episodes),
                success_rate=float(np.mean([e["success"] for e in episodes])),
                failed_seeds=[e["seed"] for e in episodes if not e["success"]],
                mean_length=float(np.mean([e["length"] for e in episodes])),
                wall_s=round(time.perf_counter() - t0, 1), per_episode=episodes)


def read_cost(cone_rays: int, steps: int = 300, seed: int = 200_000, repeat: int = 5) -> dict:
    """Sonar reading per control step on the obstacle course, along a policy-free cruise (24 N, fins at 0) through
    the course of ``seed``: the rangefinders (``compute_sensors(stage="pos")`` less its ``mj_fwdPosition``) plus
    :meth:`MultibeamReader.ranges`, in us, the fastest of ``repeat`` at each step (the least disturbed by other
    processes), summarised over the steps; and a whole ``env.step`` (ms, median)."""
    from auv_mujoco import tasks

    env = tasks.load("obstacle_course", "paper", task_kwargs={"sonar": _sonar(cone_rays), "random": seed})
    env.reset()
    ph = env.physics
    m, d = ph.model.ptr, ph.data.ptr
    action = np.array([24.0, 0.0, 0.0])
    read_us, step_ms, hits = [], [], []

    def timed(fn):
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0

    for _ in range(steps):
        step_ms.append(timed(lambda: env.step(action)) * 1e3)
        fwd = min(timed(lambda: mujoco.mj_fwdPosition(m, d)) for _ in range(repeat))
        scan = min(timed(lambda: (compute_sensors(m, d, "pos"), ph.sonar.ranges(d))) for _ in range(repeat))
        read_us.append((scan - fwd) * 1e6)
        hits.append(int((ph.sonar.echo_ranges(d) < ph.sonar.max_range).sum()))
    r = np.array(read_us)
    return dict(cone_rays=cone_rays, rays=int(ph.sonar.ray_adr.size), steps=steps,
                sonar_read_us=dict(median=float(np.median(r)), mean=float(r.mean()), p90=float(np.percentile(r, 90)),
                                   max=float(r.max())),
                env_step_ms_median=float(np.median(step_ms)), beams_with_echo_mean=float(np.mean(hits)),
                steps_with_echo=int(np.count_nonzero(hits)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policies", nargs="+", default=["paper002-ppo-s0-final"])
    ap.add_argument("--suites", nargs="+", default=["test", "heldout"], choices=list(SUITES))
    ap.add_argument("--cones", nargs="+", type=int, default=[1, 7])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "beam_cone.json"))
    ap.add_argument("--skip-cost", action="store_true")
    ap.add_argument("--cost-only", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    result = json.loads(out.read_text()) if out.exists() else {}
    result.update(machine=f"{platform.machine()}, {platform.processor() or 'cpu'}", mujoco=mujoco.__version__,
                  note="the policies were trained with one ray per beam: the cone changes their inputs")
    if not args.skip_cost:
        result["cost"] = [read_cost(k) for k in args.cones]
        out.write_text(json.dumps(result, indent=1))
        print(json.dumps(result["cost"], indent=1), flush=True)
    if args.cost_only:
        return 0
    runs = {(r["policy"], r["cone_rays"], r["suite"]): r for r in result.get("runs", [])}
    with ProcessPoolExecutor(args.workers) as pool:
        for policy in args.policies:
            for suite in args.suites:
                for k in args.cones:
                    r = evaluate_suite(pool, policy, k, suite, args.workers)
                    runs[(policy, k, suite)] = r
                    result["runs"] = list(runs.values())
                    out.write_text(json.dumps(result, indent=1))
                    print(f"{policy} {suite} cone_rays={k}: {r['successes']}/{r['episodes']} success, "
                          f"{r['collisions']} collisions, failed {r['failed_seeds']} ({r['wall_s']} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
