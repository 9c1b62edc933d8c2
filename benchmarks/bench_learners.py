"""How fast the off-policy learners of the papers learn here: env steps per second of ``learn`` on seafloor following.

    python benchmarks/bench_learners.py [--steps N] [--repeats R] [--worlds W] [--libs sb3,sbx] [--json FILE]

``seafloor_following/fast`` (paper 001's task at the 0.1 s step), paper 001's Table 1 settings (net 100-50-25, batch
64, actor / critic learning rates 1e-4 / 1e-3, tau 0.001, gamma 0.99, one gradient step per env step), for DDPG,
TD3 and SAC, each:

* ``sb3``: stable-baselines3 (PyTorch), one env, as ``auv-mujoco train`` runs today;
* ``sb3 batched``: the same on the batched env of ``W`` worlds (:class:`BatchVecEnv`) with ``W`` gradient steps per
  rollout step: the same update-to-data ratio;
* ``sbx``, ``sbx batched``: sbx-rl (SB3's API and loop in JAX; the update jit-compiled), the same two ways;
* ``env alone``: random actions, no learner.

Each learner learns ``learning_starts`` steps first (its first updates compile), then its repeats are timed; repeats
of every variant interleave, so that load on a shared machine slows all alike. Medians with min and max. sbx needs
``pip install sbx-rl`` (JAX); without it its rows are skipped, saying so.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import record  # noqa: E402

TASK_ID = "auv_mujoco/SeafloorFollowingFast-v0"
ALGOS = ("ddpg", "td3", "sac")
WARMUP = 1000


def _libs(names):
    out = {}
    if "sb3" in names:
        import stable_baselines3 as sb3

        out["sb3"] = {"ddpg": sb3.DDPG, "td3": sb3.TD3, "sac": sb3.SAC}
    if "sbx" in names:
        try:
            import sbx
        except ImportError as exc:
            print(f"sbx skipped: {exc} (pip install sbx-rl)", file=sys.stderr)
        else:
            out["sbx"] = {"ddpg": sbx.DDPG, "td3": sbx.TD3, "sac": sbx.SAC}
    return out


def _env(worlds: int):
    import gymnasium

    import auv_mujoco  # noqa: F401 - registers the ids
    from auv_mujoco.train.batch_adapter import BatchVecEnv

    if worlds == 1:
        return gymnasium.make(TASK_ID)
    venv = gymnasium.make_vec(TASK_ID, num_envs=worlds, vectorization_mode="vector_entry_point",
                              autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
    return BatchVecEnv(venv)


def _model(lib: str, cls, algo: str, worlds: int):
    """The learner with paper 001's settings; ``worlds`` gradient steps per rollout step (one per env step)."""
    kw = dict(learning_rate=1e-4, buffer_size=300_000, learning_starts=WARMUP, batch_size=64, tau=0.001, gamma=0.99,
              train_freq=1, gradient_steps=worlds, seed=0, verbose=0, policy_kwargs={"net_arch": [100, 50, 25]})
    if lib == "sbx" and algo in ("ddpg", "td3"):
        kw["qf_learning_rate"] = 1e-3  # SB3's classes take one rate (the runner's split one costs the same)
    if lib == "sb3":
        kw["device"] = "cpu"
    return cls("MlpPolicy", _env(worlds), **kw)


def _env_rate(worlds: int, steps: int) -> float:
    env = _env(worlds)
    rng = np.random.default_rng(0)
    if worlds == 1:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            if term or trunc:
                env.reset()
        rate = steps / (time.perf_counter() - t0)
    else:
        env.reset()
        t0 = time.perf_counter()
        for _ in range(steps // worlds):
            env.step(rng.uniform(-1, 1, (worlds, *env.action_space.shape)))
        rate = steps // worlds * worlds / (time.perf_counter() - t0)
    env.close()
    return rate


def run(steps: int, repeats: int, worlds: int, libs) -> dict:
    import torch

    torch.set_num_threads(1)  # as a trial of a sweep runs (one core each)
    variants = {}
    for lib, classes in _libs(libs).items():
        for algo in ALGOS:
            for w in (1, worlds):
                name = f"{lib}{' batched' if w > 1 else ''} {algo}"
                model = _model(lib, classes[algo], algo, w)
                model.learn(WARMUP + 200)  # the buffer filled, the updates compiled (JAX)
                variants[name] = (model, w)
    rates: dict[str, list[float]] = {}
    for _ in range(repeats):
        for name, (model, w) in variants.items():
            n = max(w, steps // w * w)
            t0 = time.perf_counter()
            model.learn(n, reset_num_timesteps=False)
            rates.setdefault(name, []).append(n / (time.perf_counter() - t0))
        for w in (1, worlds):
            rates.setdefault(f"env alone{' batched' if w > 1 else ''}", []).append(_env_rate(w, steps * 4))
    return {"task": TASK_ID, "steps": steps, "repeats": repeats, "worlds": worlds,
            "torch_threads": 1, "jax_platform": os.environ.get("JAX_PLATFORMS", "cpu"),
            "rates": {k: dict(steps_per_s=statistics.median(v), min=min(v), max=max(v)) for k, v in rates.items()}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--libs", default="sb3,sbx")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    started = record.meta()
    res = run(args.steps, args.repeats, args.worlds, args.libs.split(","))
    print(f"{'learner':22s} {'steps/s':>9s} {'[min, max]':>20s}")
    for k, r in res["rates"].items():
        print(f"{k:22s} {r['steps_per_s']:9.0f} [{r['min']:8.0f}, {r['max']:8.0f}]")
    if args.json:
        record.write(args.json, res, started)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
