"""Time per physics step of each vehicle: the engine alone, MuJoCo's fluid model, the callback, the plugin.

    python benchmarks/bench_hydro.py [--steps N] [--repeats R] [--json FILE]

Five variants of the same scene at its default timestep and integrator, under the "combined" manoeuvre's command
(every control surface and the propeller), stepped by ``mj_step(m, d, N)`` (one C loop), interleaved over repeats
so that machine noise hits all alike:

* ``engine``: MuJoCo alone, the reference of every ratio: no fluid model, no hydrodynamics, gravity 0 (the hull
  would otherwise sink through the scene);
* ``fluid``: the scene as shipped, MuJoCo's own ellipsoid fluid model;
* ``callback``: :func:`auv_mujoco.hydro.attach` on the plain model, the quick start's path: MuJoCo's passive
  callback, its terms by the compiled kernels (``evaluator="kernels"``);
* ``reference``: the same with ``reference=True``: the readable Python plant evaluates every term;
* ``plugin``: the model with the compiled engine plugin (:func:`auv_mujoco.hydro.add_plugin`).

Medians over repeats with the spread of the per-repeat ratios; the plugin's real-time factor is dt / its step.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco

import auv_mujoco
from auv_mujoco import hydro, validation

VARIANTS = ("engine", "fluid", "callback", "reference", "plugin")


def _model(vehicle: str, variant: str) -> mujoco.MjModel:
    spec = auv_mujoco.load_spec(vehicle)
    if variant == "engine":
        spec.option.density = spec.option.viscosity = 0.0
        spec.option.gravity = [0.0, 0.0, 0.0]
    if variant == "plugin" and not hydro.add_plugin(spec):
        raise RuntimeError("the compiled plugin is unavailable here (see the warning above)")
    return spec.compile()


def _time(m, d, man, steps, variant):
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0] = man.nu0[0]
    d.ctrl[:] = man.ctrl
    h = hydro.attach(m, d, reference=variant == "reference") if variant not in ("engine", "fluid") else None
    if h is not None and variant != "plugin" and h.evaluator != {"callback": "kernels", "reference": "plant"}[variant]:
        raise RuntimeError(f"the {variant} variant got the {h.evaluator!r} evaluator (see the warning above)")
    mujoco.mj_forward(m, d)
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, steps)
    us = (time.perf_counter() - t0) / steps * 1e6
    if h is not None:
        h.detach()
    return us


def bench(vehicle: str, steps: int, repeats: int) -> dict:
    man = validation.manoeuvres(vehicle)[3]  # "combined"
    pairs = {v: (m := _model(vehicle, v), mujoco.MjData(m)) for v in VARIANTS}
    times = {v: [] for v in VARIANTS}
    for _ in range(repeats):
        for v, (m, d) in pairs.items():
            times[v].append(_time(m, d, man, steps, v))
    m = pairs["plugin"][0]
    row = dict(vehicle=vehicle, timestep_s=m.opt.timestep, integrator=mujoco.mjtIntegrator(m.opt.integrator).name)
    for v in VARIANTS:
        ratios = [t / e for t, e in zip(times[v], times["engine"], strict=True)]
        row[v] = dict(us=statistics.median(times[v]), ratio=statistics.median(ratios), ratio_min=min(ratios),
                      ratio_max=max(ratios))
    row["realtime_factor"] = m.opt.timestep / (row["plugin"]["us"] * 1e-6)
    return row


def print_rows(rows) -> None:
    print(f"{'vehicle':8s} {'variant':9s} {'dt s':>6s} {'us/step':>8s} {'x engine':>9s} {'[min, max]':>14s}")
    for r in rows:
        for v in VARIANTS:
            x = r[v]
            print(f"{r['vehicle']:8s} {v:9s} {r['timestep_s']:6.3f} {x['us']:8.2f} {x['ratio']:9.2f} "
                  f"[{x['ratio_min']:5.2f}, {x['ratio_max']:5.2f}]")
        print(f"{r['vehicle']:8s} plugin real-time factor on one core: {r['realtime_factor']:.0f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    rows = [bench(v, args.steps, args.repeats) for v in auv_mujoco.VEHICLES]
    print_rows(rows)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
