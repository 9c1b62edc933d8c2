"""The CPU batched env against one env, and against its physics bound, in one run.

    python benchmarks/bench_batch.py [--worlds 64] [--steps N] [--repeats R] [--before PYTHON] [--sweep 8,64]
                                     [--json FILE]

Per task (obstacle_course/paper, seafloor_following/fast, eca_a9/posture), env steps per second of:

- ``one env``: ``tasks.load`` stepped under random actions (``bench_envs.bench``), this code; with ``--before``, the
  same measured by another interpreter (an install of the previous code), in this run;
- ``batched``: :class:`~auv_mujoco.tasks.batch_env.BatchVectorEnv` of ``--worlds`` worlds at 1 and 2 threads, whole
  Gymnasium steps;
- ``physics``: the same batch's C calls alone (the substeps with the sensors off, ``mj_forward`` with them on) at 1
  and 2 threads: the bound a step without Python would reach on this machine.

Repeats are interleaved between the variants, so that a shared, noisy machine slows them alike; medians with their
spread, and ratios of medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import bench_envs
import numpy as np

from auv_mujoco.tasks.batch_env import BatchVectorEnv

TASKS = (("obstacle_course", "paper"), ("seafloor_following", "fast"), ("eca_a9", "posture"))


def _summary(rates) -> dict:
    return dict(median=statistics.median(rates), min=min(rates), max=max(rates))


def _physics_rate(venv, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.physics_only()
    return steps * venv.num_envs / (time.perf_counter() - t0)


def _env_rate(venv, actions) -> float:
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return len(actions) * venv.num_envs / (time.perf_counter() - t0)


class Before:
    """One env of the previous code, measured on request by ``python`` (an install of that code) in a persistent
    process: its repeats then interleave with this code's, so that a burst of load on a shared machine slows both."""

    CODE = ("import json, sys; sys.path.insert(0, sys.argv[1]); import bench_envs\n"
            "for line in sys.stdin:\n"
            "    d, t, n = line.split()\n"
            "    print(json.dumps(bench_envs.bench(d, t, int(n), 1)['steps_per_s']), flush=True)\n")

    def __init__(self, python: str):
        self.proc = subprocess.Popen([python, "-W", "ignore", "-c", self.CODE, str(Path(__file__).parent)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd="/")

    def rate(self, domain: str, task: str, steps: int) -> float:
        self.proc.stdin.write(f"{domain} {task} {steps}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the previous code's interpreter ended (exit {self.proc.wait()})")
        return float(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def _interleaved(domain: str, task: str, worlds: int, steps: int, repeats: int, physics: bool, one: bool,
                 before: Before | None = None) -> dict:
    """Rates (lists over repeats) of the batched env at 1 and 2 threads, ``env_<threads>``; with ``physics``, its C
    calls alone, ``physics_<threads>``; with ``one``, one env, ``one``; with ``before``, one env of the previous code,
    ``one_before``. Repeats are interleaved between them."""
    venvs = {t: BatchVectorEnv(worlds, domain, task, {"random": 0}, nthread=t) for t in (1, 2)}
    rates: dict = {}
    rng = np.random.default_rng(0)
    try:
        for v in venvs.values():
            v.reset(seed=0)
        for _ in range(repeats):
            actions = rng.uniform(-1, 1, size=(steps, *venvs[1].action_space.shape))
            for t, v in venvs.items():
                rates.setdefault(f"env_{t}", []).append(_env_rate(v, actions))
                if physics:
                    rates.setdefault(f"physics_{t}", []).append(_physics_rate(v, steps))
            if one:
                rates.setdefault("one", []).append(bench_envs.bench(domain, task, steps * 2, 1)["steps_per_s"])
            if before is not None:
                rates.setdefault("one_before", []).append(before.rate(domain, task, steps * 2))
    finally:
        for v in venvs.values():
            v.close()
    return rates


def bench(worlds: int, steps: int, repeats: int, before_python: str | None = None) -> list:
    rows = []
    before = Before(before_python) if before_python else None
    try:
        for domain, task in TASKS:
            rates = _interleaved(domain, task, worlds, steps, repeats, physics=True, one=True, before=before)
            row = {"task": f"{domain}/{task}", "worlds": worlds, **{k: _summary(r) for k, r in rates.items()}}
            row["threads_2_over_1"] = row["env_2"]["median"] / row["env_1"]["median"]
            row["of_one_env"] = row["env_2"]["median"] / row["one"]["median"]
            row["of_physics_bound"] = row["env_2"]["median"] / row["physics_2"]["median"]
            if before is not None:
                row["of_one_env_before"] = row["env_2"]["median"] / row["one_before"]["median"]
            rows.append(row)
    finally:
        if before is not None:
            before.close()
    return rows


def sweep(domain: str, task: str, worlds, steps: int, repeats: int) -> dict:
    """Env steps/s of the batched env at 1 and 2 threads against its number of worlds (how many threads to run)."""
    out = {}
    for n in worlds:
        rates = _interleaved(domain, task, n, steps, repeats, physics=False, one=False)
        out[n] = {f"threads_{t}": _summary(rates[f"env_{t}"]) for t in (1, 2)}
        out[n]["threads_2_over_1"] = out[n]["threads_2"]["median"] / out[n]["threads_1"]["median"]
    return out


def print_rows(rows) -> None:
    print(f"{'task':26s} {'one env':>9s} {'before':>9s} {'1 thread':>9s} {'2 threads':>9s} {'x2/1':>6s} "
          f"{'bound 2t':>9s} {'of bound':>8s} {'x one':>6s} {'x before':>8s}")
    for r in rows:
        print(f"{r['task']:26s} {r['one']['median']:9.0f} {r.get('one_before', {}).get('median', float('nan')):9.0f} "
              f"{r['env_1']['median']:9.0f} {r['env_2']['median']:9.0f} {r['threads_2_over_1']:6.2f} "
              f"{r['physics_2']['median']:9.0f} {r['of_physics_bound']:8.2f} {r['of_one_env']:6.2f} "
              f"{r.get('of_one_env_before', float('nan')):8.2f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--before", metavar="PYTHON", help="an interpreter with the previous code installed")
    p.add_argument("--sweep", metavar="N,N,...", help="also these numbers of worlds, 1 and 2 threads")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    out = {"rows": bench(args.worlds, args.steps, args.repeats, args.before)}
    print_rows(out["rows"])
    if args.sweep:
        out["sweep"] = {}
        for domain, task in TASKS[:2]:
            rows = sweep(domain, task, [int(n) for n in args.sweep.split(",")], args.steps, args.repeats)
            out["sweep"][f"{domain}/{task}"] = rows
            for n, r in rows.items():
                print(f"{domain}/{task}, {n:5d} worlds: 1 thread {r['threads_1']['median']:8.0f}, 2 threads "
                      f"{r['threads_2']['median']:8.0f}, x{r['threads_2_over_1']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
