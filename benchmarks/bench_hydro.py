"""Time per mj_step with the hydrodynamics attached against the same model without it (one process, one run).

    python benchmarks/bench_hydro.py [--steps N] [--repeats R] [--json FILE]

Both variants run the same scene at its default timestep and integrator under a constant cruise command;
the plain variant uses MuJoCo's own fluid model (what the plugin replaces). Median over repeats, with the spread.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco

import auv_mujoco
from auv_mujoco import hydro, validation


def _time_steps(m, d, steps):
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / steps * 1e6


def bench(vehicle: str, steps: int, repeats: int) -> dict:
    man = validation.manoeuvres(vehicle)[3]  # "combined": every control surface and the propeller active
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    plain, attached = [], []
    for _ in range(repeats):  # interleaved, so that machine noise hits both alike
        for with_plugin, out in ((False, plain), (True, attached)):
            mujoco.mj_resetDataKeyframe(m, d, 0)
            d.qvel[0] = man.nu0[0]
            d.ctrl[:] = man.ctrl
            h = hydro.attach(m, d) if with_plugin else None
            mujoco.mj_forward(m, d)
            out.append(_time_steps(m, d, steps))
            if h is not None:
                h.detach()
    ratios = [a / p for a, p in zip(attached, plain, strict=True)]
    return dict(vehicle=vehicle, timestep_s=m.opt.timestep, integrator=mujoco.mjtIntegrator(m.opt.integrator).name,
                plain_us=statistics.median(plain), attached_us=statistics.median(attached),
                ratio=statistics.median(ratios), ratio_min=min(ratios), ratio_max=max(ratios),
                realtime_factor=m.opt.timestep / (statistics.median(attached) * 1e-6))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    rows = [bench(v, args.steps, args.repeats) for v in auv_mujoco.VEHICLES]
    print(f"{'vehicle':8s} {'dt s':>6s} {'integrator':>18s} {'plain us':>9s} {'plugin us':>10s} "
          f"{'ratio':>6s} {'[min, max]':>14s} {'RT factor':>10s}")
    for r in rows:
        print(f"{r['vehicle']:8s} {r['timestep_s']:6.3f} {r['integrator']:>18s} {r['plain_us']:9.1f} "
              f"{r['attached_us']:10.1f} {r['ratio']:6.2f} [{r['ratio_min']:5.2f}, {r['ratio_max']:5.2f}] "
              f"{r['realtime_factor']:10.0f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
