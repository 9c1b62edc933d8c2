"""``make bench``: every speed figure in one run, one table, one JSON per benchmark in ``benchmarks/results/``.

Medians over repeats with their spread (min, max), measured in this one process (and its worker processes),
so that ratios compare like with like on a shared, noisy machine. Each file holds its machine and commit
(:mod:`record`); README's Speed section quotes them. ``--quick`` shortens every measurement (into
``benchmarks/results_quick/``, not committed); ``--only hydro,envs`` measures those alone.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_batch  # noqa: E402
import bench_envs  # noqa: E402
import bench_hydro  # noqa: E402
import bench_sonar  # noqa: E402
import bench_vector  # noqa: E402
import record  # noqa: E402

from auv_mujoco import tasks  # noqa: E402


def vec_scaling(env_id: str, steps: int, repeats: int) -> dict:
    """Aggregate steps/s of 1 and 2 worker processes (SubprocVecEnv) under random actions."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    out = {}
    for n, cls in ((1, DummyVecEnv), (2, SubprocVecEnv)):
        kwargs = dict(start_method="forkserver") if cls is SubprocVecEnv else {}
        vec = make_vec_env(env_id, n_envs=n, seed=0, vec_env_cls=cls, vec_env_kwargs=kwargs)
        vec.reset()
        rng = np.random.default_rng(0)
        rates = []
        for _ in range(repeats):
            acts = rng.uniform(-1, 1, size=(steps, n) + vec.action_space.shape)
            t0 = time.perf_counter()
            for a in acts:
                vec.step(a)
            rates.append(steps * n / (time.perf_counter() - t0))
        vec.close()
        out[f"{n}_workers"] = dict(median=statistics.median(rates), min=min(rates), max=max(rates))
    out["speedup"] = out["2_workers"]["median"] / out["1_workers"]["median"]
    return out


def training_throughput(algo: str, steps: int, repeats: int) -> dict:
    """Environment steps per second of stable-baselines3 learning on seafloor following (0.1 s step)."""
    import gymnasium
    from stable_baselines3 import DDPG, PPO

    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    if algo == "ppo":
        model = PPO("MlpPolicy", env, n_steps=512, batch_size=128, seed=0, device="cpu")
    else:
        model = DDPG("MlpPolicy", env, learning_starts=100, batch_size=64, seed=0, device="cpu")
    model.learn(200)  # warm-up: buffers filled, first updates compiled
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rates.append(steps / (time.perf_counter() - t0))
    env.close()
    return dict(median=statistics.median(rates), min=min(rates), max=max(rates))


def ppo_obstacle_course(timesteps: int) -> dict:
    """Env steps/s of ``auv-mujoco train obstacle_course/paper --algo ppo --config paper002-ppo --n-envs 8`` (SB3's
    ``time/fps`` at the end), in one run: as before the compiled plugin (the Python plant, ``AUV_MUJOCO_PURE_PYTHON=1``,
    8 SubprocVecEnv processes) and as now (the plugin, batched envs in one process)."""
    import csv
    import os
    import subprocess
    import tempfile

    out = {}
    for name, extra_env, extra_args in (("before", {"AUV_MUJOCO_PURE_PYTHON": "1"}, ["--set", "vec_env=subproc"]),
                                        ("now", {}, [])):
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / "run"
            subprocess.run([sys.executable, "-W", "ignore", "-m", "auv_mujoco.cli", "train", "obstacle_course/paper",
                            "--algo", "ppo", "--config", "paper002-ppo", "--n-envs", "8", "--timesteps",
                            str(timesteps), "--seed", "0", "--out", str(run), *extra_args],
                           env={**os.environ, **extra_env}, check=True, capture_output=True)
            rows = list(csv.DictReader((run / "logs" / "progress.csv").open()))
            out[name] = float(rows[-1]["time/fps"])
    out["ratio"] = out["now"] / out["before"]
    return out


