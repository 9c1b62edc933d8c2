"""Starting and stopping a sweep's trial workers (:func:`spawn`, :func:`stop`), the backends' one way to run
:func:`auv_mujoco.train.sweep.trial.main`.

On Linux a worker is forked from a server that imported its modules once (:class:`Worker`): each trial of a sweep
skips the imports a fresh interpreter pays (torch, SB3, the numba plugin, torch's dynamo at the first optimizer step,
JAX for sbx: 4-5 s a trial here), which is most of a short trial. It runs the same ``main`` as ``python -m
auv_mujoco.train.sweep.trial`` does: in its own session, its output appended to ``trial.log``, stdin closed, with the
sweep's environment of the moment it starts (only what these modules read at import comes from the first trial's).
The server is a child of the sweep process and exits with it; a worker then gets the parent-death SIGINT the trial
installs, and saves its checkpoint.
"""

from __future__ import annotations

import importlib.util
import json
import multiprocessing
import os
import signal
import subprocess
import sys
from pathlib import Path

from auv_mujoco.train.sweep.dirs import WORKER_MODULE

#: Imported once by the server, not by each trial; JAX's too when the first trial it forks trains with sbx (imported,
#: not initialised), as the trials of one sweep share their library.
PRELOAD = ("auv_mujoco.train.sweep.trial", "auv_mujoco.train.runner", "auv_mujoco.train.evaluate", "torch._dynamo")
SBX_PRELOAD = ("jax", "flax", "optax", "sbx")

_context = None


def available() -> bool:
    """Forked workers are used on Linux (the parent-death signal and /proc), where the forkserver exists."""
    return sys.platform.startswith("linux") and "forkserver" in multiprocessing.get_all_start_methods()


def _server(trial_dir: Path):
    global _context
    if _context is None:
        ctx = multiprocessing.get_context("forkserver")
        sbx = "lib=sbx" in _trial_spec(trial_dir).get("overrides", ())
        ctx.set_forkserver_preload(list(PRELOAD) + [m for m in SBX_PRELOAD if sbx and importlib.util.find_spec(m)])
        _context = ctx
    return _context


def _trial_spec(trial_dir: Path) -> dict:
    try:
        spec = json.loads((trial_dir / "trial.json").read_text())
    except (OSError, ValueError):
        return {}  # the worker reports it
    return spec if isinstance(spec, dict) else {}


def _run(trial_dir: str, log_path: str, env: dict) -> None:
    """The worker: a session of its own, the sweep's environment, output to the log, then the trial."""
    os.setsid()
    os.environ.clear()
    os.environ.update(env)
    log = os.open(log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    null = os.open(os.devnull, os.O_RDONLY)
    for fd, target in ((log, 1), (log, 2), (null, 0)):
        os.dup2(fd, target)
    os.close(log)
    os.close(null)
    from auv_mujoco.train.sweep.trial import main

    sys.exit(main([trial_dir]))


class Worker:
    """A forked trial worker behind the calls of :class:`subprocess.Popen` that the backends make."""

    def __init__(self, trial_dir, log_path, env: dict):
        server = _server(Path(trial_dir))
        self._process = server.Process(target=_run, args=(str(trial_dir), str(log_path), env), daemon=False)
        self._process.start()
        self.pid = self._process.pid

    @property
    def returncode(self) -> int | None:
        return self._process.exitcode  # negative: killed by that signal, as Popen's

    def poll(self) -> int | None:
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.returncode is None:
            os.kill(self.pid, sig)

    def wait(self, timeout: float | None = None) -> int:
        self._process.join(timeout)
        if self.returncode is None:
            raise subprocess.TimeoutExpired(f"trial worker {self.pid}", timeout)
        return self.returncode

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def spawn(trial_dir, forked: bool | None = None):
    """Start the trial's worker (output appended to ``trial.log``) in its own session, so that a terminal's Ctrl-C
    reaches it only through the sweep, once: forked from the preloaded server (:class:`Worker`; the default where it
    is available), or ``python -m auv_mujoco.train.sweep.trial TRIAL_DIR``. Returns the process, or its
    :class:`Worker` with the same calls."""
    trial_dir = Path(trial_dir)
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"),
               MKL_NUM_THREADS=os.environ.get("MKL_NUM_THREADS", "1"))
    if available() if forked is None else forked:
        return Worker(trial_dir, trial_dir / "trial.log", env)
    with open(trial_dir / "trial.log", "ab") as log:
        return subprocess.Popen([sys.executable, "-m", WORKER_MODULE, str(trial_dir)], stdout=log,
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
    """A worker's exit status in words: ``exit code N`` or ``killed by SIGNAME``."""
    if rc < 0:
        try:
            return f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return f"exit code {rc}"
