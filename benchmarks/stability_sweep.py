"""Stability sweep: each vehicle at 1-3x its top speed through the water, in 0-2 m/s of cross current, at 1-4x its
default timestep, with the implicit damping (today) and with it switched off (the explicit damping of before).

    python benchmarks/stability_sweep.py [--seconds 60] [--json FILE] [--markdown]

Each run starts at ``k`` times top speed relative to the water, rolling at 0.2 rad/s, with the rudder (yaw fins)
and planes (pitch fins) held over and full thrust, so every fast mode is excited; it is stable when MuJoCo raises
no warning, the state stays finite and the angular rates stay below 10 rad/s for the whole run. The explicit
column runs the passive callback with ``callback.damping.IMPLICIT_DAMPING = False`` (the plugin compiles the damping
in). The model READMEs' "Stability" tables are this script's ``--markdown`` output.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_mujoco import hydro, vehicles  # noqa: E402
from auv_mujoco.hydro.callback import damping as callback_damping  # noqa: E402


def top_speed(vehicle: str) -> float:
    """Steady straight-line speed (m/s) at full command from the plant's own parameters: the ECA A9's thrust
    ``k w|w|`` at 1500 rad/s against its surge damping ``-D_11 |u| u`` (8 N s^2/m^2: 3.71 m/s), the NPS AUV's
    ``0.012 n`` at 1500 rpm (1.885 m/s)."""
    model = vehicles.load_model(vehicle)
    plant = hydro.build_plant(model, 1)[0]
    if vehicle == "eca_a9":
        return float(np.sqrt(plant.thrust(1500.0) / -plant.D_fwd[0, 0]))
    return plant.steady_speed(1500.0)


TOP_SPEED = {v: top_speed(v) for v in ("eca_a9", "nps_auv")}
SPEEDS = (1.0, 2.0, 2.5, 3.0)  # multiples of the top speed
CURRENTS = (0.0, 1.0, 2.0)  # m/s, across the initial heading (world y)
STEPS = (1, 2, 4)  # multiples of the default timestep


def stress_run(vehicle: str, k: float, *, seconds: float = 20.0, current: float = 2.0, compiled: bool = True,
               timestep: float | None = None) -> tuple[bool, float]:
    """``(stable, time reached)`` of one run at ``k`` times top speed (see the module docstring)."""
    spec = vehicles.load_spec(vehicle)
    model = hydro.compile_spec(spec) if compiled else spec.compile()
    if timestep is not None:
        model.opt.timestep = timestep
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    v_c = np.array([0.0, current, 0.0])
    data.qvel[:3] = data.xmat[1].reshape(3, 3) @ [k * TOP_SPEED[vehicle], 0.0, 0.0] + v_c
    data.qvel[3:6] = [0.2, 0.05, 0.05]
    with hydro.attach(model, data, hydro.OceanCurrent(mean=tuple(v_c))) as h:
        data.ctrl[:] = (vehicles.eca_fins(yaw=0.1, pitch=0.05) + [1500.0] if vehicle == "eca_a9"
                        else [0.1, 0.05, 0.0, 0.0, 1500.0])
        for _ in range(max(1, int(round(seconds / model.opt.timestep / 100)))):
            with h.stepping(100):
                for _ in range(100):
                    mujoco.mj_step(model, data)
                    if (data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number or not np.isfinite(data.qvel).all()
                            or np.abs(data.qvel[3:6]).max() > 10.0):
                        return False, float(data.time)
    return True, float(data.time)


def sweep(seconds: float) -> list[dict]:
    rows = []
    for vehicle in TOP_SPEED:
        h0 = vehicles.load_model(vehicle).opt.timestep
        for step in STEPS:
            for current in CURRENTS:
                for k in SPEEDS:
                    row = dict(vehicle=vehicle, timestep=h0 * step, current=current, speed=k * TOP_SPEED[vehicle],
                               multiple=k)
                    row["implicit"] = stress_run(vehicle, k, seconds=seconds, current=current, timestep=h0 * step,
                                                 compiled=hydro.available())
                    callback_damping.IMPLICIT_DAMPING = False
                    try:
                        row["explicit"] = stress_run(vehicle, k, seconds=seconds, current=current,
                                                     timestep=h0 * step, compiled=False)
                    finally:
                        callback_damping.IMPLICIT_DAMPING = True
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    return rows


def markdown(rows: list[dict], vehicle: str) -> str:
    def cell(result):
        stable, t = result
        return "stable" if stable else f"**diverges** ({t:.2f} s)"

    lines = ["| timestep | current m/s | " + " | ".join(f"{k:g}x top ({k * TOP_SPEED[vehicle]:.2f} m/s)"
                                                     for k in SPEEDS) + " |",
             "|---" * (2 + len(SPEEDS)) + "|"]
    for step in STEPS:
        for current in CURRENTS:
            sel = [r for r in rows if r["vehicle"] == vehicle and r["current"] == current
                   and abs(r["timestep"] / rows_default(rows, vehicle) - step) < 1e-9]
            cells = [f"{cell(r['implicit'])} / {cell(r['explicit'])}" for r in sorted(sel, key=lambda r: r["multiple"])]
            lines.append(f"| {1000 * sel[0]['timestep']:g} ms | {current:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def rows_default(rows, vehicle):
    return min(r["timestep"] for r in rows if r["vehicle"] == vehicle)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    ap.add_argument("--json", type=Path, help="write the rows here")
    ap.add_argument("--markdown", action="store_true", help="print the README tables")
    args = ap.parse_args(argv)
    rows = sweep(args.seconds)
    if args.json:
        args.json.write_text(json.dumps(dict(seconds=args.seconds, rows=rows), indent=1))
    if args.markdown:
        for vehicle in TOP_SPEED:
            print(f"\n{vehicle} (cells: implicit damping / explicit, {args.seconds:g} s each)\n")
            print(markdown(rows, vehicle))
    return 0


if __name__ == "__main__":
    sys.exit(main())
