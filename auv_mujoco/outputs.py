"""Output paths checked before any work (a command that would fail to write its result fails first), and written
atomically (:func:`atomic`: a failed command leaves the previous output as it was)."""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import stat
from pathlib import Path


def user_cache(name: str) -> str:
    """``$XDG_CACHE_HOME/auv_mujoco/<name>`` (``~/.cache/...``): where compiled code is kept between processes."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "auv_mujoco", name)


def check_file(path, flag: str) -> None:
    """An output file: its folder is created if missing; ValueError naming ``flag`` when it cannot be written."""
    if path is None:
        return
    if str(path).endswith(("/", os.sep)):  # a writer would make a hidden '<folder>/.png' of it
        raise ValueError(f"{flag} '{path}' names a folder (a trailing '/'), not a file")
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag} '{path}' is a directory, not a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{flag} '{path}': cannot create its folder: {exc.strerror or exc}") from None
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{flag} '{path}' is not writable")


def check_picture(path, flag: str) -> None:
    """:func:`check_file` of a picture: its name must end in a format matplotlib writes (of a bare name matplotlib
    would write '<name>.png', and the command would report a file that does not exist)."""
    if path is None:
        return
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    name = str(path)
    if not (name.endswith(("/", os.sep)) or Path(name).is_dir()) and Path(name).suffix.lower()[1:] not in formats:
        raise ValueError(f"{flag} '{name}' must end in a picture format matplotlib writes: "
                         f"{', '.join('.' + f for f in sorted(formats))}")  # a folder is check_file's to refuse
    check_file(path, flag)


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


@contextlib.contextmanager
def atomic(path, folder: bool = False, prune=None):
    """Write ``path`` through a temporary beside it (same folder, so the replacement is a rename): yields the
    temporary's path, a hidden name with ``path``'s suffix (writers choose the format by it), or with ``folder`` an
    empty hidden folder. When the block ends without an exception the temporary replaces ``path``, keeping an old
    file's permissions; a folder's files each replace the file of that name, and the old entries that the new output
    lacks go when ``prune(name)`` says so (others are the user's). When the block raises, the temporary is removed
    and ``path`` is as it was. A block that wrote nothing replaces nothing. The folder above ``path`` is created.
    An existing device or pipe (``/dev/stdout``) is yielded itself."""
    path = Path(path)
    if path.exists() and not (path.is_file() or path.is_dir()):  # a device or a pipe (/dev/stdout): written to
        yield path  # in place, as a plain write would; there is no file to keep or replace
        return
    if path.is_symlink():
        path = Path(os.path.realpath(path))  # the output is the file the link names, as a plain write would be
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}"
    if folder:
        tmp.mkdir()
    try:
        yield tmp
        if folder:
            _replace_folder(tmp, path, prune)
        elif tmp.exists():
            if path.exists():
                os.chmod(tmp, stat.S_IMODE(path.stat().st_mode))
            os.replace(tmp, path)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)


def _replace_folder(tmp: Path, path: Path, prune) -> None:
    if not path.exists():
        os.replace(tmp, path)
        return
    new = {p.name for p in tmp.iterdir()}
    for name in new:
        os.replace(tmp / name, path / name)
    if prune is not None:
        for p in path.iterdir():
            if p.name not in new and p.is_file() and prune(p.name):
                p.unlink()
