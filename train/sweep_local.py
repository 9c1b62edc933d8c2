"""The local backend of ``auv-mujoco sweep``: a pool of worker processes on this machine (no Ray).

Each trial attempt is one process (``python -m auv_mujoco.train.sweep_trial TRIAL_DIR``, output in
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

POLL_S = 0.2


def default_workers(n_trials: int) -> int:
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:
        cpus = os.cpu_count() or 1
    return max(1, min(n_trials, cpus))


def _stop(running: dict) -> None:
    """Every worker gets one SIGINT (the runner saves its checkpoint), then SIGKILL after two minutes."""
    from auv_mujoco.train.sweep_trial import stop

    for proc, _ in running.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc, _ in running.values():
        stop(proc)


def run_local(trials, sweep_dir, progress, workers: int | None = None, retries: int = 2) -> None:
    """Run ``trials`` (unfinished, in schedule order) to completion; results land in their result.json."""
    from auv_mujoco.train.sweep import _atomic_write, read_result
    from auv_mujoco.train.sweep_trial import exit_text, spawn, steps_done

    sweep_dir = Path(sweep_dir).resolve()
    workers = workers or default_workers(len(trials))
    pending = deque(trials)
    running: dict[str, tuple[subprocess.Popen, object]] = {}
    launches: dict[str, int] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                t = pending.popleft()
                tdir = sweep_dir / "trials" / t.trial_id
                running[t.trial_id] = (spawn(tdir), t)
                launches[t.trial_id] = launches.get(t.trial_id, 0) + 1
                progress.set(t.trial_id, "running")
            time.sleep(POLL_S)
            for tid, (proc, t) in list(running.items()):
                rc = proc.poll()
                if rc is None:
                    continue
                del running[tid]
                tdir = sweep_dir / "trials" / tid
                result = read_result(tdir)
                if result is not None:
                    progress.set(tid, "done" if result["status"] == "ok" else "failed", result)
                    continue
                # no result.json: the worker died (killed, out of memory) -> again from the last checkpoint
                why = exit_text(rc)
                with open(tdir / "trial.log", "a") as f:
                    f.write(f"[sweep] worker {proc.pid} died ({why}) on launch {launches[tid]}\n")
                if launches[tid] <= retries:
                    pending.appendleft(t)
                    progress.set(tid, "retrying")
                    continue
                try:
                    attempts = int(json.loads((tdir / "attempts.json").read_text())["attempts"])
                except (OSError, ValueError, KeyError):
                    attempts = launches[tid]
                result = dict(trial_id=tid, setting=t.spec["setting"], setting_label=t.spec["setting_label"],
                              seed=t.seed, status="failed", metrics={}, attempts=attempts, timesteps=steps_done(tdir),
                              error=f"worker died ({why}) {launches[tid]} times; retries exhausted")
                _atomic_write(tdir / "result.json", json.dumps(result, indent=1))
                progress.set(tid, "failed", result)
    except BaseException:
        _stop(running)
        raise
