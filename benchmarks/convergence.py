"""Timestep-convergence table: the five validation manoeuvres against the solve_ivp reference.

    python benchmarks/convergence.py [--json FILE]

For each vehicle, integrator and timestep: the worst position error over the manoeuvres as a percentage of
the distance run, the worst attitude error, and the cost per step. The default timestep and integrator of
each model are chosen from this table (model READMEs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import auv_mujoco  # noqa: E402
from auv_mujoco import validation  # noqa: E402
from tests.reference.fossen_reference import simulate  # noqa: E402

TIMESTEPS = (0.002, 0.005, 0.01, 0.02, 0.05)
INTEGRATORS = ("EULER", "IMPLICITFAST", "RK4")


def table(vehicle: str) -> list[dict]:
    refs = []
    for man in validation.manoeuvres(vehicle):
        t, qpos, _ = validation.run(vehicle, man, timestep=0.01)
        refs.append(simulate(vehicle, man.seconds, lambda s, c=man.ctrl: np.asarray(c, dtype=float),
                             pos0=qpos[0, :3], quat0=qpos[0, 3:7], nu0=man.nu0, current_world=man.current,
                             t_eval=t))
    rows = []
    for integ in INTEGRATORS:
        for dt in TIMESTEPS:
            pos, att, cost = [], [], []
            for man, ref in zip(validation.manoeuvres(vehicle), refs, strict=True):
                t0 = time.perf_counter()
                _, qpos, _ = validation.run(vehicle, man, timestep=dt,
                                            integrator=getattr(mujoco.mjtIntegrator, f"mjINT_{integ}"))
                cost.append((time.perf_counter() - t0) / (man.seconds / dt) * 1e6)
                dist = np.sum(np.linalg.norm(np.diff(ref["pos"], axis=0), axis=1))
                pos.append(100 * np.linalg.norm(qpos[:, :3] - ref["pos"], axis=1).max() / dist)
                dots = np.clip(np.abs(np.sum(qpos[:, 3:7] * ref["quat"], axis=1)), 0, 1)
                att.append(np.degrees(2 * np.arccos(dots)).max())
            rows.append(dict(vehicle=vehicle, integrator=integ, timestep_s=dt, pos_err_pct=float(max(pos)),
                             att_err_deg=float(max(att)), us_per_step=float(np.median(cost))))
            print(f"{vehicle:8s} {integ:13s} {dt:6.3f}  pos {rows[-1]['pos_err_pct']:8.4f} %  "
                  f"att {rows[-1]['att_err_deg']:7.4f} deg  {rows[-1]['us_per_step']:7.1f} us/step", flush=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    rows = [r for v in auv_mujoco.VEHICLES for r in table(v)]
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
