"""The sweep directory: ``sweep.yaml``, ``trials/<trial id>/`` (``trial.json``, ``result.json``, the worker's PID)
and the checks before a sweep (re)starts in it: trials of another sweep file, workers still running."""

from __future__ import annotations

import json
import os
from pathlib import Path

import yaml

from auv_mujoco.train.rundir import RunDir, atomic_write
from auv_mujoco.train.sweep.expansion import Sweep, Trial, schedule_order

#: The trial worker, run as ``python -m WORKER_MODULE TRIAL_DIR`` (also how an older sweep's live worker is
#: recognised) or forked (:mod:`auv_mujoco.train.sweep.workers`).
WORKER_MODULE = "auv_mujoco.train.sweep.trial"
#: Files a sweep keeps in a trial directory besides the run's own.
TRIAL_FILES = ("trial.json", "trial.log", "attempts.json", "worker.pid", "result.json", "error.txt", "eval.json")


def default_dir(sweep: Sweep) -> Path:
    return Path("sweeps") / (f"{sweep.name}-quick" if sweep.quick else sweep.name)


def trial_dir(sweep_dir, trial_id: str) -> Path:
    return Path(sweep_dir) / "trials" / trial_id


def read_result(trial_dir: Path) -> dict | None:
    """The trial's ``result.json``; ``None`` while it has none (or an unreadable one)."""
    try:
        return json.loads((Path(trial_dir) / "result.json").read_text())
    except (OSError, ValueError):
        return None


def read_attempts(trial_dir: Path) -> int | None:
    """How many times a worker started the trial (``attempts.json``); ``None`` before the first."""
    try:
        return int(json.loads((Path(trial_dir) / "attempts.json").read_text())["attempts"])
    except (OSError, ValueError, KeyError):
        return None


def steps_done(trial_dir) -> int | None:
    """The steps of the trial's checkpoint; None when its checkpoints do not read (a damaged trial fails alone)."""
    try:
        return RunDir(trial_dir).steps_done()
    except ValueError:
        return None


def failed_result(trial: Trial, error: str, timesteps: int | None, **extra) -> dict:
    """The ``result.json`` of a trial whose worker never wrote one (``extra``: e.g. ``attempts``)."""
    return dict(trial_id=trial.trial_id, setting=trial.spec["setting"], setting_label=trial.spec["setting_label"],
                seed=trial.seed, status="failed", metrics={}, **extra, timesteps=timesteps, error=error)


def process_start(pid: int) -> str:
    """When process ``pid`` started (clock ticks since boot, /proc/PID/stat), "-" where that cannot be read or the
    process has ended (a zombie): with the PID, it names one live process (a PID is reused, the pair is not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        fields = stat[stat.rindex(")") + 2:].split()
    except (OSError, ValueError):
        return "-"
    return "-" if len(fields) < 20 or fields[0] in ("Z", "X") else fields[19]


def live_worker(trial_dir: Path) -> int | None:
    """PID of another trial process still running on this trial directory (on this machine), or None: the one that
    wrote ``worker.pid``, if that process (PID and start time) is alive; a file without the start time (an older
    sweep's) by the worker's command line."""
    try:
        fields = (Path(trial_dir) / "worker.pid").read_text().split()
        pid = int(fields[0])
        if pid == os.getpid():
            return None
        if len(fields) >= 3 and fields[2] != "-":
            return pid if process_start(pid) == fields[2] else None
        args = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except (OSError, ValueError, IndexError):
        return None
    args = [a for a in args if a]
    if WORKER_MODULE not in args or Path(args[-1]).resolve() != Path(trial_dir).resolve():
        return None
    return pid


def _check_same_sweep(sweep: Sweep, sweep_dir: Path) -> None:
    """ValueError where a trial directory holds a ``trial.json`` that differs from this sweep's."""
    conflicts = []
    for t in sweep.trials:
        old = trial_dir(sweep_dir, t.trial_id) / "trial.json"
        if old.exists():
            prev = json.loads(old.read_text())
            diff = sorted(k for k in set(prev) | set(t.spec) if prev.get(k) != t.spec.get(k))
            if diff:
                conflicts.append(f"{t.trial_id} ({', '.join(diff)})")
    if conflicts:
        raise ValueError(f"'{sweep_dir}' holds trials of a different sweep: {'; '.join(conflicts[:3])}; use --out "
                         f"for another sweep directory")


def _check_no_live_worker(sweep: Sweep, sweep_dir: Path) -> None:
    for t in sweep.trials:
        tdir = trial_dir(sweep_dir, t.trial_id)
        pid = live_worker(tdir) if tdir.exists() else None
        if pid is not None:
            raise ValueError(f"trial {t.trial_id} is still running in process {pid} (an earlier sweep); "
                             f"stop it or let it finish first")


def prepare(sweep: Sweep, sweep_dir: Path) -> tuple[list[Trial], list[Trial]]:
    """Write sweep.yaml and each trial.json; return (to run, finished). A trial directory made by a different
    sweep file (other budget, evaluation, configuration) is an error, never silently mixed."""
    sweep_dir = Path(sweep_dir)
    _check_same_sweep(sweep, sweep_dir)
    _check_no_live_worker(sweep, sweep_dir)
    atomic_write(sweep_dir / "sweep.yaml", yaml.safe_dump(dict(sweep.spec, source=sweep.source, quick=sweep.quick),
                                                           sort_keys=False))
    todo, finished = [], []
    for t in sweep.trials:
        tdir = trial_dir(sweep_dir, t.trial_id)
        tdir.mkdir(parents=True, exist_ok=True)
        if not (tdir / "trial.json").exists():
            atomic_write(tdir / "trial.json", json.dumps(t.spec, indent=1))
        res = read_result(tdir)
        (finished if res is not None and res.get("status") == "ok" else todo).append(t)
    order = {t.trial_id: i for i, t in enumerate(schedule_order(sweep))}
    todo.sort(key=lambda t: order[t.trial_id])
    return todo, finished
