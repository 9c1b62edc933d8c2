"""The one policy adapter through which ``auv-mujoco evaluate`` and ``auv-mujoco render`` act.

The adapter (:func:`load_policy`) makes one :class:`Policy` of a baseline name (``pid``, ``zero``,
``random``), a released folder (``policy.json`` at its top) or a run directory (its model folder: ``best/`` or the
latest checkpoint). In a run directory the safe export is used when it is there; a pickled stable-baselines3 model
(``model.zip``, ``vecnormalize.pkl``) is loaded only when the folder's signed ``manifest.json`` says this machine
wrote it unchanged, or with ``trust=True`` (``--trust``); run directories made before manifests (``best/
best_model.zip``, ``checkpoints/latest.zip``) load only with ``trust=True``. See :mod:`auv_mujoco.train.trust`.
The format: :mod:`auv_mujoco.train.policy_format`; the export: :mod:`auv_mujoco.train.policy_export`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_mujoco import policies
from auv_mujoco.train import yamlio
from auv_mujoco.train.policy_export import actor_of, export  # noqa: F401 - the export, beside its loader
from auv_mujoco.train.policy_format import (  # noqa: F401 - the format, beside its adapter
    FORMAT,
    FORMAT_VERSION,
    SPEC,
    WEIGHTS,
    ExportedActor,
    PolicyFormatError,
    load_exported,
)
from auv_mujoco.train.rundir import RunDir

BASELINES = ("pid", "zero", "random")
# Pickled files of a model folder (SB3 model, VecNormalize statistics), and of the layout before manifests.
MODEL_ZIP = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
LEGACY_MODELS = ("best/best_model.zip", "checkpoints/latest.zip")


def _config(directory: Path) -> dict:
    cfg = yamlio.load(directory / "config.yaml", "configuration")
    if not isinstance(cfg, dict):
        raise ValueError(f"{directory / 'config.yaml'} is not a mapping")
    return cfg


def _pickled_files(run_dir: Path, cfg: dict, trust: bool) -> tuple[Path, Path | None]:
    """``(model zip, vecnormalize.pkl or None)`` of a run directory without a safe export, checked against its
    model folder's signed manifest (legacy layout: only with ``trust``); raises before anything is loaded."""
    from auv_mujoco.train import trust as trustmod

    folder = RunDir(run_dir).model_folder()
    if folder is not None and (folder / MODEL_ZIP).is_file():
        files = [folder / MODEL_ZIP]
        if cfg.get("normalize") and (folder / VECNORMALIZE).is_file():
            files.append(folder / VECNORMALIZE)
        manifest = trustmod.read_manifest(folder)
        for f in files:
            trustmod.check_file(f, manifest, trust)
        return files[0], (files[1] if len(files) > 1 else None)
    path = RunDir(run_dir).legacy_model()
    if path is None:
        raise ValueError(f"'{run_dir}' holds no model (best/ or checkpoints/step-<N>/ with {SPEC} or {MODEL_ZIP}; "
                         f"or, made before this layout, {' or '.join(LEGACY_MODELS)})")
    if not trust:
        raise trustmod.UntrustedFileError(
            f"'{run_dir}' is a run directory in the layout before signed manifests: its model '{path}' is a "
            f"pickled stable-baselines3 checkpoint with no manifest.json and no safe export ({SPEC}), and loading "
            f"it could run any code it holds. Pass --trust (trust=True) if you trust its source")
    vn = path.parent / VECNORMALIZE
    return path, (vn if cfg.get("normalize") and vn.is_file() else None)


def load_run_model(run_dir, *, trust: bool = False):
    """``(model, normalisation, model path)`` of a run directory's pickled SB3 model, checked against its signed
    manifest first (see :func:`load_policy`)."""
    run_dir = Path(run_dir)
    cfg = _config(run_dir)
    model_path, vecnormalize = _pickled_files(run_dir, cfg, trust)
    model, norm = load_sb3(model_path, cfg.get("algo"), vecnormalize, lib=cfg.get("lib", "sb3"))
    return model, norm, model_path


def load_sb3(path, algo: str, vecnormalize=None, lib: str = "sb3"):
    """``(model, normalisation)`` of a pickled SB3 model file and optional ``vecnormalize.pkl``, where
    ``normalisation`` is :func:`export`'s ``obs_rms`` / ``clip_obs`` / ``epsilon`` keywords. Unpickles: call it only
    on files checked with :func:`auv_mujoco.train.trust.check_file` or trusted by the user."""
    import pickle
    import zipfile

    from auv_mujoco.train import learners
    from auv_mujoco.train.algos import ALGO_CLASSES, check_saved_model

    if algo not in ALGO_CLASSES:
        raise ValueError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGO_CLASSES)}")
    check_saved_model(path, algo, learners.algo_class(algo, lib))
    try:
        model = learners.algo_class(algo, lib).load(path, device="cpu")
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError) as exc:
        raise ValueError(f"cannot read the checkpoint {path}: {exc}") from exc
    norm = dict(obs_rms=None)
    if vecnormalize is not None:
        with open(vecnormalize, "rb") as f:
            vec = pickle.load(f)
        if vec.norm_obs:
            norm = dict(obs_rms=vec.obs_rms, clip_obs=float(vec.clip_obs), epsilon=float(vec.epsilon))
    return model, norm


