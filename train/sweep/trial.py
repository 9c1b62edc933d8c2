"""One trial of a sweep, the same on every backend: train (or resume) the run directory, evaluate it on the held-out
seeds and write ``result.json``. :func:`main` is every backend's worker, started by
:func:`~auv_mujoco.train.sweep.workers.spawn`: ``python -m auv_mujoco.train.sweep.trial TRIAL_DIR`` (Ray; the local
backend off Linux), or forked from a preloaded server (the local backend on Linux).

``TRIAL_DIR/trial.json`` says what to run (written by the sweep). The trial directory is an ordinary run directory;
when it already holds a checkpoint (a worker that died, a sweep that was stopped) training continues from there
(``auv-mujoco train --resume``). An exception is recorded in ``result.json`` (status ``failed``, the error, and the
traceback in ``error.txt``); Ctrl-C is not: the checkpoint is saved and the trial stays unfinished.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import sys
import time
import traceback
from pathlib import Path

from auv_mujoco.train.commands import shown_path
from auv_mujoco.train.rundir import RunDir, atomic_write
from auv_mujoco.train.sweep.dirs import (
    TRIAL_FILES,
    WORKER_MODULE,
    live_worker,
    process_start,
    read_attempts,
    steps_done,
)
from auv_mujoco.train.sweep.metrics import flatten_summary


def _train_argv(spec: dict, trial_dir: Path, resume: bool) -> list[str]:
    """The equivalent ``auv-mujoco train`` command (recorded in the run's command.txt)."""
    argv = ["auv-mujoco", "train"]
    if resume:
        argv += ["--resume", shown_path(trial_dir), "--timesteps", str(spec["timesteps"]), "--no-progress"]
        return argv + _wall_flags(spec)
    argv += [spec["task"], "--timesteps", str(spec["timesteps"]), "--no-progress"]
    argv += ["--algo", spec["algo"], "--seed", str(spec["seed"]), "--n-envs", str(spec["n_envs"]), "--out",
             shown_path(trial_dir)]
    if spec.get("config"):
        argv += ["--config", spec["config"]]
    if spec.get("arch"):
        argv += ["--arch", spec["arch"]]
    for item in spec["overrides"]:
        argv += ["--set", item]
    return argv + _wall_flags(spec)


def _wall_flags(spec: dict) -> list[str]:
    flags = [] if spec.get("max_minutes") is None else ["--max-minutes", str(spec["max_minutes"])]
    return flags + ([] if spec.get("min_timesteps") is None else ["--min-timesteps", str(spec["min_timesteps"])])


def _start_attempt(trial_dir: Path, spec: dict, wait_s: float) -> int:
    """Wait for an earlier attempt still saving its checkpoint, claim the trial (``worker.pid``) and count this
    attempt (``attempts.json``); return its number."""
    deadline = time.time() + wait_s
    while (pid := live_worker(trial_dir)) is not None:
        if time.time() > deadline:
            raise RuntimeError(f"trial {spec['trial_id']} is still running in process {pid}")
        time.sleep(0.5)
    (trial_dir / "result.json").unlink(missing_ok=True)
    atomic_write(trial_dir / "worker.pid", f"{os.getpid()} {socket.gethostname()} {process_start(os.getpid())}\n")
    attempts = (read_attempts(trial_dir) or 0) + 1
    atomic_write(trial_dir / "attempts.json", json.dumps(dict(attempts=attempts)))
    return attempts


def _train(spec: dict, trial_dir: Path, attempts: int, resume_from: int | None, log) -> None:
    """Train the trial to its budget: a new run (``resume_from`` None) or from its checkpoint at ``resume_from``
    steps (nothing to do when that is the budget)."""
    from auv_mujoco.train.runner import train

    if resume_from is not None and resume_from >= spec["timesteps"]:
        log(f"trial {spec['trial_id']}: trained ({resume_from} steps), evaluating")
    elif resume_from is not None:
        log(f"trial {spec['trial_id']}: resuming from the checkpoint at {resume_from} steps (attempt {attempts})")
        train(resume=str(trial_dir), timesteps=spec["timesteps"], progress="none",
              max_minutes=spec.get("max_minutes"), min_timesteps=spec.get("min_timesteps"),
              argv=_train_argv(spec, trial_dir, resume=True))
    else:
        log(f"trial {spec['trial_id']}: training {spec['timesteps']} steps (attempt {attempts})")
        train(spec["task"], algo=spec["algo"], config=spec.get("config"), arch=spec.get("arch"), seed=spec["seed"],
              n_envs=spec["n_envs"], timesteps=spec["timesteps"], out=str(trial_dir), overrides=spec["overrides"],
              progress="none", max_minutes=spec.get("max_minutes"), min_timesteps=spec.get("min_timesteps"),
              allow_files=TRIAL_FILES,
              argv=_train_argv(spec, trial_dir, resume=False))


def _evaluated_metrics(spec: dict, trial_dir: Path) -> dict:
    """The trained run on the held-out seeds (``eval.json``), as flat metric columns."""
    from auv_mujoco.train.evaluate import evaluate

    ev = spec["evaluation"]
    ev_out = evaluate(str(trial_dir), spec["task"], ev["episodes"], ev["seed_start"],
                      json_path=str(trial_dir / "eval.json"), task_kwargs=ev.get("task_kwargs"))
    return flatten_summary(ev_out["summary"])


def run_trial(trial_dir, log=print, wait_s: float = 300.0) -> dict:
    """Train and evaluate the trial in ``trial_dir``; write and return its ``result.json``. Must run in a main
    thread (the runner installs signal handlers): the backends call it through :func:`spawn`."""
    trial_dir = Path(trial_dir).resolve()
    spec = json.loads((trial_dir / "trial.json").read_text())
    attempts = _start_attempt(trial_dir, spec, wait_s)
    t0 = time.time()
    result = dict(trial_id=spec["trial_id"], setting=spec["setting"], setting_label=spec["setting_label"],
                  seed=spec["seed"], attempts=attempts, host=socket.gethostname())
    try:
        run = RunDir(trial_dir)
        result["resumed_from"] = run.steps_done() if run.is_run() else None
        _train(spec, trial_dir, attempts, result["resumed_from"], log)
        metrics = _evaluated_metrics(spec, trial_dir)
        result.update(status="ok", timesteps=run.steps_done(), metrics=metrics, error=None)
        (trial_dir / "error.txt").unlink(missing_ok=True)
    except Exception as exc:  # noqa: BLE001 - a failing trial is recorded, the sweep goes on
        result.update(status="failed", timesteps=steps_done(trial_dir), metrics={},
                      error=f"{type(exc).__name__}: {exc}".strip().replace("\n", " ")[:500])
        (trial_dir / "error.txt").write_text(traceback.format_exc())
    result.update(wall_s=round(time.time() - t0, 2), finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
    atomic_write(trial_dir / "result.json", json.dumps(result, indent=1))
    log(f"trial {spec['trial_id']}: {result['status']}" + (f" ({result['error']})" if result["error"] else ""))
    return result


def die_with_parent() -> None:
    """Linux: SIGINT (checkpoint, then exit) when the sweep process that started this worker dies."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGINT))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(f"usage: python -m {WORKER_MODULE} TRIAL_DIR", file=sys.stderr)
        return 2
    # a Ray worker blocks or ignores SIGINT/SIGTERM and its children inherit that: undo it, so that Ctrl-C, the
    # sweep's stop and the parent-death signal all make the runner save its checkpoint and leave
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent()
    try:
        result = run_trial(argv[0], log=lambda m: print(m, flush=True))
    except KeyboardInterrupt:  # stopped (Ctrl-C, the sweep, a dead parent): the checkpoint is on disk
        print(f"trial {Path(argv[0]).name}: stopped at {steps_done(argv[0])} steps (checkpoint saved); "
              f"the next attempt continues from there", flush=True)
        return 130
    return 0 if result["status"] == "ok" else 3


if __name__ == "__main__":
    sys.exit(main())