def cold_start() -> dict:
    """Seconds, each in a fresh process: compiling the plugin into an empty cache, importing with it cached, and
    from the interpreter's start to the first ``env.reset()`` of a task (cached)."""
    import os
    import subprocess
    import tempfile

    def timed(code, env):
        out = subprocess.run([sys.executable, "-c", "import time; t0 = time.perf_counter()\n" + code
                              + "\nprint(time.perf_counter() - t0)"], env=env, capture_output=True, text=True,
                             check=True)
        return float(out.stdout.split()[-1])

    load = "from auv_mujoco import hydro\nassert hydro.available()"
    reset = "import gymnasium, auv_mujoco\ngymnasium.make('auv_mujoco/ObstacleCourse-v0').reset(seed=0)"
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        first = timed(load, env)
        return dict(first_compile_s=first, cached_import_s=timed(load, env), first_reset_s=timed(reset, env))


def render_fps(width: int, height: int, frames: int, repeats: int) -> dict:
    """Frames per second of scene update + render (no encoding), default settings (no MSAA)."""
    import bench_render

    rates = [bench_render.render_only(width, height, 0, frames)[0] for _ in range(repeats)]
    return dict(median=statistics.median(rates), min=min(rates), max=max(rates))


def _sonar(q, before, res) -> dict:
    sonar = bench_sonar.bench("eca_a9", "plane", 50 if q else 200)
    envs = res.get("envs") or [bench_envs.bench("obstacle_course", "paper", 200 if q else 600, 3)]
    oc = next(r for r in envs if (r["domain"], r["task"]) == ("obstacle_course", "paper"))
    sonar["share_of_obstacle_course_step"] = sonar["reading"] * 1e-6 * oc["steps_per_s"]
    return sonar


#: Every benchmark of ``make bench``, in the order it runs: name -> (quick, before, results so far) -> result.
BENCHMARKS = {
    "hydro": lambda q, b, r: [bench_hydro.bench(v, 1000 if q else 4000, 3 if q else 5) for v in ("eca_a9", "nps_auv")],
    "cold_start": lambda q, b, r: cold_start(),
    "envs": lambda q, b, r: [bench_envs.bench(d, t, 200 if q else 600, 3) for d, t in tasks.ALL_TASKS],
    "vec_scaling": lambda q, b, r: {i: vec_scaling(i, 100 if q else 300, 3) for i in
                                    ("auv_mujoco/SeafloorFollowingFast-v0", "auv_mujoco/ObstacleCourse-v0")},
    "vector": lambda q, b, r: bench_vector.bench(50 if q else 200, 3 if q else 5),
    "batch": lambda q, b, r: bench_batch.bench(64, 50 if q else 200, 3 if q else 5, b),
    "sonar": lambda q, b, r: _sonar(q, b, r),
    "render": lambda q, b, r: {f"{w}x{h}": render_fps(w, h, 20 if q else 60, 3) for w, h in ((640, 480), (1280, 720))},
    "ppo_obstacle_course_8_envs": lambda q, b, r: ppo_obstacle_course(16384 if q else 32768),
    "training": lambda q, b, r: {a: training_throughput(a, 500 if q else 2000, 3) for a in ("ppo", "ddpg")},
}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--out", help="folder of the JSONs (default benchmarks/results, or results_quick with --quick)")
    p.add_argument("--only", help="comma-separated benchmarks to run (default all): " + ", ".join(BENCHMARKS))
    p.add_argument("--backend", choices=["cpu", "warp"], default="cpu",
                   help="warp: the MuJoCo Warp benchmark (bench_warp.py) instead, on --device")
    p.add_argument("--device", default="cpu", help="the Warp device of --backend warp (cpu, cuda:0)")
    p.add_argument("--before", metavar="PYTHON", help="an interpreter with the previous code installed: its one-env "
                   "figures beside the batched env's, in this run")
    args = p.parse_args(argv)
    q = args.quick
    if args.backend == "warp":
        import bench_warp

        name = f"bench_warp_{args.device.replace(':', '')}{'_quick' if q else ''}.json"
        # on the CPU device (one thread) the biggest batches take minutes a step: what bench_warp_cpu.json holds
        caps = ["--cap", "obstacle_course=16384", "--cap", "paper=4096"] if args.device == "cpu" else []
        return bench_warp.main(["--device", args.device, "--json", str(HERE / name), "--seconds", "60", *caps]
                               + (["--worlds", "1,16,256", "--seconds", "6"] if q else []))
    import torch

    torch.set_num_threads(1)
    only = set(args.only.split(",")) if args.only else set(BENCHMARKS)
    if only - set(BENCHMARKS):
        p.error(f"unknown benchmark(s) {sorted(only - set(BENCHMARKS))}; valid: {', '.join(BENCHMARKS)}")
    out = Path(args.out or HERE / ("results_quick" if q else "results"))
    res = {}
    for name in BENCHMARKS:
        if name in only:
            started = record.meta()
            res[name] = BENCHMARKS[name](q, args.before, res)
            record.write(out / f"{name}.json", res[name], started)
    print_table(res)
    print(f"\nwrote {', '.join(f'{out}/{n}.json' for n in res)}")
    return 0


