"""``auv-mujoco`` command line: list vehicles and tasks, validate the hydrodynamics, sonar scans, meshes."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from auv_mujoco import outputs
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


def _cmd_validate(args) -> int:
    from auv_mujoco.train.config import parse_override
    from auv_mujoco.validation import report, validation_table

    options = dict(parse_override(item, "--reference-option") for item in args.reference_option or ())
    outputs.check_file(args.json, "--json")  # before the manoeuvres are computed: a bad path fails first
    outputs.check_picture(args.plot, "--plot")
    table = validation_table(args.vehicle, forms=args.form, reference_options=options, kinds=args.only)
    report.print_table(table)
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1))
        print(f"wrote {args.json}")
    if args.plot:
        report.plot_table(table, args.plot)
        print(f"wrote {args.plot}")
    return 0 if table["passed"] else 1


def _cmd_meshes(args) -> int:
    from auv_mujoco import meshes

    return meshes.main(["--check"] if args.check else [])


def _cmd_train(args) -> int:
    from auv_mujoco.train.runner import train

    if args.backend == "warp":
        from auv_mujoco.train.warp_commands import train_command

        return train_command(args)
    if args.no_progress:
        progress = "none"
    else:
        progress = "bar" if sys.stderr.isatty() else "lines"
    run_dir = train(args.task, algo=args.algo, config=args.config, arch=args.arch, seed=args.seed, n_envs=args.n_envs,
                    timesteps=args.timesteps, out=args.out, resume=args.resume, overrides=args.set or (),
                    progress=progress, max_minutes=args.max_minutes, min_timesteps=args.min_timesteps,
                    trust=args.trust,
                    argv=["auv-mujoco", *args.argv])
    print(f"run directory: {run_dir}")
    return 0


def _backend_arguments(p) -> None:
    p.add_argument("--backend", choices=["cpu", "warp"], default="cpu",
                   help="warp: MuJoCo Warp worlds batched on --device, PPO by rsl_rl")
    p.add_argument("--device", default="cpu", help="the Warp device of --backend warp: cpu, cuda:0, ...")


def _cmd_evaluate(args) -> int:
    from rich.console import Console
    from rich.table import Table

    from auv_mujoco.tasks import arguments
    from auv_mujoco.train.evaluate import evaluate

    if args.backend == "warp":
        from auv_mujoco.train.warp_commands import evaluate_command

        return evaluate_command(args)
    policy = args.run_dir if args.run_dir else args.policy
    if policy is None:
        raise ValueError("give a RUN_DIR or --policy {pid,zero,random}")
    if args.run_dir and args.policy:
        raise ValueError("give a RUN_DIR or --policy, not both")
    if args.episodes < 1:
        raise ValueError(f"--episodes {args.episodes}: must be at least 1")
    if not 0 <= args.seed_start <= arguments.SEED_BOUND - args.episodes:  # every episode's seed a valid one
        raise ValueError(f"--seed-start {args.seed_start}: must be a non-negative integer with --seed-start + "
                         f"--episodes at most 2**32 ({arguments.SEED_BOUND})")
    outputs.check_file(args.json, "--json")
    outputs.check_dir(args.plots, "--plots")
    from auv_mujoco.train.config import parse_override

    task_kwargs = dict(parse_override(item, "--task-kwarg") for item in args.task_kwarg or ()) or None
    result = evaluate(policy, args.task, args.episodes, args.seed_start, args.json, args.plots,
                      task_kwargs=task_kwargs, trust=args.trust)
    t = Table(title=f"{result['policy']} on {result['task']}: {args.episodes} episodes from seed {args.seed_start}")
    for col in ("metric", "mean", "std", "min", "max"):
        t.add_column(col, justify="right" if col != "metric" else "left")
    for key, v in result["summary"].items():
        if isinstance(v, dict):
            t.add_row(key, *(f"{v[k]:.4g}" for k in ("mean", "std", "min", "max")))
        else:
            t.add_row(key, f"{v:.3f}", "", "", "")
    Console().print(t)
    for path in (args.json, args.plots):
        if path:
            print(f"wrote {path}")
    return 0


def _cmd_policies(args) -> int:
    from auv_mujoco import policies

    damaged = policies.print_catalog(as_json=args.json)
    for name, why in damaged.items():  # the others are listed: one bad folder hides nothing else
        print(f"auv-mujoco policies: error: release {name} is damaged: {why}", file=sys.stderr)
    return 1 if damaged else 0


def _cmd_compare(args) -> int:
    from rich.console import Console
    from rich.table import Table

    from auv_mujoco import policies
    from auv_mujoco.train import results as results_file

    results = [results_file.read(policies.evaluation_file(path)) for path in args.files]
    seeds = {(r["task"], r["seed_start"], r["episodes"]) for r in results}
    title = "; ".join(f"{t}, seeds {s}..{s + n - 1}" for t, s, n in sorted(seeds))
    t = Table(title=f"mean ± std over episodes ({title})")
    t.add_column("metric")
    for r in results:
        t.add_column(Path(str(r["policy"])).name, justify="right")
    keys = list(dict.fromkeys(k for r in results for k in r["summary"]))
    headline = ("return", "_mse", "_rate", "_fraction", "_total_variation", "time_to_success_s")
    for key in keys if args.all else [k for k in keys if k.endswith(headline)]:
        cells = []
        for r in results:
            v = r["summary"].get(key)
            cells.append("" if v is None else f"{v['mean']:.4g} ± {v['std']:.2g}" if isinstance(v, dict)
                         else f"{v:.2f}")
        t.add_row(key, *cells)
    Console(width=None if sys.stdout.isatty() else 160).print(t)
    if len(seeds) > 1:
        print("note: the evaluations were made on different tasks or seeds", file=sys.stderr)
    return 0


def _vehicle(name: str) -> str:
    if name not in VEHICLES:
        raise argparse.ArgumentTypeError(f"unknown vehicle '{name}'; valid vehicles: {', '.join(sorted(VEHICLES))}")
    return name


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auv-mujoco", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list vehicles").set_defaults(func=_cmd_list)
    p = sub.add_parser("validate", help="ITTC manoeuvres against a literal transcription of the vehicle's source; "
                                         "exit status 1 when a row fails")
    p.add_argument("vehicle", type=_vehicle)
    p.add_argument("--form", action="append", choices=["standard", "mss"],
                   help="model form (repeatable; default every form of the vehicle: NPS AUV standard and mss)")
    p.add_argument("--only", action="append", metavar="KIND",
                   choices=["speed", "turning_circle", "zigzag", "pull_out", "plane_step"],
                   help="only these manoeuvres (repeatable): speed, turning_circle, zigzag, pull_out, plane_step")
    p.add_argument("--reference-option", action="append", metavar="KEY=VALUE",
                   help="switch an option of the reference (e.g. heave_rigid_body=mss: a wrong model must fail)")
    p.add_argument("--json", metavar="FILE", help="write the table as JSON")
    p.add_argument("--plot", metavar="FILE", help="draw the table (PNG)")
    p.set_defaults(func=_cmd_validate)
    p = sub.add_parser("train", help="train an agent (stable-baselines3) on a task")
    p.add_argument("task", nargs="?", help="domain/task, a domain (its first task) or a Gymnasium id (auv-mujoco "
                                           "list); with --resume: the run's")
    p.add_argument("--algo", choices=["ddpg", "td3", "sac", "ppo"], help="default ddpg")
    p.add_argument("--config", help="named configuration (e.g. paper001-ddpg) or a YAML file")
    p.add_argument("--arch", help="hidden layers of actor and critic, e.g. 100-50-25")
    p.add_argument("--seed", type=int, help="default 0")
    p.add_argument("--n-envs", type=int, help="environments stepped together (default 1): batched in this process, "
                   "the physics on a thread pool; --set vec_env=subproc for one process each")
    p.add_argument("--timesteps", type=int, help="total environment steps (default: the configuration's; "
                                                 "with --resume: the run's budget)")
    p.add_argument("--out", help="run directory (default runs/<task>-<algo>-<arch>-s<seed>)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR (steps, replay buffer, noise, history)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a configuration key")
    p.add_argument("--max-minutes", type=float, help="stop cleanly after this wall-clock time (this session)")
    p.add_argument("--min-timesteps", type=int, metavar="N",
                   help="with --max-minutes: stop at the wall-clock time only once the run has N steps (whichever "
                        "comes later; the criterion and --timesteps still end it)")
    p.add_argument("--trust", action="store_true",
                   help="with --resume: load pickled checkpoint files that this machine did not write")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    _backend_arguments(p)
    p.set_defaults(func=_cmd_train)
    p = sub.add_parser("evaluate", help="evaluate a run directory or a baseline policy on held-out seeds")
    p.add_argument("run_dir", nargs="?", help="run directory (from auv-mujoco train)")
    p.add_argument("--policy", choices=["pid", "zero", "random"], help="a baseline instead of a run")
    p.add_argument("--task", help="task (required with --policy; default: the run's task)")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed-start", type=int, default=100_000, help="first held-out seed")
    p.add_argument("--json", metavar="FILE")
    p.add_argument("--plots", metavar="DIR")
    p.add_argument("--task-kwarg", action="append", metavar="KEY=VALUE", dest="task_kwarg",
                   help="a task argument (YAML value) over the run's own, e.g. 'sonar={cone_rays: 7}' "
                        "or time_limit=120; repeatable")
    p.add_argument("--trust", action="store_true",
                   help="load a pickled model (SB3 zip, .pkl) that this machine did not write (it can run code)")
    _backend_arguments(p)
    p.set_defaults(func=_cmd_evaluate)
    p = sub.add_parser("compare", help="evaluations side by side (auv-mujoco evaluate --json files, or releases: "
                                       "their stored held-out evaluations)")
    p.add_argument("files", nargs="+", metavar="EVAL.json|RELEASE")
    p.add_argument("--all", action="store_true", help="every metric (default: return, MSEs, rates, criterion, "
                                                      "total variation, time to success)")
    p.set_defaults(func=_cmd_compare)
    p = sub.add_parser("policies", help="the released policies, by name (auv-mujoco evaluate NAME, render --policy "
                                        "NAME)")
    p.add_argument("--json", action="store_true", help="print them as JSON")
    p.set_defaults(func=_cmd_policies)
    from auv_mujoco.experiments import cli as experiments_cli
    from auv_mujoco.render import cli as render_cli
    from auv_mujoco.sensors import cli as sensors_cli
    from auv_mujoco.train.sweep import cli as sweep_cli

    sensors_cli.add_parser(sub)
    render_cli.add_parser(sub)
    sweep_cli.add_parser(sub)
    experiments_cli.add_parser(sub)
    p = sub.add_parser("meshes", help="regenerate the hull and fin STL files (trimesh)")
    p.add_argument("--check", action="store_true", help="only report, write nothing")
    p.set_defaults(func=_cmd_meshes)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv  # the command as typed, for the run's record
    try:
        return args.func(args)
    except ValueError as exc:  # bad names, keys or files: one clear line, no traceback
        print(f"auv-mujoco {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"auv-mujoco {args.command}: interrupted. {exc}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
