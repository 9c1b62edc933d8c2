"""MuJoCo Warp backend: env steps per second against the number of worlds, on Warp's CPU device or a GPU.

    python benchmarks/bench_warp.py [--device cpu|cuda:0] [--worlds 1,16,256,4096,65536] [--seconds 20]
                                    [--json FILE]

1. ``seafloor_following/fast`` (NPS AUV, 5 physics steps of 20 ms per 0.1 s control step): whole steps of
   :class:`~auv_mujoco.tasks.warp_env.WarpVectorEnv` (the captured graph, then the batched torch task terms and the
   autoreset), with uniform random actions. ``seafloor_following/paper`` (50 physics steps per 1 s step) likewise.
2. ``obstacle_course/paper`` (ECA A9, 10 physics steps of 10 ms per 0.1 s control step, the 225-beam sonar cast
   once per control step by MuJoCo Warp against the 10 spheres of each world): whole env steps, the episodes' host
   refills (every 16 steps) included; ``setup_s`` is the construction and first draw of every world's episodes.

Each point is timed over at least ``--seconds / len(worlds)`` and 3 steps after a warm-up step (graph capture and
kernel compilation excluded), and also reported as physics steps per second; ``graph_only`` times the captured
physics graph alone, so the rest of a step (the torch task terms, autoreset, refills) is what separates the two.
On the CPU device Warp runs one thread. Last, the same tasks' CPU envs (C MuJoCo and the compiled plugin, one
world) on this core, for the ratio.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
import record  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
WORLDS = (1, 16, 256, 4096, 65536)


def _timed(step, budget_s: float, min_steps: int = 3) -> tuple[float, int]:
    step()  # warm-up
    n, t0 = 0, time.perf_counter()
    while n < min_steps or time.perf_counter() - t0 < budget_s:
        step()
        n += 1
    return (time.perf_counter() - t0) / n, n


def _graph_only(env, budget_s: float) -> float:
    """Env steps/s of the captured physics graph alone (the physics steps and the sensor forward)."""
    import warp as wp

    def step():
        wp.capture_launch(env._graph)
        wp.synchronize_device(env.hydro.device)

    return env.num_envs / _timed(step, budget_s)[0]


def _env_row(env, budget_s: float, **extra) -> dict:
    """Whole env steps of ``env`` under uniform random actions, then its graph alone."""
    gen = torch.Generator(device=env.device).manual_seed(0)
    shape = (env.num_envs, env.single_action_space.shape[0])

    def step():
        env.step(torch.rand(shape, generator=gen, device=env.device) * 2 - 1)
        if env.device.type == "cuda":
            torch.cuda.synchronize(env.device)

    dt, n = _timed(step, budget_s / 2)
    return dict(task=f"{env.domain}/{env.task_name}", worlds=env.num_envs, env_steps_per_s=env.num_envs / dt,
                physics_steps_per_s=env.num_envs * env._n_sub / dt, timed_steps=n,
                graph_only_env_steps_per_s=_graph_only(env, budget_s / 2), **extra)


def seafloor(task: str, nworld: int, device: str, budget_s: float) -> dict:
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    env = WarpVectorEnv(nworld, "seafloor_following", task, device=device)
    env.reset(seed=0)
    return _env_row(env, budget_s)


def obstacle_course(nworld: int, device: str, budget_s: float) -> dict:
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    t0 = time.perf_counter()
    env = WarpVectorEnv(nworld, "obstacle_course", "paper", device=device)
    env.reset(seed=0)
    setup = time.perf_counter() - t0  # mostly the host drawing every world's first episodes
    row = _env_row(env, budget_s, beams=int(env.task.ray_adr.numel()), setup_s=setup)
    row["starved"] = int(env.task.starved.sum())
    return row


def c_engine(domain: str, task: str, budget_s: float) -> dict:
    """The same task's CPU env (C MuJoCo with the compiled plugin, one world, this process's core), for the ratio."""
    from auv_mujoco.tasks.gym_env import AUVEnv

    env = AUVEnv(domain, task)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step():
        out = env.step(rng.uniform(-1, 1, env.action_space.shape))
        if out[2] or out[3]:
            env.reset()

    dt, n = _timed(step, budget_s)
    env.close()
    return dict(task=f"{domain}/{task} (C engine, one env)", worlds=1, env_steps_per_s=1 / dt, timed_steps=n)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--worlds", default=",".join(map(str, WORLDS)))
    parser.add_argument("--seconds", type=float, default=20.0, help="timing budget per benchmark (all worlds)")
    parser.add_argument("--tasks", default="fast,paper,obstacle_course")
    parser.add_argument("--cap", action="append", default=[], metavar="TASK=N",
                        help="at most N worlds for TASK (e.g. obstacle_course=16384: its host draws every world's "
                             "first two episodes, ~2.5 ms each)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    started = record.meta()
    caps = {k: int(v) for k, v in (c.split("=", 1) for c in args.cap)}
    import warp as wp

    wp.config.quiet = True
    worlds = [int(x) for x in args.worlds.split(",")]
    budget = args.seconds / len(worlds)
    rows = []
    for task in args.tasks.split(","):
        for n in worlds:
            if n > caps.get(task, n):  # "paper" and "fast" are seafloor following's variants
                continue
            row = obstacle_course(n, args.device, budget) if task == "obstacle_course" \
                else seafloor(task, n, args.device, budget)
            rows.append(row)
            print(f"{row['task']:<28} {n:>6} worlds  {row['env_steps_per_s']:>12,.0f} env steps/s  "
                  f"{row['physics_steps_per_s']:>13,.0f} physics steps/s  (graph alone "
                  f"{row['graph_only_env_steps_per_s']:>10,.0f} env steps/s)", flush=True)
    for domain, task in (("seafloor_following", "fast"), ("obstacle_course", "paper")):
        row = c_engine(domain, task, budget)
        rows.append(row)
        print(f"{row['task']:<28} {1:>6} world   {row['env_steps_per_s']:>12,.0f} env steps/s", flush=True)
    device = wp.get_device(args.device)
    meta = dict(started, device=str(device), device_name=getattr(device, "name", str(device)),
                machine=platform.processor() or platform.machine(), cpu_count=__import__("os").cpu_count(),
                warp=wp.__version__)
    if args.json:
        args.json.write_text(json.dumps(dict(meta=meta, rows=rows), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
