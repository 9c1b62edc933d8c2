"""``auv-mujoco`` command line: list vehicles and tasks, validate the hydrodynamics, sonar scans, meshes."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from auv_mujoco.vehicles import VEHICLES


def _cmd_list(args) -> int:
    from auv_mujoco import tasks
    from auv_mujoco.registration import GYM_IDS

    print("vehicles:")
    for name, desc in VEHICLES.items():
        print(f"  {name:10s} {desc}")
    print("tasks (domain task  gymnasium id):")
    ids = {v: k for k, v in GYM_IDS.items()}
    for domain, task in tasks.ALL_TASKS:
        print(f"  {domain:20s} {task:12s} {ids.get((domain, task), '')}")
    return 0


def _print_validation(table: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    t = Table(title=f"{table['vehicle']}: steady speed against propeller command")
    for col in ("command", "analytic m/s", "simulated m/s", "error %"):
        t.add_column(col, justify="right")
    for r in table["steady_speed"]:
        t.add_row(f"{r['command']:g}", f"{r['analytic_speed']:.4f}", f"{r['simulated_speed']:.4f}",
                  f"{100 * r['rel_error']:+.3f}")
    console.print(t)
    t = Table(title="steady turn at three rudder (yaw-fin) angles")
    for col in ("angle rad", "yaw rate rad/s", "speed m/s", "radius m", "depth change m"):
        t.add_column(col, justify="right")
    for r in table["turning"]:
        t.add_row(f"{r['angle_rad']:g}", f"{r['yaw_rate_rad_s']:+.4f}", f"{r['speed_m_s']:.3f}",
                  f"{r['radius_m']:.1f}", f"{r['depth_change_m']:+.2f}")
    console.print(t)
    ps = table["plane_step"]
    t = Table(title=f"plane (pitch-fin) step of {ps['angle_rad']:g} rad at cruise")
    for col in ("time s", "pitch (bow up) deg", "depth m"):
        t.add_column(col, justify="right")
    for r in ps["rows"]:
        t.add_row(f"{r['time_s']:.0f}", f"{r['pitch_up_deg']:+.3f}", f"{r['depth_m']:.3f}")
    console.print(t)


def _plot_validation(table: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    s = table["steady_speed"]
    ax[0].plot([r["command"] for r in s], [r["analytic_speed"] for r in s], "k--", label="analytic")
    ax[0].plot([r["command"] for r in s], [r["simulated_speed"] for r in s], "o", label="simulated")
    ax[0].set(xlabel="propeller command", ylabel="steady speed (m/s)", title="steady speed")
    ax[0].legend()
    tr = table["turning"]
    ax[1].plot([r["angle_rad"] for r in tr], [r["radius_m"] for r in tr], "o-")
    ax[1].set(xlabel="rudder / yaw-fin angle (rad)", ylabel="turning radius (m)", title="steady turn")
    ps = table["plane_step"]["rows"]
    ax[2].plot([r["time_s"] for r in ps], [r["pitch_up_deg"] for r in ps], "o-", label="pitch (deg)")
    ax[2].plot([r["time_s"] for r in ps], [r["depth_m"] - ps[0]["depth_m"] for r in ps], "s-",
               label="depth change (m)")
    ax[2].set(xlabel="time (s)", title="plane step")
    ax[2].legend()
    fig.suptitle(f"auv-mujoco validate {table['vehicle']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _cmd_validate(args) -> int:
    from auv_mujoco.validation import validation_table

    table = validation_table(args.vehicle)
    _print_validation(table)
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=2))
        print(f"wrote {args.json}")
    if args.plot:
        _plot_validation(table, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _cmd_meshes(args) -> int:
    from auv_mujoco import meshes

    return meshes.main(["--check"] if args.check else [])


def _vehicle(name: str) -> str:
    if name not in VEHICLES:
        raise argparse.ArgumentTypeError(f"unknown vehicle '{name}'; valid vehicles: {', '.join(sorted(VEHICLES))}")
    return name


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auv-mujoco", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list vehicles").set_defaults(func=_cmd_list)
    p = sub.add_parser("validate", help="steady speed, turning and plane-step table of a vehicle")
    p.add_argument("vehicle", type=_vehicle)
    p.add_argument("--json", metavar="FILE", help="write the table as JSON")
    p.add_argument("--plot", metavar="FILE", help="draw the table (PNG)")
    p.set_defaults(func=_cmd_validate)
    from auv_mujoco.sensors import cli as sensors_cli

    sensors_cli.add_parser(sub)
    p = sub.add_parser("meshes", help="regenerate the hull and fin STL files (trimesh)")
    p.add_argument("--check", action="store_true", help="only report, write nothing")
    p.set_defaults(func=_cmd_meshes)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
