"""Where a benchmark's figures came from: the machine, the code and the moment, stored beside them.

Every JSON that a page quotes is written through :func:`write`: ``{"meta": {...}, "result": {...}}``, so that a figure
in README.md names its file and the file names the machine and commit that measured it (``tests/test_readme_figures.py``
holds the figures to the files).
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head.stdout.strip() + ("+modified" if dirty else "")


def meta() -> dict:
    """The machine (CPU, cores, OS), the interpreter and MuJoCo, the commit, the time and the load at the start."""
    import mujoco

    return {"cpu": _cpu(), "cores": os.cpu_count(), "platform": platform.platform(), "python": sys.version.split()[0],
            "mujoco": mujoco.__version__, "commit": _commit(),
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "load_average_1min": os.getloadavg()[0], "command": " ".join(sys.argv)}


def write(path, result, started: dict | None = None) -> Path:
    """``result`` with :func:`meta` (``started``: the meta taken when the measurement began) as JSON at ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"meta": started or meta(), "result": result}, indent=1, default=float) + "\n")
    return path


def read(path) -> dict:
    """The ``result`` of a file :func:`write` wrote."""
    return json.loads(Path(path).read_text())["result"]
