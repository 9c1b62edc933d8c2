"""Cost of a 225-beam multibeam scan (10 spheres, heightfield seafloor) against one physics step with hydrodynamics.

    python benchmarks/bench_sonar.py [--vehicle eca_a9] [--repeat 2000]

Prints microseconds per scan (the 225 rangefinders: ``mj_sensorPos``), per full reading for the current state
(``compute_sensors(stage="pos")`` + ``MultibeamReader.ranges``), per physics step with the Fossen plugin attached
(sensors disabled, then enabled), and per 10-substep control step with and without ``SensorSchedule``.
"""

from __future__ import annotations

import argparse
import platform
import time

import mujoco
import numpy as np

import auv_mujoco
from auv_mujoco.sensors import MultibeamReader, SensorSchedule, compute_sensors, disable_sensors, enable_sensors
from auv_mujoco.sensors.sonar_scenes import sonar_scene


def per_call_us(fn, repeat: int, reset, blocks: int = 7) -> float:
    """Median over ``blocks`` of the mean time of ``repeat`` calls (us); every block starts from ``reset()``, so
    stepping never carries the vehicle away from the scene it is timed in."""
    reset()
    fn()
    times = []
    for _ in range(blocks):
        reset()
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        times.append((time.perf_counter() - t0) / repeat * 1e6)
    return float(np.median(times))


def build(vehicle: str, floor: str, seed: int = 0):
    spec, _, _ = sonar_scene(auv_mujoco.load_spec(vehicle), np.random.default_rng(seed), n_spheres=10,
                             navigation=False)
    if floor == "plane":  # for comparison: the same spheres over a plane
        spec.delete(spec.geom("seafloor"))
        spec.worldbody.add_geom(name="seafloor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[500, 500, 1],
                                pos=[0, 0, float(spec.key("home").qpos[2]) - 15.0])
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    return m, d


def bench(vehicle: str, floor: str, n: int) -> dict:
    """Timings (us) in the 10-sphere scene over a ``floor`` ('heightfield' or 'plane') seafloor."""
    m, d = build(vehicle, floor)
    reader = MultibeamReader(m, d)
    out = {"hits": int((reader.ranges(d) < reader.max_range).sum()), "shape": reader.shape}
    hydro = auv_mujoco.hydro.attach(m, d)

    def reset():
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.ctrl[-1] = 800.0  # propeller at cruise speed: the plant does its full work
        mujoco.mj_forward(m, d)

    def always_on():
        for _ in range(10):
            mujoco.mj_step(m, d)

    sched = SensorSchedule(m, 10)
    try:
        out["scan"] = per_call_us(lambda: mujoco.mj_sensorPos(m, d), n, reset)
        out["reading"] = per_call_us(lambda: (compute_sensors(m, d, "pos"), reader.ranges(d)), n, reset)
        disable_sensors(m)
        out["step_off"] = per_call_us(lambda: mujoco.mj_step(m, d), n, reset)
        enable_sensors(m)
        out["step_on"] = per_call_us(lambda: mujoco.mj_step(m, d), n, reset)
        out["control"] = per_call_us(lambda: sched.step(d), max(1, n // 10), reset)
        out["control_on"] = per_call_us(always_on, max(1, n // 10), reset)
    finally:
        hydro.detach()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="eca_a9")
    ap.add_argument("--repeat", type=int, default=200, help="calls per timed block (200 steps = 2 s simulated)")
    args = ap.parse_args(argv)
    print(f"mujoco {mujoco.__version__}, {platform.processor() or platform.machine()}, vehicle {args.vehicle}")
    for floor in ("heightfield", "plane"):
        t = bench(args.vehicle, floor, args.repeat)
        print(f"\n{floor} seafloor, 10 spheres, {t['shape'][0]} x {t['shape'][1]} beams ({t['hits']} echoes):")
        print(f"  scan (225 rangefinders, mj_sensorPos)            {t['scan']:9.1f} us")
        print(f"  reading now (compute_sensors 'pos' + ranges)     {t['reading']:9.1f} us")
        print(f"  physics step with hydrodynamics, sensors off     {t['step_off']:9.1f} us")
        print(f"  physics step with hydrodynamics, sensors on      {t['step_on']:9.1f} us")
        print(f"  ratio scan / physics step                        {t['scan'] / t['step_off']:9.2f}")
        print(f"  control step of 10 substeps, SensorSchedule      {t['control']:9.1f} us")
        print(f"  control step of 10 substeps, sensors every step  {t['control_on']:9.1f} us "
              f"({t['control_on'] / t['control']:.1f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
