"""Batched environments in one process: steps per second at 1 and 2 physics threads, and against SubprocVecEnv.

    python benchmarks/bench_vector.py [--steps N] [--repeats R] [--quick] [--json FILE]

1. ``gymnasium.make_vec(id, num_envs=16)`` (:class:`~auv_mujoco.tasks.vector_env.AUVVectorEnv`) at ``nthread`` 1 and
   2: environment steps per second of whole steps, and of the pooled part alone (the physics of all 16 worlds:
   substeps and the final ``mj_forward`` with the sensors), timed inside the same steps.
2. Obstacle course, 8 environments under SB3's ``VecEnv`` API: ours (:class:`~auv_mujoco.train.vec_adapter.
   BatchedVecEnv`, 2 threads, and 1 thread) against ``SubprocVecEnv`` with 8 processes (what ``--n-envs 8 --set
   vec_env=subproc`` runs) and with 2 processes (2 environments, one per core), and ``DummyVecEnv`` of 8.

Uniform random actions from a seeded generator, episodes reset as they end. Repeats are interleaved between the
variants compared, so that a shared, noisy machine slows them alike; medians with their spread, and ratios of medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import gymnasium
import numpy as np

import auv_mujoco  # noqa: F401 - registers the ids
from auv_mujoco import tasks

IDS = {"seafloor_following/fast": "auv_mujoco/SeafloorFollowingFast-v0",
       "obstacle_course/paper": "auv_mujoco/ObstacleCourse-v0"}


def _summary(rates) -> dict:
    return dict(median=statistics.median(rates), min=min(rates), max=max(rates))


def _timed_physics(venv) -> list:
    """Wrap ``venv``'s pooled physics stage so that each call adds its wall time to the returned list."""
    spent, inner = [0.0], venv.batch._step_physics

    def timed(envs):
        t0 = time.perf_counter()
        inner(envs)
        spent[0] += time.perf_counter() - t0

    venv.batch._step_physics = timed
    return spent


def threads(task: str, num_envs: int, steps: int, repeats: int) -> dict:
    """Steps/s of ``num_envs`` batched environments at 1 and 2 threads: whole steps and the physics stage alone."""
    venvs = {n: gymnasium.make_vec(IDS[task], num_envs=num_envs, nthread=n, batched=False) for n in (1, 2)}
    spent = {n: _timed_physics(v) for n, v in venvs.items()}
    rates = {n: {"env": [], "physics": []} for n in venvs}
    for v in venvs.values():
        v.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(repeats):
        actions = rng.uniform(-1, 1, size=(steps, *venvs[1].action_space.shape))
        for n, v in venvs.items():
            spent[n][0] = 0.0
            t0 = time.perf_counter()
            for a in actions:
                v.step(a)
            rates[n]["env"].append(steps * num_envs / (time.perf_counter() - t0))
            rates[n]["physics"].append(steps * num_envs / spent[n][0])
    for v in venvs.values():
        v.close()
    out = {f"nthread_{n}": {k: _summary(r) for k, r in rs.items()} for n, rs in rates.items()}
    for k in ("env", "physics"):
        out[f"speedup_{k}"] = out["nthread_2"][k]["median"] / out["nthread_1"][k]["median"]
    return dict(task=task, num_envs=num_envs, **out)


def _sb3_envs(task: str) -> dict:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from auv_mujoco.train.envs import make_batched_env, make_env

    def factories(n):
        return [make_env(task, i) for i in range(n)]

    return {"ours_8_envs_2_threads": make_batched_env(task, 0, 8, nthread=2),
            "ours_8_envs_1_thread": make_batched_env(task, 0, 8, nthread=1),
            "subproc_8_envs_8_procs": SubprocVecEnv(factories(8), start_method="forkserver"),
            "subproc_2_envs_2_procs": SubprocVecEnv(factories(2), start_method="forkserver"),
            "dummy_8_envs": DummyVecEnv(factories(8))}


