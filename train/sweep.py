"""``auv-mujoco sweep SWEEP.yaml``: a grid of training runs (settings x seeds), each evaluated on held-out seeds.

A sweep file (YAML) names the task, the algorithm and its configuration, what to vary and the budget::

    name: paper001-architectures
    task: seafloor_following/paper
    algo: ddpg
    config: paper001-ddpg          # named configuration or a YAML file (relative to the sweep file)
    set: {eval_freq: 6000}         # --set overrides for every trial (dotted keys for nested ones)
    grid:                          # cartesian product: "arch" or any --set key
      arch: [64-64, 400-300, 256-256, 100-50-25]
    settings: []                   # optional explicit list of settings (mappings), crossed with the grid
    seeds: [0, 1, 2, 3, 4]         # or {start: 0, count: 5}
    budget: {timesteps: 300000, max_minutes: null, n_envs: 1}
    evaluation: {episodes: 10, seed_start: 100000}   # held-out seeds seed_start .. seed_start + episodes - 1
                                   # (optional task_kwargs: the evaluation task's arguments, e.g. {time_limit: 60})
    metric: return                 # ranks the trials ("best so far"); a key of evaluate()'s summary
    mode: max
    report: {metrics: [return, altitude_error_mse]}  # summarised per setting and plotted
    retries: 2                     # restarts from the last checkpoint of a trial whose worker died
    resources: {cpus: 1}           # CPUs per trial (Ray)
    quick: {budget: {timesteps: 300}, evaluation: {episodes: 1}, set: {task_kwargs.time_limit: 20}}

Every trial is an ordinary run directory (``auv-mujoco train``'s layout) ``SWEEP_DIR/trials/<trial id>/`` with
``trial.json`` (what to run), ``result.json`` (what came out, written by the trial itself) and ``eval.json``.
The trial id is a function of the setting and the seed only, so the table (``results.csv``, ``results.md``,
``summary.csv``) and the plots (``plots/<metric>.png``), built from the ``result.json`` files, are the same
whichever backend ran the trials: ``local`` (a pool of worker processes on this machine, no Ray needed) or
``ray`` (Ray Tune on a running cluster). Re-running a sweep skips the trials that finished; a trial whose worker
died is restarted from its last checkpoint (``auv-mujoco train --resume``); a trial that raises records its
error in the table and the others go on.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

TOP_KEYS = ("name", "task", "algo", "config", "set", "grid", "settings", "seeds", "budget", "evaluation", "metric",
            "mode", "report", "retries", "resources", "quick")
BUDGET_KEYS = ("timesteps", "max_minutes", "n_envs")
EVAL_KEYS = ("episodes", "seed_start", "task_kwargs")
REPORT_KEYS = ("metrics",)
RESOURCE_KEYS = ("cpus",)
QUICK_KEYS = ("set", "budget", "evaluation", "seeds")
BACKENDS = ("local", "ray")
# --quick when the sweep file has no "quick" section: a few hundred steps, short episodes, one evaluation episode.
QUICK_DEFAULT = {"budget": {"timesteps": 300, "max_minutes": None},
                 "evaluation": {"episodes": 1},
                 "set": {"task_kwargs.time_limit": 20, "eval_episodes": 1}}
_QUICK_OFF_POLICY = {"learning_starts": 50}
_QUICK_PPO = {"n_steps": 64, "batch_size": 32}
# The runner's own evaluation environment (best-model selection) starts at this offset from the seed.
RUNNER_EVAL_SEED_OFFSET = 10_000


@dataclass
class Trial:
    """One run of the sweep: a setting (the varied keys and their values) and a seed."""

    trial_id: str
    setting: dict
    setting_label: str
    seed: int
    spec: dict = field(repr=False)  # what trial.json holds


@dataclass
class Sweep:
    name: str
    source: str
    spec: dict  # the resolved sweep file (after --quick)
    trials: list[Trial]
    varied: list[str]  # the keys that vary, in order
    quick: bool = False

    @property
    def metric(self) -> str:
        return self.spec["metric"]

    @property
    def mode(self) -> str:
        return self.spec["mode"]

    def report_metrics(self) -> list[str]:
        return list(self.spec["report"]["metrics"])


# ------------------------------------------------------------------------------------------------ the sweep file
def _check_keys(section: dict, valid, where: str) -> None:
    if not isinstance(section, dict):
        raise ValueError(f"{where} must be a mapping, got {type(section).__name__}")
    bad = sorted(str(k) for k in set(section) - set(valid))
    if bad:
        raise ValueError(f"unknown key(s) {bad} in {where}; valid: {', '.join(valid)}")


def _override_text(value) -> str:
    """A YAML value as the text of ``--set key=value`` (the runner parses it back with ``yaml.safe_load``)."""
    if isinstance(value, str):
        return value
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9).strip()
    return text[:-3].strip() if text.endswith("...") else text


def _set_items(section, where: str) -> dict:
    """``set`` as a mapping ``{key: value}`` (also accepts a list of ``key=value`` strings)."""
    if section is None:
        return {}
    if isinstance(section, list):
        out = {}
        for item in section:
            if not isinstance(item, str) or "=" not in item:
                raise ValueError(f"{where}: expected key=value, got {item!r}")
            key, text = item.split("=", 1)
            out[key.strip()] = yaml.safe_load(text)
        return out
    if not isinstance(section, dict):
        raise ValueError(f"{where} must be a mapping of key: value")
    return {str(k): v for k, v in section.items()}


def _seeds(value, where="seeds") -> list[int]:
    if isinstance(value, dict):
        _check_keys(value, ("start", "count"), where)
        value = list(range(int(value.get("start", 0)), int(value.get("start", 0)) + int(value.get("count", 0))))
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where} is empty: give a list of seeds, e.g. [0, 1, 2] or {{start: 0, count: 3}}")
    if not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value):
        raise ValueError(f"{where} must be non-negative integers, got {value}")
    if len(set(value)) != len(value):
        raise ValueError(f"{where} has duplicates: {value}")
    return list(value)


def _label_value(value) -> str:
    return _override_text(value)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=+-]+", "-", text).strip("-") or "x"


def trial_id(setting: dict, seed: int) -> str:
    """Deterministic directory name of a trial: ``key=value_..._s<seed>`` (a hash where that is not enough)."""
    label = "_".join(f"{k}={_label_value(v)}" for k, v in setting.items()) or "base"
    slug = _slug(label)
    canonical = json.dumps([sorted((k, _label_value(v)) for k, v in setting.items()), seed])
    if slug != label or len(slug) > 100:
        slug = f"{slug[:80]}-{hashlib.sha1(canonical.encode()).hexdigest()[:8]}"
    return f"{slug}_s{seed}"


def _merge_quick(spec: dict, quick: dict, algo: str, valid_cfg_keys) -> dict:
    out = copy.deepcopy(spec)
    for key in ("budget", "evaluation"):
        out[key] = dict(out.get(key) or {}) | (quick.get(key) or {})
    extra = {}
    if quick is QUICK_DEFAULT:
        if "learning_starts" in valid_cfg_keys:
            extra.update(_QUICK_OFF_POLICY)
        if algo == "ppo":
            extra.update(_QUICK_PPO)
    out["set"] = _set_items(out.get("set"), "set") | _set_items(quick.get("set"), "quick.set") | extra
    if "seeds" in quick:
        out["seeds"] = quick["seeds"]
    return out


def load_sweep(path, quick: bool = False) -> Sweep:
    """Read and validate a sweep file; every error names what is wrong and nothing is launched or written."""
    from auv_mujoco.train import config as cfgmod
    from auv_mujoco.train.tasks import check_task_kwargs, task_name

    path = Path(path)
    if not path.exists():
        raise ValueError(f"sweep file '{path}' does not exist")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"sweep file '{path}' is not valid YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise ValueError(f"sweep file '{path}' must be a mapping of {', '.join(TOP_KEYS)}")
    _check_keys(raw, TOP_KEYS, f"sweep file '{path}'")
    for key in ("task", "algo"):
        if key not in raw:
            raise ValueError(f"sweep file '{path}' lacks '{key}'")
    task = task_name(str(raw["task"]))  # ValueError listing the valid tasks
    algo = str(raw["algo"])
    valid_cfg_keys = cfgmod.valid_keys(algo)  # ValueError listing the algorithms
    for key, valid in (("budget", BUDGET_KEYS), ("evaluation", EVAL_KEYS), ("report", REPORT_KEYS),
                       ("resources", RESOURCE_KEYS), ("quick", QUICK_KEYS)):
        if raw.get(key) is not None:
            _check_keys(raw[key], valid, key)
    if isinstance(raw.get("quick"), dict):
        for key, valid in (("budget", BUDGET_KEYS), ("evaluation", EVAL_KEYS)):
            if raw["quick"].get(key) is not None:
                _check_keys(raw["quick"][key], valid, f"quick.{key}")
    spec = dict(raw)
    if quick:
        spec = _merge_quick(spec, raw.get("quick") or QUICK_DEFAULT, algo, valid_cfg_keys)
    config = spec.get("config")
    if config is not None and Path(str(config)).suffix in (".yml", ".yaml") and not Path(str(config)).is_absolute():
        beside = path.parent / str(config)
        if beside.exists():
            config = str(beside.resolve())
    fixed = _set_items(spec.get("set"), "set")
    fixed_arch = fixed.pop("arch", None)  # "arch" under set: the architecture of every trial

    # what varies: grid (cartesian product) crossed with the explicit settings
    grid = spec.get("grid")
    if grid is not None:
        if not isinstance(grid, dict):
            raise ValueError("grid must be a mapping of key: [values]")
        if not grid:
            raise ValueError("grid is empty: give at least one key with a list of values (or leave grid out to "
                             "vary only the seeds)")
        for key, values in grid.items():
            if not isinstance(values, list):
                raise ValueError(f"grid key '{key}' must be a list of values, got {values!r}")
            if not values:
                raise ValueError(f"grid key '{key}' is empty: give at least one value")
    settings_list = spec.get("settings")
    if settings_list is not None:
        if not isinstance(settings_list, list) or not all(isinstance(s, dict) for s in settings_list):
            raise ValueError("settings must be a list of mappings (key: value)")
        if not settings_list:
            raise ValueError("settings is empty: give at least one setting (or leave settings out)")
    grid = {str(k): v for k, v in (grid or {}).items()}
    explicit = [{str(k): v for k, v in s.items()} for s in (settings_list or [{}])]
    both = sorted(set(grid) & {k for s in explicit for k in s})
    if both:
        raise ValueError(f"key(s) {both} are in both grid and settings")
    for key in list(grid) + [k for s in explicit for k in s]:
        if key in ("seed", "seeds"):
            raise ValueError(f"'{key}' cannot be varied in grid or settings: list the seeds under 'seeds'")
    settings = []
    for s in explicit:
        for combo in itertools.product(*grid.values()):
            settings.append(s | dict(zip(grid, combo)))
    varied = []
    for s in settings:
        varied += [k for k in s if k not in varied]

    seeds = _seeds(spec.get("seeds", [0]))
    budget = dict(timesteps=None, max_minutes=None, n_envs=1) | (spec.get("budget") or {})
    if budget["timesteps"] is not None and (not isinstance(budget["timesteps"], int) or budget["timesteps"] <= 0):
        raise ValueError(f"budget.timesteps must be a positive integer, got {budget['timesteps']!r}")
    if not isinstance(budget["n_envs"], int) or budget["n_envs"] < 1:
        raise ValueError(f"budget.n_envs must be a positive integer, got {budget['n_envs']!r}")
    evaluation = dict(episodes=10, seed_start=100_000) | (spec.get("evaluation") or {})
    if not isinstance(evaluation["episodes"], int) or evaluation["episodes"] < 1:
        raise ValueError(f"evaluation.episodes must be a positive integer, got {evaluation['episodes']!r}")
    if not isinstance(evaluation["seed_start"], int) or evaluation["seed_start"] < 0:
        raise ValueError(f"evaluation.seed_start must be a non-negative integer, got {evaluation['seed_start']!r}")
    check_task_kwargs(task, evaluation.get("task_kwargs"), "evaluation.task_kwargs")
    held_out = set(range(int(evaluation["seed_start"]), int(evaluation["seed_start"]) + evaluation["episodes"]))
    used = {s + i + off for s in seeds for i in range(budget["n_envs"]) for off in (0, RUNNER_EVAL_SEED_OFFSET)}
    if held_out & used:
        raise ValueError(f"evaluation seeds {min(held_out)}..{max(held_out)} overlap the training seeds "
                         f"{sorted(held_out & used)[:5]}: move evaluation.seed_start")
    mode = spec.get("mode", "max")
    if mode not in ("max", "min"):
        raise ValueError(f"mode must be max or min, got {mode!r}")
    metric = str(spec.get("metric", "return"))
    report = dict(metrics=[metric]) | (spec.get("report") or {})
    if not isinstance(report["metrics"], list) or not report["metrics"]:
        raise ValueError("report.metrics must be a non-empty list of metric names")
    if metric not in report["metrics"]:
        report["metrics"] = [metric] + list(report["metrics"])
    retries = spec.get("retries", 2)
    if not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be a non-negative integer, got {retries!r}")
    resources = dict(cpus=budget["n_envs"]) | (spec.get("resources") or {})
    if not isinstance(resources["cpus"], (int, float)) or resources["cpus"] <= 0:
        raise ValueError(f"resources.cpus must be positive, got {resources['cpus']!r}")
    name = str(spec.get("name") or path.stem)
    if _slug(name) != name:
        raise ValueError(f"name '{name}' must be a plain directory name (letters, digits, . _ = + -)")

    trials, ids = [], set()
    for setting in settings:
        arch = setting.get("arch", fixed_arch)
        overrides = [f"{k}={_override_text(v)}" for k, v in fixed.items()]
        overrides += [f"{k}={_override_text(v)}" for k, v in setting.items() if k != "arch"]
        label = ", ".join(f"{k}={_label_value(v)}" for k, v in setting.items()) or "base"
        try:  # unknown keys, bad values of named keys, bad architectures: before anything runs
            resolved = cfgmod.resolve(algo, task, config, None if arch is None else _override_text(arch), overrides)
        except ValueError as exc:
            raise ValueError(f"setting '{label}': {exc}") from None
        for seed in seeds:
            tid = trial_id(setting, seed)
            if tid in ids:
                raise ValueError(f"two trials have the id '{tid}': make the settings differ")
            ids.add(tid)
            tspec = dict(trial_id=tid, sweep=name, setting={k: _label_value(v) for k, v in setting.items()},
                         setting_label=label, seed=seed, task=task, algo=algo, config=config,
                         arch=None if arch is None else _override_text(arch), overrides=overrides,
                         timesteps=int(budget["timesteps"] or resolved["n_timesteps"]),
                         max_minutes=budget["max_minutes"], n_envs=budget["n_envs"],
                         evaluation=dict(episodes=evaluation["episodes"], seed_start=int(evaluation["seed_start"]),
                                         task_kwargs=dict(evaluation.get("task_kwargs") or {})))
            trials.append(Trial(tid, dict(setting), label, seed, tspec))
    resolved_spec = dict(name=name, task=task, algo=algo, config=config,
                         set=fixed | ({} if fixed_arch is None else {"arch": _label_value(fixed_arch)}),
                         grid={k: [_label_value(v) for v in vs] for k, vs in grid.items()},
                         settings=[{k: _label_value(v) for k, v in s.items()} for s in (settings_list or [])],
                         seeds=seeds, budget=budget, evaluation=evaluation, metric=metric, mode=mode,
                         report=report, retries=retries, resources=resources)
    return Sweep(name, str(path), resolved_spec, trials, varied, quick)


def schedule_order(sweep: Sweep) -> list[Trial]:
    """Seed-major: every setting gets its first seed before any gets its second (early partial spreads)."""
    return sorted(sweep.trials, key=lambda t: (sweep.spec["seeds"].index(t.seed), sweep.trials.index(t)))


# ---------------------------------------------------------------------------------------------- the sweep dir
def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_result(trial_dir: Path) -> dict | None:
    try:
        return json.loads((Path(trial_dir) / "result.json").read_text())
    except (OSError, ValueError):
        return None


def prepare(sweep: Sweep, sweep_dir: Path) -> tuple[list[Trial], list[Trial]]:
    """Write sweep.yaml and each trial.json; return (to run, finished). A trial directory made by a different
    sweep file (other budget, evaluation, configuration) is an error, never silently mixed."""
    from auv_mujoco.train.sweep_trial import live_worker

    sweep_dir = Path(sweep_dir)
    conflicts, todo, finished = [], [], []
    for t in sweep.trials:
        tdir = sweep_dir / "trials" / t.trial_id
        old = tdir / "trial.json"
        if old.exists():
            prev = json.loads(old.read_text())
            diff = sorted(k for k in set(prev) | set(t.spec) if prev.get(k) != t.spec.get(k))
            if diff:
                conflicts.append(f"{t.trial_id} ({', '.join(diff)})")
    if conflicts:
        raise ValueError(f"'{sweep_dir}' holds trials of a different sweep: {'; '.join(conflicts[:3])}; use --out "
                         f"for another sweep directory")
    for t in sweep.trials:
        tdir = sweep_dir / "trials" / t.trial_id
        pid = live_worker(tdir) if tdir.exists() else None
        if pid is not None:
            raise ValueError(f"trial {t.trial_id} is still running in process {pid} (an earlier sweep); "
                             f"stop it or let it finish first")
    _atomic_write(sweep_dir / "sweep.yaml", yaml.safe_dump(dict(sweep.spec, source=sweep.source, quick=sweep.quick),
                                                           sort_keys=False))
    for t in sweep.trials:
        tdir = sweep_dir / "trials" / t.trial_id
        tdir.mkdir(parents=True, exist_ok=True)
        if not (tdir / "trial.json").exists():
            _atomic_write(tdir / "trial.json", json.dumps(t.spec, indent=1))
        res = read_result(tdir)
        (finished if res is not None and res.get("status") == "ok" else todo).append(t)
    order = {t.trial_id: i for i, t in enumerate(schedule_order(sweep))}
    todo.sort(key=lambda t: order[t.trial_id])
    return todo, finished


# ---------------------------------------------------------------------------------------------------- progress
class Progress:
    """Trials done / running / failed / pending and the best so far: one line on each change, and
    ``progress.json`` in the sweep directory."""

    def __init__(self, sweep: Sweep, sweep_dir: Path, backend: str, stream=None, quiet=False):
        self.sweep, self.dir, self.backend = sweep, Path(sweep_dir), backend
        self.stream = stream or sys.stdout
        self.quiet = quiet
        self.state = {t.trial_id: "pending" for t in sweep.trials}
        self.values: dict[str, float] = {}
        self.started = time.time()
        self._last = None

    def set(self, tid: str, state: str, result: dict | None = None) -> None:
        self.state[tid] = state
        if result is not None and result.get("status") == "ok":
            v = (result.get("metrics") or {}).get(self.sweep.metric)
            if isinstance(v, (int, float)):
                self.values[tid] = float(v)
        self.show()

    def counts(self) -> dict:
        c = dict(done=0, running=0, failed=0, pending=0, retrying=0)
        for s in self.state.values():
            c[s] = c.get(s, 0) + 1
        return c

    def best(self):
        if not self.values:
            return None
        pick = max if self.sweep.mode == "max" else min
        tid = pick(self.values, key=lambda k: self.values[k])
        return tid, self.values[tid]

    def line(self) -> str:
        c = self.counts()
        text = (f"sweep {self.sweep.name}: {c['done']}/{len(self.state)} done, {c['running']} running, "
                f"{c['failed']} failed, {c['pending'] + c['retrying']} pending")
        if c["retrying"]:
            text += f" ({c['retrying']} to retry)"
        b = self.best()
        if b is not None:
            text += f" | best {self.sweep.metric} {b[1]:.4g} ({b[0]})"
        return text

    def show(self) -> None:
        text = self.line()
        if text == self._last:
            return
        self._last = text
        if not self.quiet:
            print(f"[{time.time() - self.started:6.0f} s] {text}", file=self.stream, flush=True)
        b = self.best()
        _atomic_write(self.dir / "progress.json", json.dumps(dict(
            backend=self.backend, counts=self.counts(), total=len(self.state), states=self.state,
            metric=self.sweep.metric, mode=self.sweep.mode, best=None if b is None else dict(trial=b[0], value=b[1]),
            elapsed_s=round(time.time() - self.started, 1)), indent=1))


# --------------------------------------------------------------------------------------------------- running
def default_dir(sweep: Sweep) -> Path:
    return Path("sweeps") / (f"{sweep.name}-quick" if sweep.quick else sweep.name)


def run_sweep(path, backend: str = "local", address: str | None = None, out=None, quick: bool = False,
              workers: int | None = None, retries: int | None = None, quiet: bool = False, stream=None) -> dict:
    """Run (or continue) a sweep and write its table and plots; returns ``{"dir", "rows", "failed", ...}``."""
    from auv_mujoco.train import sweep_report

    if backend not in BACKENDS:
        raise ValueError(f"unknown backend '{backend}'; valid: {', '.join(BACKENDS)}")
    sweep = load_sweep(path, quick=quick)
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if backend == "local" and address is not None:
        raise ValueError("--address is for --backend ray (the local backend runs on this machine)")
    if backend == "ray":  # fail before writing anything when Ray is missing
        from auv_mujoco.train import sweep_ray

        sweep_ray.require_ray()
    sweep_dir = Path(out) if out else default_dir(sweep)
    retries = sweep.spec["retries"] if retries is None else retries
    todo, finished = prepare(sweep, sweep_dir)
    progress = Progress(sweep, sweep_dir, backend, stream=stream, quiet=quiet)
    for t in finished:
        progress.state[t.trial_id] = "done"
        res = read_result(sweep_dir / "trials" / t.trial_id)
        v = (res.get("metrics") or {}).get(sweep.metric)
        if isinstance(v, (int, float)):
            progress.values[t.trial_id] = float(v)
    if not quiet:
        print(f"sweep {sweep.name}: {len(sweep.trials)} trials in {sweep_dir} ({len(finished)} finished, skipped; "
              f"{len(todo)} to run on the {backend} backend)", file=progress.stream, flush=True)
    progress.show()
    t0 = time.time()
    try:
        if todo and backend == "local":
            from auv_mujoco.train import sweep_local

            sweep_local.run_local(todo, sweep_dir, progress, workers=workers, retries=retries)
        elif todo:
            sweep_ray.run_ray(todo, sweep_dir, progress, address=address, workers=workers, retries=retries,
                              cpus=sweep.spec["resources"]["cpus"])
    except KeyboardInterrupt:  # the workers saved their checkpoints: leave the table of what finished
        sweep_report.build(sweep, sweep_dir)
        raise
    report = sweep_report.build(sweep, sweep_dir)
    report.update(dir=sweep_dir, ran=len(todo), skipped=len(finished), wall_s=time.time() - t0)
    return report


# --------------------------------------------------------------------------------------------------------- CLI
def add_parser(subparsers):
    p = subparsers.add_parser("sweep", help="a grid of training runs (settings x seeds) on this machine or Ray",
                              description=__doc__.split("\n\n")[0])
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


def run(args) -> int:
    if args.dry_run:
        sweep = load_sweep(args.sweep_file, quick=args.quick)
        sweep_dir = Path(args.out) if args.out else default_dir(sweep)
        print(f"sweep {sweep.name}: {len(sweep.trials)} trials ({len(sweep.trials) // len(sweep.spec['seeds'])} "
              f"settings x {len(sweep.spec['seeds'])} seeds), task {sweep.spec['task']}, {sweep.spec['algo']}, "
              f"{sweep.trials[0].spec['timesteps']} steps each, evaluation {sweep.spec['evaluation']['episodes']} "
              f"episode(s) from seed {sweep.spec['evaluation']['seed_start']}; directory {sweep_dir}")
        for t in schedule_order(sweep):
            print(f"  {t.trial_id}")
        return 0
    try:
        report = run_sweep(args.sweep_file, backend=args.backend, address=args.address, out=args.out,
                           quick=args.quick, workers=args.workers, retries=args.retries)
    except KeyboardInterrupt:
        print("sweep interrupted: the trials saved their checkpoints; run the same command again to continue",
              file=sys.stderr)
        return 130
    from auv_mujoco.train import sweep_report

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


if __name__ == "__main__":
    sys.exit(main())
