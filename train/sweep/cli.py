"""``auv-mujoco sweep``: the command's arguments, its dry run and its exit status."""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import threading
from pathlib import Path

from auv_mujoco.train.sweep import report as sweep_report
from auv_mujoco.train.sweep.dirs import default_dir
from auv_mujoco.train.sweep.driver import BACKENDS, run_sweep
from auv_mujoco.train.sweep.expansion import load_sweep, schedule_order


def add_parser(subparsers):
    doc = importlib.import_module(__package__).__doc__
    p = subparsers.add_parser("sweep", help="a grid of training runs (settings x seeds) on this machine or Ray",
                              description=doc.split("\n\n")[0])
    p.add_argument("sweep_file", metavar="SWEEP.yaml", help="sweep file (e.g. experiments/sweeps/...)")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: worker processes on this machine (default); ray: Ray Tune on a cluster")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (host:port, ray://host:10001, 'auto' for the local cluster: the default; "
                        "'local' starts a private Ray instance for this command)")
    p.add_argument("--out", metavar="DIR", help="sweep directory (default sweeps/<name>, sweeps/<name>-quick)")
    p.add_argument("--quick", action="store_true",
                   help="a minutes-long version: tiny budget, one evaluation episode, short training episodes")
    p.add_argument("--workers", type=int, help="trials at once (local default: CPUs / cpus per trial; "
                                               "ray default: as many as the cluster fits)")
    p.add_argument("--retries", type=int, help="restarts of a trial whose worker died (default: the sweep file's)")
    p.add_argument("--dry-run", action="store_true", help="validate and list the trials; run nothing")
    p.set_defaults(func=run)
    return p


def _dry_run(args) -> int:
    """Validate the sweep file and list its trials in schedule order; run nothing."""
    sweep = load_sweep(args.sweep_file, quick=args.quick)
    sweep_dir = Path(args.out) if args.out else default_dir(sweep)
    spec = sweep.spec
    print(f"sweep {sweep.name}: {len(sweep.trials)} trials ({len(sweep.trials) // len(spec['seeds'])} "
          f"settings x {len(spec['seeds'])} seeds), task {spec['task']}, {spec['algo']}, "
          f"{sweep.trials[0].spec['timesteps']} steps each, evaluation {spec['evaluation']['episodes']} "
          f"episode(s) from seed {spec['evaluation']['seed_start']}; directory {sweep_dir}")
    for t in schedule_order(sweep):
        print(f"  {t.trial_id}")
    return 0


class Terminated(KeyboardInterrupt):
    """SIGTERM, which stops a sweep as Ctrl-C does. A sweep in the background (``nohup ... &``) ignores SIGINT, so
    this is how it is stopped."""


def _terminated(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def _stopped_by_sigterm():
    if threading.current_thread() is not threading.main_thread():  # signal handlers belong to the main thread
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args) -> int:
    """``auv-mujoco sweep``: 0 when every trial finished, 1 when some failed, 130 on Ctrl-C, 143 on SIGTERM."""
    if args.dry_run:
        return _dry_run(args)
    try:
        with _stopped_by_sigterm():
            report = run_sweep(args.sweep_file, backend=args.backend, address=args.address, out=args.out,
                               quick=args.quick, workers=args.workers, retries=args.retries)
    except KeyboardInterrupt as exc:
        print("sweep interrupted: the trials saved their checkpoints; run the same command again to continue",
              file=sys.stderr)
        return 128 + signal.SIGTERM if isinstance(exc, Terminated) else 130
    sweep_report.print_summary(report)
    return 1 if report["failed"] else 0


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="auv-mujoco")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sweep"] + list(sys.argv[1:] if argv is None else argv))
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"auv-mujoco sweep: error: {exc}", file=sys.stderr)
        return 2