def against_subproc(task: str, steps: int, repeats: int) -> dict:
    """Environment steps/s through SB3's ``VecEnv`` API: ours against SubprocVecEnv and DummyVecEnv."""
    vecs = _sb3_envs(task)
    rates = {name: [] for name in vecs}
    for vec in vecs.values():
        vec.seed(0)
        vec.reset()
    rng = np.random.default_rng(1)
    for _ in range(repeats):
        actions = rng.uniform(-1, 1, size=(steps, 8, *vecs["dummy_8_envs"].action_space.shape))
        for name, vec in vecs.items():
            t0 = time.perf_counter()
            for a in actions:
                vec.step(a[:vec.num_envs])
            rates[name].append(steps * vec.num_envs / (time.perf_counter() - t0))
    for vec in vecs.values():
        vec.close()
    out = {name: _summary(r) for name, r in rates.items()}
    base = out["subproc_8_envs_8_procs"]["median"]
    for name in out:
        out[name]["ratio_to_subproc_8"] = out[name]["median"] / base
    return dict(task=task, **out)


def rollout_scaling(task: str, num_envs: int, control_steps: int, repeats: int) -> dict:
    """MuJoCo's own batched stepping of ``num_envs`` task worlds (``mujoco.rollout``, one control step of substeps
    per call, the plugin's forces inside, no Python per world): seconds per call at 1 and 2 threads."""
    import mujoco
    from mujoco import rollout

    envs = [tasks.load(*task.split("/"), {"random": i}) for i in range(num_envs)]
    for env in envs:
        env.reset()
    models = [env.physics.model.ptr for env in envs]
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty((num_envs, mujoco.mj_stateSize(models[0], kind)))
    for row, env in zip(state, envs):
        mujoco.mj_getState(env.physics.model.ptr, env.physics.data.ptr, row, kind)
    nsub = envs[0]._n_sub_steps
    ctrl = np.stack([np.tile(env.physics.data.ctrl, (nsub, 1)) for env in envs])
    times = {1: [], 2: []}
    for _ in range(repeats):
        for nthread in (1, 2):
            with rollout.Rollout(nthread=nthread) as r:
                datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
                t0 = time.perf_counter()
                for _ in range(control_steps):
                    r.rollout(models, datas, state, ctrl)
                times[nthread].append(control_steps * num_envs / (time.perf_counter() - t0))
    for env in envs:
        env.physics.free()
    out = {f"nthread_{n}": _summary(t) for n, t in times.items()}
    out["speedup"] = out["nthread_2"]["median"] / out["nthread_1"]["median"]
    return dict(task=task, num_envs=num_envs, substeps=nsub, **out)


def bench(steps: int, repeats: int) -> dict:
    return {"threads": [threads(t, 16, steps, repeats) for t in IDS],
            "rollout": [rollout_scaling(t, 16, steps, repeats) for t in IDS],
            "sb3": against_subproc("obstacle_course/paper", steps, repeats)}


def print_table(res: dict) -> None:
    print(f"{'batched envs (16), steps/s':52s} {'nthread 1':>10s} {'nthread 2':>10s} {'ratio':>7s}")
    for r in res["threads"]:
        for k, label in (("env", "whole steps"), ("physics", "physics stage only")):
            one, two = r["nthread_1"][k]["median"], r["nthread_2"][k]["median"]
            print(f"{r['task'] + ' ' + label:52s} {one:10.0f} {two:10.0f} {r['speedup_' + k]:7.2f}")
    for r in res["rollout"]:
        print(f"{r['task'] + ' mujoco.rollout of 16 worlds':52s} {r['nthread_1']['median']:10.0f} "
              f"{r['nthread_2']['median']:10.0f} {r['speedup']:7.2f}")
    sb3 = res["sb3"]
    print(f"\n{sb3['task'] + ' through SB3 VecEnv, env steps/s':52s} {'median':>10s} {'[min, max]':>20s} "
          f"{'/ subproc 8':>11s}")
    for name, v in sb3.items():
        if name != "task":
            print(f"{name:52s} {v['median']:10.0f} [{v['min']:8.0f}, {v['max']:8.0f}] {v['ratio_to_subproc_8']:11.2f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200, help="vector steps per repeat")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="50 steps, 3 repeats")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    res = bench(50, 3) if args.quick else bench(args.steps, args.repeats)
    print_table(res)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