def source_kind(source) -> str:
    """``"baseline"``, ``"release"`` (a folder with ``policy.json``, or a release's name: :mod:`auv_mujoco.policies`)
    or ``"run"`` (a run directory, with ``config.yaml``); ValueError otherwise, listing the released names."""
    if str(source) in BASELINES:
        return "baseline"
    path = Path(policies.resolve(source))
    if (path / SPEC).is_file():
        return "release"
    if (path / "config.yaml").is_file():
        return "run"
    raise ValueError(f"'{source}' is neither a run directory (with config.yaml), a released policy folder (with "
                     f"{SPEC}), one of {', '.join(BASELINES)}, nor a released policy's name: "
                     f"{', '.join(policies.names()) or '(none installed)'}")


def source_task_kwargs(source) -> dict:
    """The task arguments a released folder or run directory was trained with (``config.yaml``'s
    ``task_kwargs``; ``{}`` without them or without a ``config.yaml``, as in a checkpoint folder), checked against
    its task: ValueError naming the file and the argument."""
    from auv_mujoco.train.envs import check_task_kwargs

    path = Path(policies.resolve(source))
    kwargs = _config(path).get("task_kwargs") if (path / "config.yaml").is_file() else None
    if kwargs:
        check_task_kwargs(source_task(source), kwargs, f"{path / 'config.yaml'}: task_kwargs")
    return dict(kwargs or {})


def source_task(source) -> str | None:
    """The task a released folder or run directory was trained on (its ``config.yaml``); None for a baseline."""
    if source_kind(source) == "baseline":
        return None
    path = Path(policies.resolve(source))
    if not (path / "config.yaml").is_file():
        raise ValueError(f"'{source}' has no config.yaml naming its task: give the task")
    task = _config(path).get("task")
    if not isinstance(task, str):
        raise ValueError(f"{path / 'config.yaml'} names no task")
    return task


class Policy:
    """One policy acting on one environment (an :class:`~auv_mujoco.tasks.gym_env.AUVEnv` or a wrapper of it):
    ``policy(flat_obs) -> action in [-1, 1]``. A trained actor acts on the flat observation; a baseline on the
    environment's observation dict (``last_observation``), its physical action mapped with ``to_normalised``."""

    def __init__(self, name: str, env, actor: ExportedActor | None = None, controller=None):
        if (actor is None) == (controller is None):
            raise ValueError("a Policy has either an actor or a controller")
        self.name, self.env, self.actor, self.controller = str(name), env.unwrapped, actor, controller
        if actor is not None:
            obs, act = self.env.observation_space.shape, self.env.action_space.shape
            if actor.observation_shape != obs or actor.action_shape != act:
                raise ValueError(f"policy {actor.source or name} was trained on observations "
                                 f"{actor.observation_shape} and actions {actor.action_shape}, but task has "
                                 f"{obs} and {act}")

    @classmethod
    def of(cls, policy, env) -> Policy:
        """``policy`` itself, or a baseline controller (``controller(obs_dict) -> physical action``) wrapped."""
        return policy if isinstance(policy, Policy) else cls(type(policy).__name__, env, controller=policy)

    def reset(self) -> None:
        if self.controller is not None and hasattr(self.controller, "reset"):
            self.controller.reset()

    def __call__(self, flat_obs) -> np.ndarray:
        if self.actor is not None:
            a = np.asarray(self.actor.predict(flat_obs), dtype=float)
        else:
            a = self.env.to_normalised(self.controller(self.env.last_observation))
        return np.clip(a, -1.0, 1.0)


def load_policy(source, env, *, trust: bool = False, seed: int = 0) -> Policy:
    """The :class:`Policy` of ``source`` on ``env``: a baseline name (``pid``, ``zero``, ``random``; ``seed``: the
    random one's), a released folder (``policy.json``) or a run directory (its safe export, else its pickled model
    when its signed manifest vouches for it or ``trust``). Raises :class:`~auv_mujoco.train.trust.UntrustedFileError`
    (a ValueError naming ``--trust``) before unpickling anything unvouched for, ValueError on a bad source or a
    policy of other observation / action shapes than ``env``'s."""
    kind = source_kind(source)
    base = env.unwrapped
    if kind == "baseline":
        from auv_mujoco.train import baselines

        return Policy(source, env, controller=baselines.make(str(source), base.domain, base._lo, base._hi,
                                                             base.control_dt, seed=seed))
    path = Path(policies.resolve(source))
    if kind == "release":
        return Policy(source, env, actor=load_exported(path))
    folder = RunDir(path).model_folder()
    if folder is not None and (folder / SPEC).is_file():
        return Policy(source, env, actor=load_exported(folder))
    model, norm, model_path = load_run_model(path, trust=trust)
    if model.observation_space.shape != base.observation_space.shape or \
            model.action_space.shape != base.action_space.shape:
        raise ValueError(f"checkpoint {model_path} was trained on observations {model.observation_space.shape} "
                         f"and actions {model.action_space.shape}, but task has {base.observation_space.shape} "
                         f"and {base.action_space.shape}")
    actor = actor_of(model, **norm)
    actor.source = str(model_path)
    return Policy(source, env, actor=actor)
