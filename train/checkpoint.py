"""Consistent checkpoints: one folder per checkpoint, named by its signed manifest, and the history it ends.

A checkpoint folder holds the model, its replay buffer, the VecNormalize statistics and the safe policy export
(:func:`auv_mujoco.train.policy.export`); its manifest records the steps, the exploration-noise state, the
training wall time and the number of rows each history file (monitor CSVs, ``progress.csv``) had. Resuming loads
only what the manifest names and cuts the history files back to those rows, so a resumed run appends to exactly
the history that led to its checkpoint.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from stable_baselines3.common.vec_env import VecNormalize

from auv_mujoco.train import learners, trust
from auv_mujoco.train.algos import check_saved_model
from auv_mujoco.train.noise import DecayingOUNoise
from auv_mujoco.train.rundir import RunDir, atomic_save, atomic_write
from auv_mujoco.train.trust import checkpoint_manifest

MODEL, BUFFER, VECNORM = "model.zip", "replay_buffer.pkl", "vecnormalize.pkl"
_HEADER_LINES = {".csv": 1, ".monitor.csv": 2}  # progress.csv: the header; monitor: its JSON line + header


def _history_files(run: RunDir) -> list[Path]:
    files = sorted(run.monitor.glob("*.monitor.csv")) if run.monitor.is_dir() else []
    return files + ([run.progress_csv] if run.progress_csv.is_file() else [])


def _header_lines(path: Path) -> int:
    return _HEADER_LINES[".monitor.csv" if path.name.endswith(".monitor.csv") else ".csv"]


def history_rows(run: RunDir) -> dict[str, int]:
    """Data rows of each history file now, by path relative to the run."""
    out = {}
    for p in _history_files(run):
        with open(p, "rb") as f:
            lines = sum(1 for line in f if line.endswith(b"\n"))
        out[str(p.relative_to(run.path))] = max(0, lines - _header_lines(p))
    return out


def truncate_history(run: RunDir, rows: dict[str, int], steps: int) -> None:
    """Cut every history file back to its rows at the checkpoint (files made after it are removed) and the
    evaluation history to the evaluations up to ``steps``."""
    for p in _history_files(run):
        keep = rows.get(str(p.relative_to(run.path)))
        if keep is None:
            p.unlink()
            continue
        lines = p.read_bytes().splitlines(keepends=True)
        lines = [ln for ln in lines if ln.endswith(b"\n")]  # a row half-written by a kill goes
        atomic_write(p, b"".join(lines[:_header_lines(p) + keep]))
    evals = [e for e in run.evaluations() if e.get("timesteps", 0) <= steps]
    if run.evaluations_path.exists():
        atomic_write(run.evaluations_path, json.dumps(evals, indent=1))


def _export_policy(model, folder: Path) -> None:
    from auv_mujoco.train import policy

    env = model.get_env()
    normalizer = env if isinstance(env, VecNormalize) and env.norm_obs else None
    policy.export(model, folder, obs_rms=None if normalizer is None else normalizer.obs_rms,
                  clip_obs=10.0 if normalizer is None else normalizer.clip_obs,
                  epsilon=1e-8 if normalizer is None else normalizer.epsilon)


def write_model_folder(model, folder: Path, replay_buffer: bool = False) -> None:
    """The files of a model folder: SB3 model, VecNormalize statistics, safe export (and the replay buffer)."""
    model.save(folder / MODEL)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(folder / BUFFER)
    if isinstance(model.get_env(), VecNormalize):
        model.get_env().save(str(folder / VECNORM))
    _export_policy(model, folder)


def save(run: RunDir, model, *, noise=None, elapsed_s: float = 0.0, periodic: bool = False) -> Path:
    """Write a consistent checkpoint of ``model`` (and, ``periodic``, keep a copy ``model_<steps>.zip``)."""
    steps = int(model.num_timesteps)
    folder = run.latest_checkpoint()
    # At the same steps the state is the one on disk; replacing that folder in place would risk losing it.
    if folder is None or steps != run.steps_done():
        payload = dict(elapsed_s=round(float(elapsed_s), 3), saved_at=time.time(), history=history_rows(run))
        if isinstance(noise, DecayingOUNoise):
            payload["noise"] = noise.state_dict()
        folder = run.commit_checkpoint(steps, lambda f: write_model_folder(model, f, replay_buffer=True), payload)
    if periodic:
        atomic_save(model.save, run.checkpoints / f"model_{steps}.zip")
    return folder


def save_best(run: RunDir, model, score, entry: dict) -> None:
    run.commit_best(lambda f: write_model_folder(model, f), dict(score=list(score), evaluation=entry,
                                                                  num_timesteps=int(model.num_timesteps)))


def load(run: RunDir, algo: str, env, *, noise=None, trust_files: bool = False, lib: str = "sb3"):
    """``(model, manifest)`` of the latest checkpoint (a model of ``algo`` in ``lib``), with ``env`` (VecNormalize
    statistics restored), its replay buffer and noise state; pickled files only if this machine wrote them or
    ``trust_files``."""
    folder = run.latest_checkpoint()
    if folder is None:
        legacy = run.legacy_model()
        raise ValueError(f"'{run.path}' has no checkpoint to resume" + (
            f" in this version's layout ({legacy} was written by an earlier version: evaluate it with --trust, "
            f"or train a new run)" if legacy else ""))
    manifest = checkpoint_manifest(folder)
    for name in (MODEL, BUFFER, VECNORM):
        if (folder / name).exists():
            trust.check_file(folder / name, manifest, trust_files)
    check_saved_model(folder / MODEL, algo, learners.algo_class(algo, lib))
    if (folder / VECNORM).exists():
        env = VecNormalize.load(str(folder / VECNORM), env.venv if isinstance(env, VecNormalize) else env)
    model = learners.algo_class(algo, lib).load(folder / MODEL, env=env, device="cpu")
    if (folder / BUFFER).exists() and hasattr(model, "load_replay_buffer"):
        model.load_replay_buffer(folder / BUFFER)
    if isinstance(noise, DecayingOUNoise) and "noise" in manifest:
        noise.load_state_dict(manifest["noise"])
    if noise is not None:
        model.action_noise = noise
    return model, manifest
