"""Environment steps per second under a random policy, for every task, in one process.

    python benchmarks/bench_envs.py [--steps N] [--repeats R] [--json FILE]

One environment per task; uniform random actions from a seeded generator; episodes reset as they end.
Median over repeats with the spread. The real-time factor is simulated seconds per wall-clock second.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from auv_mujoco import tasks


def bench(domain: str, task: str, steps: int, repeats: int, task_kwargs: dict | None = None) -> dict:
    env = tasks.load(domain, task, {"random": 0, **(task_kwargs or {})})
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    rates = []
    env.reset()
    for _ in range(repeats):
        actions = rng.uniform(spec.minimum, spec.maximum, size=(steps,) + spec.shape)
        t0 = time.perf_counter()
        for a in actions:
            if env.step(a).last():
                env.reset()
        rates.append(steps / (time.perf_counter() - t0))
    row = dict(domain=domain, task=task, control_timestep_s=env.control_timestep(),
               steps_per_s=statistics.median(rates), min=min(rates), max=max(rates))
    row["realtime_factor"] = row["steps_per_s"] * row["control_timestep_s"]
    env.physics.free()
    return row


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    rows = [bench(d, t, args.steps, args.repeats) for d, t in tasks.ALL_TASKS]
    print(f"{'domain':20s} {'task':12s} {'ctrl dt':>7s} {'steps/s':>9s} {'[min, max]':>18s} {'RT factor':>10s}")
    for r in rows:
        print(f"{r['domain']:20s} {r['task']:12s} {r['control_timestep_s']:7.2f} {r['steps_per_s']:9.0f} "
              f"[{r['min']:7.0f}, {r['max']:7.0f}] {r['realtime_factor']:10.0f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
