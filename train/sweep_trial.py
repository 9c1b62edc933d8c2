"""One trial of a sweep, the same on every backend: train (or resume) the run directory, evaluate it on the held-out
seeds and write ``result.json``. ``python -m auv_mujoco.train.sweep_trial TRIAL_DIR`` is the local backend's worker.

``TRIAL_DIR/trial.json`` says what to run (written by the sweep). The trial directory is an ordinary run directory;
when it already holds ``checkpoints/latest.zip`` (a worker that died, a sweep that was stopped) training continues
from there (``auv-mujoco train --resume``). An exception is recorded in ``result.json`` (status ``failed``, the
error, and the traceback in ``error.txt``); Ctrl-C is not: the checkpoint is saved and the trial stays unfinished.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import traceback
from pathlib import Path


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def flatten_summary(summary: dict) -> dict:
    """evaluate()'s summary as flat columns: ``metric`` (mean over episodes), ``metric_std``, ``*_rate``."""
    out = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            out[key] = float(value["mean"])
            out[f"{key}_std"] = float(value["std"])
        else:
            out[key] = float(value)
    return out


def steps_done(trial_dir: Path) -> int:
    """Environment steps of the run's latest checkpoint (0 before the first)."""
    try:
        return int(json.loads((trial_dir / "checkpoints" / "state.json").read_text())["num_timesteps"])
    except (OSError, ValueError, KeyError):
        return 0


def _train_argv(spec: dict, trial_dir: Path, resume: bool) -> list[str]:
    """The equivalent ``auv-mujoco train`` command (recorded in the run's command.txt)."""
    argv = ["auv-mujoco", "train", spec["task"], "--timesteps", str(spec["timesteps"]), "--no-progress"]
    if resume:
        return argv + ["--resume", str(trial_dir)]
    argv += ["--algo", spec["algo"], "--seed", str(spec["seed"]), "--n-envs", str(spec["n_envs"]), "--out",
             str(trial_dir)]
    if spec.get("config"):
        argv += ["--config", spec["config"]]
    if spec.get("arch"):
        argv += ["--arch", spec["arch"]]
    for item in spec["overrides"]:
        argv += ["--set", item]
    if spec.get("max_minutes") is not None:
        argv += ["--max-minutes", str(spec["max_minutes"])]
    return argv


def live_worker(trial_dir: Path) -> int | None:
    """PID of another trial process still running on this trial directory (on this machine), or None."""
    try:
        pid = int((Path(trial_dir) / "worker.pid").read_text().split()[0])
        args = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except (OSError, ValueError, IndexError):
        return None
    args = [a for a in args if a]
    if pid == os.getpid() or "auv_mujoco.train.sweep_trial" not in args or \
            Path(args[-1]).resolve() != Path(trial_dir).resolve():
        return None
    return pid


def spawn(trial_dir) -> subprocess.Popen:
    """Start ``python -m auv_mujoco.train.sweep_trial TRIAL_DIR`` (output appended to ``trial.log``), in its own
    session so that a terminal's Ctrl-C reaches it only through the sweep, once."""
    trial_dir = Path(trial_dir)
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"),
               MKL_NUM_THREADS=os.environ.get("MKL_NUM_THREADS", "1"))
    with open(trial_dir / "trial.log", "ab") as log:
        return subprocess.Popen([sys.executable, "-m", "auv_mujoco.train.sweep_trial", str(trial_dir)], stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, start_new_session=True)


