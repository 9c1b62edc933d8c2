"""``auv-mujoco train``: stable-baselines3 training in run directories that survive kills and resumes.

Stages: :func:`open_run` (a new run, validated before anything is written, or a resumed one, whose flags must
agree with its record), :func:`make_envs`, :func:`make_model` (new, or from the latest checkpoint), :func:`learn`
(checkpoints on steps and wall time, evaluation, Ctrl-C / SIGTERM saves), all under the run's lock. The layout is
:class:`~auv_mujoco.train.rundir.RunDir`'s.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch as th
from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import auv_mujoco
from auv_mujoco.train import checkpoint, learners, metrics, safeio, schema, yamlio  # noqa: F401 - metrics: patched
from auv_mujoco.train import config as cfgmod
from auv_mujoco.train.algos import ALGO_CLASSES, make_noise
from auv_mujoco.train.callback import RunCallback, StopRequest, score
from auv_mujoco.train.commands import git_commit, user_command
from auv_mujoco.train.csvlog import AppendingCSV
from auv_mujoco.train.envs import gym_id, make_batched_env, make_env, task_name
from auv_mujoco.train.rundir import RunDir, atomic_write, check_new_run_dir

__all__ = ["ALGO_CLASSES", "train", "open_run", "make_envs", "make_model", "learn"]

#: Seconds between progress lines (``progress="lines"``: the default when output is not a terminal).
PROGRESS_SECONDS = 30.0
# Flags that define a run: on --resume they must be left out (or agree with the run's record).
_FIXED_ON_RESUME = ("task", "algo", "config", "arch", "seed", "n_envs", "overrides", "out")


@dataclass
class Session:
    """One invocation of ``train`` on a run: what it continues from and what it may spend."""

    run: RunDir
    cfg: dict
    meta: dict
    resumed: bool
    total: int
    max_minutes: float | None
    command: str
    min_timesteps: int | None = None  # max_minutes stops the run only past these steps (whichever comes later)
    trust: bool = False
    manifest: dict | None = field(default=None, repr=False)
    clock_start: float = 0.0  # the run's training clock (monitor times, elapsed_s) reads time.time() - this
    existed: frozenset | None = None  # a new run: the names its --out held before (None: it did not exist)


def _check_resume_flags(given: dict, cfg: dict, meta: dict, path: Path) -> None:
    recorded = dict(task=cfg["task"], algo=cfg["algo"], seed=meta["seed"], n_envs=meta["n_envs"])
    bad = []
    for key in _FIXED_ON_RESUME:
        value = given.get(key)
        if value in (None, (), []):
            continue
        if key == "task" and task_name(value) == recorded["task"]:
            continue
        if key in ("algo", "seed", "n_envs") and value == recorded[key]:
            continue
        bad.append(f"--{key.replace('_', '-') if key != 'overrides' else 'set'} {value!r}")
    if bad:
        raise ValueError(f"--resume {path} continues the run as it was started (task {recorded['task']}, "
                         f"{recorded['algo']}, seed {recorded['seed']}, {recorded['n_envs']} env(s), its "
                         f"configuration): leave out {', '.join(bad)}; only --timesteps, --max-minutes and "
                         f"--min-timesteps may change")


def open_run(task=None, *, algo=None, config=None, arch=None, seed=None, n_envs=None, timesteps=None, out=None,
             resume=None, overrides=(), max_minutes=None, min_timesteps=None, argv=None, trust=False,
             allow_files=()) -> Session:
    """Validate everything and return the session; writes nothing (:func:`start` does, under the lock)."""
    schema.check_run(timesteps=timesteps, n_envs=n_envs, max_minutes=max_minutes, seed=seed,
                     min_timesteps=min_timesteps)
    command = user_command(argv if argv is not None else sys.argv)
    if resume is not None:
        run = RunDir(resume)
        run.check_unlocked()
        if not run.is_run():
            raise ValueError(f"'{resume}' is not a run directory (no config.yaml and meta.json)")
        cfg, meta = _recorded(run)
        _check_resume_flags(dict(task=task, algo=algo, config=config, arch=arch, seed=seed, n_envs=n_envs,
                                 overrides=list(overrides), out=out), cfg, meta, run.path)
        run.latest_checkpoint()  # a damaged checkpoint record is refused here, before anything is written
        budget = meta.get("budget", {})
        total = int(timesteps if timesteps is not None else budget.get("timesteps", cfg["n_timesteps"]))
        schema.check_run(timesteps=total, max_minutes=max_minutes, min_timesteps=min_timesteps)
        return Session(run, cfg, meta, True, total, max_minutes, command, min_timesteps, trust)
    if task is None:
        raise ValueError("give a task (auv-mujoco list) or --resume RUN_DIR")
    name, algo, seed, n_envs = task_name(task), algo or "ddpg", 0 if seed is None else seed, n_envs or 1
    cfg = cfgmod.resolve(algo, name, config, arch, overrides)
    run = RunDir(out or f"runs/{name.replace('/', '-')}-{algo}-{cfg['net_arch']}-s{seed}")
    run.check_unlocked()
    check_new_run_dir(run.path, allow_files)
    schema.check_n_envs(n_envs, cfg.get("vec_env", "batched"))
    total = int(timesteps if timesteps is not None else cfg["n_timesteps"])
    schema.check_run(timesteps=total, max_minutes=max_minutes, min_timesteps=min_timesteps)
    meta = dict(package_version=auv_mujoco.__version__, git_commit=git_commit(), task=name, algo=algo, seed=seed,
                n_envs=n_envs, gym_id=gym_id(name), started=time.strftime("%Y-%m-%dT%H:%M:%S"),
                budget=dict(timesteps=total), sessions=[])
    existed = frozenset(p.name for p in run.path.iterdir()) if run.path.is_dir() else None
    return Session(run, cfg, meta, False, total, max_minutes, command, min_timesteps, trust, existed=existed)


def _recorded(run: RunDir) -> tuple[dict, dict]:
    """``(config, meta)`` of a run to resume, checked as a new run's are (a hand-edited record fails here)."""
    cfg, meta = run.config(), run.meta()
    try:
        cfgmod.validate(cfg["algo"], cfg, cfg["task"])
    except ValueError as exc:
        raise ValueError(f"'{run.config_path}': {exc}") from None
    if not {"seed", "n_envs"} <= set(meta):
        raise ValueError(f"'{run.meta_path}' is not a run record: it has no seed or no n_envs")
    for key, kind in (("budget", dict), ("sessions", list)):  # a hand-edited record fails here, not mid-set-up
        if key in meta and not isinstance(meta[key], kind):
            raise ValueError(f"'{run.meta_path}' {key} must be a JSON {'object' if kind is dict else 'array'}, got "
                             f"{meta[key]!r}")
    if not schema.Number(lo=0, integer=True).accepts(meta["seed"]):
        raise ValueError(f"'{run.meta_path}' seed {meta['seed']!r}: must be a non-negative integer")
    schema.check_n_envs(meta["n_envs"], cfg.get("vec_env", "batched"), f"'{run.meta_path}' n_envs")
    return cfg, meta


