"""The local backend of ``auv-mujoco sweep``: a pool of worker processes on this machine (no Ray).

Each trial attempt is one process (:func:`~auv_mujoco.train.sweep.trial.spawn`: forked from a server that imported
the worker's modules once, or ``python -m auv_mujoco.train.sweep.trial TRIAL_DIR``; output in
``TRIAL_DIR/trial.log``), at most ``workers`` at once. A process that ends without writing ``result.json`` died
(killed, out of memory): the trial is started again, continuing from its last checkpoint, up to ``retries`` times;
then it is recorded as failed. Ctrl-C stops the workers (each saves its checkpoint) and the sweep.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections import deque
from pathlib import Path

from auv_mujoco.train.rundir import atomic_write
from auv_mujoco.train.sweep.dirs import failed_result, read_attempts, read_result, steps_done, trial_dir
from auv_mujoco.train.sweep.workers import exit_text, spawn, stop

POLL_S = 0.2


def default_workers(n_trials: int) -> int:
    """Trials at once: one per CPU this process may use, at most one per trial."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:
        cpus = os.cpu_count() or 1
    return max(1, min(n_trials, cpus))


def _stop(running: dict) -> None:
    """Every worker gets one SIGINT (the runner saves its checkpoint), then SIGKILL after two minutes."""
    for proc, _ in running.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc, _ in running.values():
        stop(proc)


def _record_exit(proc: subprocess.Popen, trial, tdir: Path, progress, launch: int, retries: int) -> bool:
    """Record how the worker of ``trial`` (its ``launch``-th) ended; True when the trial is to be started again."""
    result = read_result(tdir)
    if result is not None:
        progress.set(trial.trial_id, "done" if result["status"] == "ok" else "failed", result)
        return False
    # no result.json: the worker died (killed, out of memory) -> again from the last checkpoint
    why = exit_text(proc.returncode)
    with open(tdir / "trial.log", "a") as f:
        f.write(f"[sweep] worker {proc.pid} died ({why}) on launch {launch}\n")
    if launch <= retries:
        progress.set(trial.trial_id, "retrying")
        return True
    result = failed_result(trial, f"worker died ({why}) {launch} times; retries exhausted", steps_done(tdir),
                           attempts=read_attempts(tdir) or launch)
    atomic_write(tdir / "result.json", json.dumps(result, indent=1))
    progress.set(trial.trial_id, "failed", result)
    return False


def run_local(trials, sweep_dir, progress, workers: int | None = None, retries: int = 2) -> None:
    """Run ``trials`` (unfinished, in schedule order) to completion; results land in their result.json."""
    sweep_dir = Path(sweep_dir).resolve()
    workers = workers or default_workers(len(trials))
    pending = deque(trials)
    running: dict[str, tuple[subprocess.Popen, object]] = {}
    launches: dict[str, int] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                t = pending.popleft()
                running[t.trial_id] = (spawn(trial_dir(sweep_dir, t.trial_id)), t)
                launches[t.trial_id] = launches.get(t.trial_id, 0) + 1
                progress.set(t.trial_id, "running")
            time.sleep(POLL_S)
            for tid, (proc, t) in list(running.items()):
                if proc.poll() is None:
                    continue
                del running[tid]
                if _record_exit(proc, t, trial_dir(sweep_dir, tid), progress, launches[tid], retries):
                    pending.appendleft(t)
    except BaseException:
        _stop(running)
        raise