def stop(proc: subprocess.Popen, timeout_s: float = 120.0) -> None:
    """SIGINT (the runner stops at the next step and saves its checkpoint), then SIGKILL after ``timeout_s``."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def exit_text(rc: int) -> str:
    if rc < 0:
        try:
            return f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return f"exit code {rc}"


def run_trial(trial_dir, log=print, wait_s: float = 300.0) -> dict:
    """Train and evaluate the trial in ``trial_dir``; write and return its ``result.json``. Must run in a main
    thread (the runner installs signal handlers): the backends call it through :func:`spawn`."""
    trial_dir = Path(trial_dir).resolve()
    spec = json.loads((trial_dir / "trial.json").read_text())
    deadline = time.time() + wait_s
    while (pid := live_worker(trial_dir)) is not None:  # an earlier attempt still saving its checkpoint
        if time.time() > deadline:
            raise RuntimeError(f"trial {spec['trial_id']} is still running in process {pid}")
        time.sleep(0.5)
    (trial_dir / "result.json").unlink(missing_ok=True)
    _atomic_write(trial_dir / "worker.pid", f"{os.getpid()} {socket.gethostname()}\n")
    try:
        attempts = int(json.loads((trial_dir / "attempts.json").read_text())["attempts"]) + 1
    except (OSError, ValueError, KeyError):
        attempts = 1
    _atomic_write(trial_dir / "attempts.json", json.dumps(dict(attempts=attempts)))
    t0 = time.time()
    result = dict(trial_id=spec["trial_id"], setting=spec["setting"], setting_label=spec["setting_label"],
                  seed=spec["seed"], attempts=attempts, host=socket.gethostname())
    try:
        from auv_mujoco.train.evaluate import evaluate
        from auv_mujoco.train.runner import train

        done = steps_done(trial_dir)
        has_checkpoint = (trial_dir / "checkpoints" / "latest.zip").exists()
        result["resumed_from"] = done if has_checkpoint else None
        if has_checkpoint and done >= spec["timesteps"]:
            log(f"trial {spec['trial_id']}: trained ({done} steps), evaluating")
        elif has_checkpoint:
            log(f"trial {spec['trial_id']}: resuming from the checkpoint at {done} steps (attempt {attempts})")
            train(spec["task"], timesteps=spec["timesteps"], resume=str(trial_dir), progress_bar=False,
                  max_minutes=spec.get("max_minutes"), argv=_train_argv(spec, trial_dir, resume=True))
        else:
            log(f"trial {spec['trial_id']}: training {spec['timesteps']} steps (attempt {attempts})")
            train(spec["task"], spec["algo"], spec.get("config"), spec.get("arch"), spec["seed"], spec["n_envs"],
                  spec["timesteps"], str(trial_dir), None, spec["overrides"], progress_bar=False,
                  max_minutes=spec.get("max_minutes"), argv=_train_argv(spec, trial_dir, resume=False))
        ev = spec["evaluation"]
        ev_out = evaluate(str(trial_dir), spec["task"], ev["episodes"], ev["seed_start"],
                          json_path=str(trial_dir / "eval.json"), task_kwargs=ev.get("task_kwargs"))
        result.update(status="ok", timesteps=steps_done(trial_dir), metrics=flatten_summary(ev_out["summary"]),
                      error=None)
        (trial_dir / "error.txt").unlink(missing_ok=True)
    except Exception as exc:  # noqa: BLE001 - a failing trial is recorded, the sweep goes on
        result.update(status="failed", timesteps=steps_done(trial_dir), metrics={},
                      error=f"{type(exc).__name__}: {exc}".strip().replace("\n", " ")[:500])
        (trial_dir / "error.txt").write_text(traceback.format_exc())
    result.update(wall_s=round(time.time() - t0, 2), finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
    _atomic_write(trial_dir / "result.json", json.dumps(result, indent=1))
    log(f"trial {spec['trial_id']}: {result['status']}" + (f" ({result['error']})" if result["error"] else ""))
    return result


def _die_with_parent() -> None:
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
        print("usage: python -m auv_mujoco.train.sweep_trial TRIAL_DIR", file=sys.stderr)
        return 2
    # a Ray worker blocks or ignores SIGINT/SIGTERM and its children inherit that: undo it, so that Ctrl-C, the
    # sweep's stop and the parent-death signal all make the runner save its checkpoint and leave
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    try:
        result = run_trial(argv[0], log=lambda m: print(m, flush=True))
    except KeyboardInterrupt:  # stopped (Ctrl-C, the sweep, a dead parent): the checkpoint is on disk
        print(f"trial {Path(argv[0]).name}: stopped at {steps_done(Path(argv[0]))} steps (checkpoint saved); "
              f"the next attempt continues from there", flush=True)
        return 130
    return 0 if result["status"] == "ok" else 3


if __name__ == "__main__":
    sys.exit(main())