def print_table(res: dict) -> None:
    print(f"{'benchmark':54s} {'median':>10s} {'[min, max]':>22s}")
    for r in res.get("hydro", []):
        for v in bench_hydro.VARIANTS:
            x = r[v]
            print(f"hydro {r['vehicle']:8s} {v:8s} step (us)  x engine-alone {x['us']:8.2f} {x['ratio']:10.2f} "
                  f"[{x['ratio_min']:8.2f}, {x['ratio_max']:8.2f}]")
        print(f"hydro {r['vehicle']:8s} plugin real-time factor (dt {r['timestep_s']:.3f} s)  "
              f"{r['realtime_factor']:10.0f}")
    c = res.get("cold_start")
    if c:
        print(f"cold start: first compile (s)                              {c['first_compile_s']:10.2f}")
        print(f"cold start: import + cached plugin (s)                     {c['cached_import_s']:10.2f}")
        print(f"cold start: fresh process to first env.reset() (s)         {c['first_reset_s']:10.2f}")
    for r in res.get("envs", []):
        name = f"{r['domain']}/{r['task']}"
        print(f"env {name:34s} steps/s (1 proc) {r['steps_per_s']:10.0f} [{r['min']:8.0f}, {r['max']:8.0f}]")
    for env_id, v in res.get("vec_scaling", {}).items():
        w2 = v["2_workers"]
        print(f"2 workers {env_id.split('/')[1]:28s} steps/s {w2['median']:10.0f} [{w2['min']:8.0f}, "
              f"{w2['max']:8.0f}]  x{v['speedup']:.2f}")
    vector = res.get("vector", {"threads": [], "rollout": [], "sb3": {}})
    for r in vector["threads"]:
        two = r["nthread_2"]["env"]
        print(f"batched 16 {r['task']:23s} 2 threads steps/s {two['median']:10.0f} [{two['min']:8.0f}, "
              f"{two['max']:8.0f}]  x{r['speedup_env']:.2f} of 1 (physics x{r['speedup_physics']:.2f})")
    for r in vector["rollout"]:
        two = r["nthread_2"]
        print(f"rollout 16 {r['task']:23s} 2 threads steps/s {two['median']:10.0f} [{two['min']:8.0f}, "
              f"{two['max']:8.0f}]  x{r['speedup']:.2f} of 1 (mujoco.rollout, plugin inside)")
    for name, v in vector["sb3"].items():
        if name != "task":
            print(f"SB3 obstacle_course/paper {name:22s} steps/s {v['median']:10.0f} [{v['min']:8.0f}, "
                  f"{v['max']:8.0f}]  x{v['ratio_to_subproc_8']:.2f} of subproc")
    if "batch" in res:
        bench_batch.print_rows(res["batch"])
    s = res.get("sonar")
    if s:
        print(f"sonar 225-beam scan, 10 spheres + plane (us)               {s['scan']:10.1f}")
        share = 100 * s["share_of_obstacle_course_step"]
        print(f"sonar reading share of an obstacle-course step             {share:9.1f}%")
    for size, r in res.get("render", {}).items():
        print(f"render {size:9s} (frames/s, update + render)               {r['median']:10.1f} "
              f"[{r['min']:8.1f}, {r['max']:8.1f}]")
    p = res.get("ppo_obstacle_course_8_envs")
    if p:
        print(f"training ppo obstacle_course/paper --n-envs 8, env steps/s: before the plugin {p['before']:8.0f}, "
              f"now {p['now']:8.0f}, x{p['ratio']:.2f}")
    for a, v in res.get("training", {}).items():
        print(f"training {a:5s} seafloor_following/fast env steps/s           {v['median']:10.0f} "
              f"[{v['min']:8.0f}, {v['max']:8.0f}]")


if __name__ == "__main__":
    raise SystemExit(main())
