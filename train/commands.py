"""Commands as a run records them (``command.txt``, ``meta.json``): as a user types them, paths relative; and the
commit of the code that ran them."""

from __future__ import annotations

import os
import shlex
import subprocess
from pathlib import Path


def shown_path(path, root=None) -> str:
    """A path as a recorded command shows it: relative to ``root`` (default: the working directory) when below it."""
    root = Path(root or os.getcwd()).resolve()
    try:
        return str(Path(path).resolve().relative_to(root))
    except (ValueError, OSError):
        return str(path)


def user_command(argv, root=None) -> str:
    """A command as a user types it: ``auv-mujoco ...`` whatever executable or virtualenv ran it, with absolute paths
    below ``root`` (default: the working directory) made relative. ``argv``: a list, or a recorded line."""
    if isinstance(argv, str):
        try:
            argv = shlex.split(argv)
        except ValueError:
            return argv
    argv = list(argv)
    if argv and (Path(argv[0]).name in ("auv-mujoco", "cli.py", "__main__.py") or argv[0] == "-m"):
        argv[0] = "auv-mujoco"
    return shlex.join([shown_path(a, root) if Path(a).is_absolute() else a for a in argv])


def git_commit() -> str:
    """The commit of the checkout this package runs from, or ``unknown`` (an installed wheel, no git)."""
    try:
        root = Path(__file__).resolve().parents[1]
        return subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"