def start(session: Session) -> None:
    """Under the lock: write the record of a new run, or clean a resumed one back to its checkpoint (its record
    gains this session once the set-up succeeded: :func:`record`)."""
    run = session.run
    if session.resumed:
        run.clean_stale()
        session.manifest = run.checkpoint_state()  # None: killed before its first checkpoint, so it starts over
        state = session.manifest or {}
        checkpoint.truncate_history(run, state.get("history", {}), state.get("num_timesteps", 0))
    else:
        run.path.mkdir(parents=True, exist_ok=True)
        atomic_write(run.config_path, yamlio.dumps(session.cfg))
        record(session)


def record(session: Session) -> None:
    """This session in the run's ``meta.json`` (budget, command) and ``command.txt``."""
    run, meta = session.run, session.meta
    meta["budget"] = dict(meta.get("budget", {}), timesteps=session.total)
    meta.setdefault("sessions", []).append(dict(
        started=time.strftime("%Y-%m-%dT%H:%M:%S"), command=session.command, timesteps=session.total,
        max_minutes=session.max_minutes, min_timesteps=session.min_timesteps,
        resumed_from=run.steps_done() if session.resumed else None))
    run.write_meta(meta)
    fd, _ = safeio.open_regular(run.command_path, "the run's command.txt", os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    with os.fdopen(fd, "a") as f:  # (a FIFO there would block a plain open: refused by name)
        f.write(session.command + "\n")


def make_envs(session: Session):
    """Training (monitored, seeds ``seed..``) and evaluation (held-out seeds) vector environments."""
    cfg, meta, run = session.cfg, session.meta, session.run
    seed, n_envs, task = meta["seed"], meta["n_envs"], cfg["task"]
    elapsed = float((session.manifest or {}).get("elapsed_s", 0.0)) if session.resumed else 0.0
    session.clock_start = time.time() - elapsed  # before the monitors start theirs: their times never run ahead
    run.monitor.mkdir(parents=True, exist_ok=True)
    kind = cfg.get("vec_env", "batched")
    if kind == "batched":  # one process, the physics on a thread pool
        env = make_batched_env(task, seed, n_envs, cfg.get("task_kwargs"), run.monitor, elapsed)
    else:
        envs = [make_env(task, seed + i, cfg.get("task_kwargs"), str(run.monitor / f"worker{i}"), elapsed)
                for i in range(n_envs)]
        env = SubprocVecEnv(envs, start_method="forkserver") if kind == "subproc" and n_envs > 1 else DummyVecEnv(envs)
    try:
        env.seed(seed)
        eval_env = DummyVecEnv([make_env(task, run.eval_seed(seed), cfg.get("task_kwargs"))])
    except BaseException:
        env.close()
        raise
    eval_env.seed(run.eval_seed(seed))
    if cfg.get("normalize"):
        opts = cfgmod.normalize_options(cfg["normalize"])
        env = VecNormalize(env, gamma=float(cfg.get("gamma", 0.99)), **opts)
        eval_env = VecNormalize(eval_env, training=False, norm_obs=opts["norm_obs"], norm_reward=False)
    return env, eval_env


def make_model(session: Session, env):
    """``(model, noise)``: a new model, or the latest checkpoint's with its replay buffer and noise state."""
    cfg, meta = session.cfg, session.meta
    algo, seed = cfg["algo"], meta["seed"]
    control_dt = float(env.get_attr("control_dt")[0])
    noise = make_noise(cfg, env.action_space.shape[0], control_dt, seed) if algo != "ppo" else None
    lib = cfg.get("lib", "sb3")
    cls = learners.algo_class(algo, lib)
    if session.resumed and session.manifest is not None:
        model, _ = checkpoint.load(session.run, algo, env, noise=noise, trust_files=session.trust, lib=lib)
        if "gradient_steps" in cfg:  # the configuration's ratio, whatever the saved model holds
            model.gradient_steps = learners.rollout_gradient_steps(int(cfg["gradient_steps"]), env.num_envs)
        return model, noise
    kwargs = {k: cfg[k] for k in cfgmod.SB3_KEYS[algo] if k in cfg}
    kwargs, policy_kwargs = learners.model_arguments(lib, algo, cfg, kwargs, cfgmod.parse_arch(cfg["net_arch"]),
                                                     cfg.get("activation", "relu"), n_envs=env.num_envs)
    if noise is not None:
        kwargs["action_noise"] = noise
    model = cls("MlpPolicy", env, seed=seed, policy_kwargs=policy_kwargs, verbose=0, **kwargs)
    return model, noise


def learn(session: Session, model, noise, eval_env, progress: str = "lines", stop: StopRequest | None = None
          ) -> RunCallback:
    """Train to the session's budget; the latest state is on disk whatever ends it (budget, Ctrl-C, a crash)."""
    run, cfg = session.run, session.cfg
    run.logs.mkdir(parents=True, exist_ok=True)
    model.set_logger(Logger(str(run.logs), [AppendingCSV(str(run.progress_csv)),
                                            TensorBoardOutputFormat(str(run.logs / "tb"))]))
    history = run.evaluations() if session.resumed else []
    kept = run.best_score()  # best/ may hold a model evaluated after the checkpoint: it stays the bar to beat
    best = max([score(e) for e in history] + ([kept] if kept is not None else []), default=None)
    callback = RunCallback(run, cfg, eval_env, total=session.total, noise=noise,
                           wall_limit_s=None if session.max_minutes is None else 60.0 * session.max_minutes,
                           min_timesteps=session.min_timesteps,
                           checkpoint_seconds=float(cfg.get("checkpoint_seconds", cfgmod.DEFAULT_CHECKPOINT_SECONDS)),
                           clock_start=session.clock_start, history=history, best=best,
                           progress_s=PROGRESS_SECONDS if progress == "lines" else None, stop=stop)
    remaining = max(0, session.total - model.num_timesteps)
    try:
        model.learn(remaining, callback=callback, reset_num_timesteps=False, progress_bar=progress == "bar",
                    tb_log_name="tb")
        if not callback.history and not callback.stop_requested:  # a short run still gets an evaluated best
            callback.evaluate()
    finally:  # Ctrl-C, a crash or the end: the latest state is always on disk
        callback.model = model
        callback.finish_interrupted_step()
        callback.save_checkpoint()
    return callback


def _set_up(session: Session, stop: StopRequest):
    """``(env, eval_env, model, noise)`` of a session started under the lock; a signal stops it at once (nothing
    trained yet, nothing to save). On any failure the environments are closed and a new run's files removed:
    its ``--out`` stays usable."""
    envs = ()
    try:
        with stop.setting_up():
            start(session)
            envs = make_envs(session)
            model, noise = make_model(session, envs[0])
            if session.resumed:  # a refused resume leaves the run's record as it was
                record(session)
        return (*envs, model, noise)
    except BaseException:
        for env in envs:
            env.close()
        if not session.resumed:
            _discard(session)
        raise


def _discard(session: Session) -> None:
    """Remove what a new run's set-up wrote (all of its ``--out`` that did not exist before)."""
    path = session.run.path
    if session.existed is None:
        shutil.rmtree(path, ignore_errors=True)
        return
    for child in path.iterdir():
        if child.name not in session.existed:
            shutil.rmtree(child, ignore_errors=True) if child.is_dir() else child.unlink(missing_ok=True)


def train(task: str | None = None, *, progress: str = "lines", **kwargs) -> Path:
    """Train (or ``resume=``) a run and return its directory; ``progress``: ``bar``, ``lines`` or ``none``.
    Keyword arguments: those of :func:`open_run`."""
    th.set_num_threads(1)  # small networks: threads cost more than they give, and workers share the cores
    session = open_run(task, **kwargs)
    with StopRequest().installed() as stop, session.run.locked():  # Ctrl-C from here on stops cleanly
        try:
            env, eval_env, model, noise = _set_up(session, stop)
        except KeyboardInterrupt as exc:
            raise KeyboardInterrupt(f"{exc}; " + (f"resume with --resume {session.run.path}" if session.resumed
                                                  else f"nothing was kept in {session.run.path}")) from None
        try:
            callback = learn(session, model, noise, eval_env, progress, stop)
        finally:
            env.close()
            eval_env.close()
    if callback.stop_requested:
        raise KeyboardInterrupt(f"training stopped at {model.num_timesteps} steps; resume with --resume "
                                f"{session.run.path}")
    return session.run.path
