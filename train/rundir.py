"""The run directory: one class owns its layout, its lock, its record and its checkpoints.

::

    RUN/config.yaml            resolved configuration (algo, task, every key)
    RUN/meta.json              versions, seed, n_envs, budget, and one entry per training session (command, budget)
    RUN/command.txt            the commands, as a user types them
    RUN/evaluations.json       evaluation history (held-out seeds ``seed + EVAL_SEED_OFFSET``)
    RUN/checkpoints/latest.json    -> the current checkpoint folder ``step-<N>/``
    RUN/checkpoints/step-<N>/  model.zip, replay_buffer.pkl, vecnormalize.pkl, state.json, policy.*, manifest.json
    RUN/checkpoints/model_<N>.zip  periodic models (every ``checkpoint_freq`` steps)
    RUN/best/                  the best evaluated model: model.zip, vecnormalize.pkl, policy.*, manifest.json
    RUN/monitor/, RUN/logs/    episode CSVs per worker, progress.csv and TensorBoard events
    RUN/.lock                  held (flock) by the process training the run; holds its PID

A model folder is written under a temporary name, closed by its signed ``manifest.json`` (:mod:`.trust`) and
renamed into place; ``latest.json`` is replaced last. A kill at any point leaves the previous consistent set, and
the next opening removes what the kill left half-written.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import shlex
import shutil
from contextlib import contextmanager
from pathlib import Path

from auv_mujoco import outputs
from auv_mujoco.train import trust, yamlio

#: The training run's own evaluation environment (best-model selection) uses seeds from ``seed`` + this.
EVAL_SEED_OFFSET = 10_000
_STEP_DIR = re.compile(r"^step-(\d+)$")
_STALE = re.compile(r"\.tmp\d+")


def atomic_write(path, data: str | bytes) -> None:
    """Write ``data`` to a temporary name beside ``path``, then rename: readers never see a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_save(save, path) -> None:
    """``save(tmp)`` (a writer that takes a path) then rename; SB3 appends ``.zip`` to names without it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{path.suffix}")
    save(tmp)
    os.replace(tmp, path)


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


class RunLockedError(ValueError):
    """Another process is training this run directory."""


class RunDir:
    """A training run's folder (see the module docstring)."""

    def __init__(self, path):
        self.path = Path(path)
        self._lock_fd = None

    # -- layout -----------------------------------------------------------------------------------------------
    config_path = property(lambda self: self.path / "config.yaml")
    meta_path = property(lambda self: self.path / "meta.json")
    command_path = property(lambda self: self.path / "command.txt")
    evaluations_path = property(lambda self: self.path / "evaluations.json")
    checkpoints = property(lambda self: self.path / "checkpoints")
    best = property(lambda self: self.path / "best")
    monitor = property(lambda self: self.path / "monitor")
    logs = property(lambda self: self.path / "logs")
    progress_csv = property(lambda self: self.path / "logs" / "progress.csv")

    def __repr__(self) -> str:
        return f"RunDir('{self.path}')"

    # -- record -----------------------------------------------------------------------------------------------
    def is_run(self) -> bool:
        return self.meta_path.is_file() and self.config_path.is_file()

    def config(self) -> dict:
        cfg = yamlio.load(self.config_path, "run configuration")
        if not isinstance(cfg, dict) or not {"algo", "task"} <= set(cfg):
            raise ValueError(f"'{self.config_path}' is not a run configuration (no algo / task)")
        return cfg

    def meta(self) -> dict:
        try:
            return json.loads(self.meta_path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"'{self.path}' has no readable meta.json: {exc}") from None

    def write_meta(self, meta: dict) -> None:
        atomic_write(self.meta_path, json.dumps(meta, indent=1))

    def evaluations(self) -> list[dict]:
        try:
            return json.loads(self.evaluations_path.read_text())
        except (OSError, ValueError):
            return []

    def eval_seed(self, seed: int) -> int:
        return seed + EVAL_SEED_OFFSET

    # -- checkpoints ------------------------------------------------------------------------------------------
    def latest_checkpoint(self) -> Path | None:
        """The folder ``checkpoints/latest.json`` names (None before the first checkpoint)."""
        try:
            name = json.loads((self.checkpoints / "latest.json").read_text())["folder"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        folder = self.checkpoints / str(name)
        return folder if _STEP_DIR.match(str(name)) and (folder / trust.MANIFEST).is_file() else None

    def checkpoint_state(self) -> dict | None:
        folder = self.latest_checkpoint()
        return None if folder is None else trust.read_manifest(folder)

    def steps_done(self) -> int:
        """Environment steps of the latest checkpoint (0 before the first)."""
        state = self.checkpoint_state()
        return int(state["num_timesteps"]) if state else 0

    def model_folder(self) -> Path | None:
        """Where a policy of this run is read: ``best/`` when it holds a model, else the latest checkpoint."""
        if (self.best / trust.MANIFEST).is_file():
            return self.best
        return self.latest_checkpoint()

    def best_score(self) -> tuple | None:
        """The ranking score of the model in ``best/`` (None without one)."""
        manifest = trust.read_manifest(self.best)
        return tuple(manifest["score"]) if manifest and "score" in manifest else None

    def legacy_model(self) -> Path | None:
        """A model written by an earlier layout (``best/best_model.zip``, ``checkpoints/latest.zip``)."""
        for p in (self.best / "best_model.zip", self.checkpoints / "latest.zip"):
            if p.is_file():
                return p
        return None

    def commit_checkpoint(self, steps: int, write, payload: dict) -> Path:
        """``write(folder)`` fills a new checkpoint folder; it is signed, renamed to ``step-<steps>`` and made the
        latest; older step folders are removed. Returns the folder."""
        folder = self._commit(self.checkpoints, f"step-{steps:09d}", write, dict(payload, num_timesteps=int(steps)))
        atomic_write(self.checkpoints / "latest.json", json.dumps(dict(folder=folder.name, num_timesteps=steps)))
        for old in self.checkpoints.iterdir():
            if old.is_dir() and _STEP_DIR.match(old.name) and old != folder:
                shutil.rmtree(old, ignore_errors=True)
        return folder

    def commit_best(self, write, payload: dict) -> Path:
        """Replace ``best/`` by a new signed model folder filled by ``write(folder)``."""
        tmp = self._commit(self.path, f".best.tmp{os.getpid()}", write, payload, rename=False)
        old = self.path / f".best.old{os.getpid()}"
        if self.best.exists():
            os.replace(self.best, old)
        os.replace(tmp, self.best)
        shutil.rmtree(old, ignore_errors=True)
        return self.best

    def _commit(self, parent: Path, name: str, write, payload: dict, rename: bool = True) -> Path:
        tmp = parent / (f".{name}.tmp{os.getpid()}" if rename else name)
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        write(tmp)
        files = {p.name: trust.digest(p) for p in sorted(tmp.iterdir()) if p.is_file()}
        atomic_write(tmp / trust.MANIFEST, json.dumps(trust.signed(payload, files), indent=1))
        if not rename:
            return tmp
        dest = parent / name
        shutil.rmtree(dest, ignore_errors=True)
        os.replace(tmp, dest)
        return dest

    def clean_stale(self) -> list[Path]:
        """Remove what an interrupted write left (``*.tmp<pid>`` files and folders, an unfinished best swap);
        call under the lock. Returns what was removed."""
        removed = []
        if not self.best.exists():  # killed between the two renames of commit_best: the old best comes back
            for old in sorted(self.path.glob(".best.old*")):
                os.replace(old, self.best)
                break
        for p in [self.path, *(d for d in (self.checkpoints, self.best, self.logs, self.monitor) if d.is_dir())]:
            for child in p.iterdir():
                if _STALE.search(child.name) or child.name.startswith(".best.old"):
                    shutil.rmtree(child) if child.is_dir() else child.unlink()
                    removed.append(child)
        current = self.latest_checkpoint()
        if self.checkpoints.is_dir():
            for child in self.checkpoints.iterdir():
                if child.is_dir() and _STEP_DIR.match(child.name) and child != current:
                    shutil.rmtree(child)
                    removed.append(child)
        return removed

    # -- lock -------------------------------------------------------------------------------------------------
    def lock_holder(self) -> int | None:
        """PID of the process holding the lock, or None when nobody trains this run."""
        try:
            fd = os.open(self.path / ".lock", os.O_RDONLY)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        except BlockingIOError:
            text = os.read(fd, 64).decode(errors="replace").split()
            return int(text[0]) if text and text[0].isdigit() else -1
        finally:
            os.close(fd)

    def check_unlocked(self) -> None:
        """RunLockedError naming the holder when another process trains this run now."""
        holder = self.lock_holder()
        if holder is not None:
            raise RunLockedError(f"'{self.path}' is being trained by process {holder}: wait for it or stop it "
                                 f"(one training per run directory)")

    @contextmanager
    def locked(self):
        """Hold the run's lock (released by the kernel even on SIGKILL); RunLockedError naming the holder."""
        self.path.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 64, 0).decode(errors="replace").split()
            os.close(fd)
            holder = text[0] if text else "unknown"
            raise RunLockedError(f"'{self.path}' is being trained by process {holder}: wait for it or stop it "
                                 f"(one training per run directory)") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield self
        finally:
            os.close(fd)  # releases the flock


def check_new_run_dir(path: Path, allow=()) -> None:
    """An ``--out`` for a new run: absent, an empty directory, or a directory holding only ``allow`` (a sweep's
    trial files); ValueError naming what is wrong otherwise."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"--out '{path}' is a file, not a directory")
    if path.is_dir():
        if RunDir(path).is_run():
            raise ValueError(f"'{path}' already holds a run; use --resume {path} or another --out")
        other = sorted(p.name for p in path.iterdir() if p.name not in set(allow) | {".lock"})
        if other:
            raise ValueError(f"--out '{path}' is a directory that is not a run of auv-mujoco train and is not empty "
                             f"({', '.join(other[:5])}{', ...' if len(other) > 5 else ''}): give an empty or new one")
    outputs.check_dir(path, "--out", create=False)
