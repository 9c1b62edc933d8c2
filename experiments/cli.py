"""``auv-mujoco reproduce PAPER``: re-run a paper's experiment, regenerate its table and figures."""

from __future__ import annotations

import importlib
from pathlib import Path

from auv_mujoco import outputs

PAPERS = ("paper000", "paper001", "paper002")


def add_parser(subparsers):
    p = subparsers.add_parser("reproduce", help="re-run a paper's experiment and write its results page")
    p.add_argument("paper", choices=PAPERS)
    p.add_argument("--quick", action="store_true", help="a minutes-long version (tiny budgets), used by the tests")
    p.add_argument("--out", metavar="DIR", help="results directory (default results/<paper>[-quick])")
    p.add_argument("--workers", type=int, help="paper001: trials at once (default: one per CPU); paper002: training "
                                               "environments (default 2); paper000: training runs and evaluation "
                                               "processes at once (default 2)")
    p.add_argument("--docs", metavar="DIR", help="also copy the page and figures here (e.g. docs/results)")
    p.add_argument("--max-minutes", type=float, metavar="MIN",
                   help="paper000, paper002: wall-clock cap of each training run (default: the full budget; "
                        "paper001 takes its budget from its sweep file)")
    p.add_argument("--from-releases", action="store_true",
                   help="paper001: measure Table 2 again on the published releases (no training) and update the "
                        "Table 2 section of the page in --docs")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    module = importlib.import_module(f"auv_mujoco.experiments.{args.paper}")
    out = Path(args.out or f"results/{args.paper}" + ("-quick" if args.quick else ""))
    outputs.check_dir(out, "--out", create=False)
    outputs.check_dir(args.docs, "--docs", create=False)
    kwargs = {}
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    if args.max_minutes is not None:
        if args.paper == "paper001":
            raise ValueError("--max-minutes is not an option of paper001; the per-trial budget is "
                             "budget.max_minutes in experiments/sweeps/paper001-architectures.yaml")
        if not args.max_minutes > 0:
            raise ValueError(f"--max-minutes must be positive, got {args.max_minutes}")
        kwargs["max_minutes"] = args.max_minutes
    docs = Path(args.docs) if args.docs else None
    if args.from_releases:
        if args.paper != "paper001" or args.quick or kwargs:
            raise ValueError("--from-releases is an option of paper001 alone, without --quick or --max-minutes")
        res = module.remeasure(out, workers=args.workers, docs=docs)
    else:
        res = module.reproduce(out, quick=args.quick, workers=args.workers, docs=docs, **kwargs)
    print(f"wrote {res['page']}")
    for f in res["figures"]:
        print(f"wrote {f}")
    return 1 if res["failed"] else 0
