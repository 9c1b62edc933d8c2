"""What the sonar's echo model costs: env steps per second of the obstacle course with the model off and on.

    python benchmarks/bench_echo.py [--steps N] [--repeats R] [--worlds W] [--before PYTHON] [--json FILE]

One env of ``obstacle_course/paper`` (225 beams, the released sonar; a new env every repeat, from its first reset, as
:func:`bench_envs.bench` measures it) with the sonar ``ideal`` (the model off),
``typical`` and ``harsh`` (:data:`auv_mujoco.sensors.echo.PRESETS`), and the batched CPU env of ``W`` worlds on 2
threads, off and ``typical``; with ``--before``, one env of the previous code (an install of it, in a persistent
interpreter, :class:`bench_batch.Before`). Then the imaging sonar's frames per second (256 beams of 16 rays, 200
bins: 4096 rays in one ``mj_multiRay``) on a state of the same course, the image alone and with the noise on.
Uniform random actions from a seeded generator; the repeats of every variant are interleaved, so that load on a
shared machine slows all alike; medians with the min and max.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import bench_envs  # noqa: E402
from bench_batch import Before, _env_rate  # noqa: E402

from auv_mujoco import tasks  # noqa: E402
from auv_mujoco.tasks.batch_env import BatchVectorEnv  # noqa: E402

DOMAIN, TASK = "obstacle_course", "paper"
PRESETS = ("ideal", "typical", "harsh")


def _one_rate(preset: str, steps: int) -> float:
    """One env's steps/s, as the previous code's is measured (:func:`bench_envs.bench`: a new env from its first
    reset, the same seeded actions): every variant flies the same trajectory, the sonar changing no dynamics."""
    return bench_envs.bench(DOMAIN, TASK, steps, 1, {"sonar": preset})["steps_per_s"]


def run(steps: int, repeats: int, worlds: int, before: str | None) -> dict:
    batched = {p: BatchVectorEnv(worlds, DOMAIN, TASK, {"random": 0, "sonar": p}, nthread=2)
               for p in ("ideal", "typical")}
    previous = Before(before) if before else None
    rng = np.random.default_rng(0)
    rates: dict[str, list[float]] = {}
    try:
        for v in batched.values():
            v.reset(seed=0)
        for k in range(repeats):
            # the order alternates: a variant measured first gains a few % on this machine (seen: before/after 4 %)
            order = [("before", None)] * (previous is not None) + [(p, p) for p in PRESETS]
            for name, p in order if k % 2 == 0 else order[::-1]:
                rate = previous.rate(DOMAIN, TASK, steps) if p is None else _one_rate(p, steps)
                rates.setdefault(f"one_{name}", []).append(rate)
            many = rng.uniform(-1, 1, size=(steps, *batched["ideal"].action_space.shape))
            for p, v in batched.items():
                rates.setdefault(f"batched_{p}", []).append(_env_rate(v, many))
    finally:
        for v in batched.values():
            v.close()
        if previous is not None:
            previous.close()
    out = {k: dict(steps_per_s=statistics.median(r), min=min(r), max=max(r)) for k, r in rates.items()}
    imaging = _imaging_rates(repeats)
    for k in list(out):
        base = "one_ideal" if k.startswith("one_") else "batched_ideal"
        out[k]["x_off"] = statistics.median([a / b for a, b in zip(rates[k], rates[base])])
    return dict(domain=DOMAIN, task=TASK, steps=steps, repeats=repeats, worlds=worlds, rates=out, imaging=imaging)


def _imaging_rates(repeats: int, frames: int = 200) -> dict:
    """Frames/s of the imaging sonar (defaults: 256 x 16 rays, 200 bins) on the course after 300 cruise steps."""
    from auv_mujoco.sensors.imaging import ImagingSonar

    env = tasks.load(DOMAIN, TASK, {"random": 0, "imaging": {"tilt": 5.0}})
    env.reset()
    for _ in range(300):
        env.step(np.zeros(env.action_spec().shape))
    reader, data = env.physics.imaging, env.physics.data.ptr
    noisy = type(reader)(reader.model, reader.sonar.name)
    noisy.sonar = ImagingSonar(**{**reader.sonar.__dict__, "speckle": 1.0, "multiplicative_sigma": 0.2,
                                  "additive_sigma": 0.01})
    rng = np.random.default_rng(0)
    rates: dict[str, list[float]] = {"ideal": [], "noisy": []}
    for _ in range(repeats):
        for key, r in (("ideal", reader), ("noisy", noisy)):
            t0 = time.perf_counter()
            for _ in range(frames):
                r.image(data, rng)
            rates[key].append(frames / (time.perf_counter() - t0))
    s = reader.sonar
    return {"beams": s.n_beams, "rays_per_beam": s.rays_per_beam, "bins": s.n_bins,
            **{k: dict(frames_per_s=statistics.median(v), min=min(v), max=max(v)) for k, v in rates.items()}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--before", metavar="PYTHON")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    res = run(args.steps, args.repeats, args.worlds, args.before)
    print(f"{'variant':16s} {'steps/s':>9s} {'[min, max]':>20s} {'x off':>7s}")
    for k, r in res["rates"].items():
        print(f"{k:16s} {r['steps_per_s']:9.0f} [{r['min']:8.0f}, {r['max']:8.0f}] {r['x_off']:7.3f}")
    im = res["imaging"]
    print(f"imaging sonar {im['beams']} beams x {im['rays_per_beam']} rays, {im['bins']} bins: "
          f"{im['ideal']['frames_per_s']:.0f} frames/s, {im['noisy']['frames_per_s']:.0f} with noise")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
