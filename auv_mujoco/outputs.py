"""Output paths checked before any work: a command that would fail to write its result fails first."""

from __future__ import annotations

import os
from pathlib import Path


def check_file(path, flag: str) -> None:
    """An output file: its folder is created if missing; ValueError naming ``flag`` when it cannot be written."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag} '{path}' is a directory, not a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{flag} '{path}': cannot create its folder: {exc.strerror or exc}") from None
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{flag} '{path}' is not writable")


def check_dir(path, flag: str, create: bool = True) -> None:
    """An output folder: created (``create``) or at least creatable; ValueError naming ``flag`` otherwise."""
    if path is None:
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} '{path}' is a file, not a directory")
    if create:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"{flag} '{path}': cannot create it: {exc.strerror or exc}") from None
    existing = next((p for p in [path, *path.parents] if p.exists()), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} '{path}' cannot be written: '{existing}' is not a writable directory")
