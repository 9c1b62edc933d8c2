"""Shared pytest configuration, and :func:`build_once` for fixtures that several pytest-xdist workers need."""

import fcntl
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest


def pytest_configure(config):
    config.addinivalue_line("markers", "ray: needs Ray (the [ray] extra); starts a real local Ray cluster on loopback")


@pytest.fixture(scope="session")
def build_once(tmp_path_factory):
    """``build_once(name, build)``: a folder that ``build(folder)`` fills once per test session, whichever xdist
    worker asks first (the others wait for it); a build that raised is redone by the next worker to ask. Tests only
    read it: one that changes files works on a copy."""
    def once(name: str, build) -> Path:
        if "PYTEST_XDIST_WORKER" not in os.environ:  # one process: nothing to share
            folder = tmp_path_factory.mktemp(name)
            build(folder)
            return folder
        root = tmp_path_factory.getbasetemp().parent  # the session's folder, above every worker's own
        folder, done = root / f"shared-{name}", root / f"shared-{name}.done"
        with open(root / f"shared-{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released by the OS if its holder dies
            if not done.exists():
                shutil.rmtree(folder, ignore_errors=True)
                folder.mkdir()
                build(folder)
                done.touch()
        return folder
    return once


@pytest.fixture
def run_cli(capsys):
    """``run_cli(*argv, timeout=120)``: ``auv-mujoco ARGV`` in the test's process, as a ``CompletedProcess``
    (returncode, stdout, stderr). A call still running after ``timeout`` seconds (an open that blocks, a hang) raises
    ``TimeoutError`` from a SIGALRM, so a hang fails the test instead of stalling the suite, without a subprocess and
    its interpreter's imports (4-5 s of CPU each here)."""
    from auv_mujoco import cli

    def expired(signum, frame):
        raise TimeoutError("auv-mujoco " + " ".join(map(str, current)) + " still running after its timeout")

    def call(*argv, timeout: float = 120):
        nonlocal current
        current = argv
        capsys.readouterr()
        previous = signal.signal(signal.SIGALRM, expired)  # main thread only: ValueError elsewhere
        signal.setitimer(signal.ITIMER_REAL, timeout)
        try:
            rc = cli.main([str(a) for a in argv])
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
        out, err = capsys.readouterr()
        return subprocess.CompletedProcess(["auv-mujoco", *map(str, argv)], rc, out, err)

    current = ()
    return call
