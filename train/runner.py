"""``auv-mujoco train``: stable-baselines3 training with run directories that survive crashes.

A run directory holds ``config.yaml`` (resolved), ``command.txt``, ``meta.json`` (package version, git commit,
task, seed), ``checkpoints/`` (``latest.zip`` + replay buffer + VecNormalize + noise state, and periodic
``model_<steps>.zip``), ``best/best_model.zip`` (best evaluation: the task's success criterion where it has one,
else return), ``evaluations.json``, ``monitor/``
(episode CSV per worker) and ``logs/`` (``progress.csv`` and TensorBoard events). Every file is written to a
temporary name and renamed, so an interrupted write never leaves a corrupt file; Ctrl-C or an exception saves
``latest`` before leaving.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch as th
import yaml
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import auv_mujoco
from auv_mujoco.train import config as cfgmod
from auv_mujoco.train import metrics
from auv_mujoco.train.noise import DecayingOUNoise
from auv_mujoco.train.tasks import gym_id, make_env


class _SplitLR:
    """Mixin: the critic optimiser keeps its own learning rate (paper 001: actor 1e-4, critic 1e-3).

    SB3 sets one learning rate on every optimiser each update; this re-applies the critic's afterwards.
    """

    def __init__(self, *args, critic_learning_rate=None, **kwargs):
        self.critic_learning_rate = critic_learning_rate
        super().__init__(*args, **kwargs)

    def _update_learning_rate(self, optimizers):
        super()._update_learning_rate(optimizers)
        if self.critic_learning_rate is not None:
            for group in self.critic.optimizer.param_groups:
                group["lr"] = self.critic_learning_rate


class DDPGSplitLR(_SplitLR, DDPG):
    pass


class TD3SplitLR(_SplitLR, TD3):
    pass


ALGO_CLASSES = {"ddpg": DDPGSplitLR, "td3": TD3SplitLR, "sac": SAC, "ppo": PPO}
_ACT = {"relu": th.nn.ReLU, "tanh": th.nn.Tanh, "elu": th.nn.ELU}


def _atomic_save(save, path: Path) -> None:
    """``save(tmp)`` then rename: readers never see a half-written file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    save(tmp)
    written = tmp if tmp.exists() else Path(str(tmp) + ".zip")  # SB3 appends .zip when missing
    os.replace(written, path)


def _atomic_write_text(path: Path, text: str) -> None:
    _atomic_save(lambda p: Path(p).write_text(text), path)


def _git_commit() -> str:
    try:
        root = Path(auv_mujoco.__file__).resolve().parents[1]
        return subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _noise(cfg, n_actions, control_dt, seed):
    spec = cfg.get("noise")
    if not spec:
        return None
    sigma = float(spec.get("sigma", 0.1)) * 2.0  # fractions of the action range; SB3 actions span [-1, 1]
    mean, sig = np.zeros(n_actions), np.full(n_actions, sigma)
    if spec["type"] == "normal":
        return NormalActionNoise(mean, sig)
    if spec["type"] == "ou":
        return OrnsteinUhlenbeckActionNoise(mean, sig, theta=float(spec.get("theta", 0.15)), dt=control_dt)
    return DecayingOUNoise(mean, sig, theta=float(spec.get("theta", 0.15)), dt=control_dt,
                           decay=float(spec.get("decay", 0.0)), sigma_min=float(spec.get("sigma_min", 0.0)) * 2.0,
                           rng=np.random.default_rng(seed + 7919))


def build_vec_env(task, n_envs, seed, cfg, monitor_dir=None):
    if monitor_dir is not None:
        Path(monitor_dir).mkdir(parents=True, exist_ok=True)
    envs = [make_env(task, seed + i, cfg.get("task_kwargs"),
                     None if monitor_dir is None else str(Path(monitor_dir) / f"worker{i}")) for i in range(n_envs)]
    vec = SubprocVecEnv(envs, start_method="forkserver") if n_envs > 1 else DummyVecEnv(envs)
    vec.seed(seed)
    return vec


class RunCallback(BaseCallback):
    """Periodic atomic checkpoints, evaluation on held-out seeds with the best model kept, and progress."""

    def __init__(self, run_dir: Path, cfg: dict, eval_env, noise=None, wall_limit_s=None):
        super().__init__()
        self.run_dir, self.cfg, self.eval_env, self.noise = run_dir, cfg, eval_env, noise
        self.best = None
        self.history = []
        self.t0 = time.time()
        self.eval_dt = None if eval_env is None else float(eval_env.get_attr("control_dt")[0])
        self.succeeded = False  # stop_on_success: every evaluation episode met the task's criterion
        self.deadline = None if wall_limit_s is None else time.time() + wall_limit_s
        self.stop_requested = False

    def request_stop(self, signum, frame):
        # Most of the time is spent inside mj_step, in the hydrodynamics' C-level callback, where a
        # KeyboardInterrupt would be swallowed: the signal only sets a flag that the next step honours.
        self.stop_requested = True

    def _on_step(self) -> bool:
        n = self.num_timesteps
        if self.stop_requested:
            return False  # Ctrl-C / SIGTERM: stop cleanly, the final checkpoint follows
        if self.deadline is not None and time.time() > self.deadline:
            return False  # wall-clock budget spent: stop cleanly (the final checkpoint follows)
        if n % int(self.cfg.get("checkpoint_freq", 10000)) < self.training_env.num_envs:
            save_checkpoint(self.model, self.run_dir, self.noise, periodic=True)
        if self.eval_env is not None and n % int(self.cfg.get("eval_freq", 5000)) < self.training_env.num_envs:
            self.evaluate()
        return not self.succeeded

    def evaluate(self):
        """Deterministic episodes on the held-out evaluation environment; the best model is kept.

        Where the task defines the paper's success criterion (seafloor following) or signals reaching its goal
        (obstacle course, position), models are ranked by success rate, then mean criterion fraction (where
        defined), then return; otherwise by return. ``stop_on_success`` ends training
        once every evaluation episode succeeds.
        """
        if isinstance(self.model.get_env(), VecNormalize):
            self.eval_env.obs_rms = self.model.get_env().obs_rms
        rows = [self._episode() for _ in range(int(self.cfg.get("eval_episodes", 3)))]
        returns = np.array([r["return"] for r in rows])
        entry = dict(timesteps=self.num_timesteps, mean_return=float(returns.mean()), std_return=float(returns.std()),
                     wall_s=time.time(), elapsed_s=time.time() - self.t0)
        if "success" in rows[0]:
            entry["success_rate"] = float(np.mean([r["success"] for r in rows]))
            self.logger.record("eval/success_rate", entry["success_rate"])
        if "paper001_criterion_fraction" in rows[0]:
            entry["criterion_fraction"] = float(np.mean([r["paper001_criterion_fraction"] for r in rows]))
            self.logger.record("eval/criterion_fraction", entry["criterion_fraction"])
        self.history.append(entry)
        self.logger.record("eval/mean_return", entry["mean_return"])
        _atomic_write_text(self.run_dir / "evaluations.json", json.dumps(self.history, indent=1))
        score = _score(entry)
        if self.best is None or score > self.best:
            self.best = score
            _atomic_save(self.model.save, self.run_dir / "best" / "best_model.zip")
            if isinstance(self.model.get_env(), VecNormalize):
                _atomic_save(self.model.get_env().save, self.run_dir / "best" / "vecnormalize.pkl")
        if self.cfg.get("stop_on_success") and entry.get("success_rate") == 1.0:
            self.succeeded = True

    def _episode(self) -> dict:
        """One deterministic evaluation episode: its return and, where defined, the task's criterion or success."""
        env, dt = self.eval_env, self.eval_dt
        obs, done, total, t, signals = env.reset(), False, 0.0, [], {}
        while not done:
            action, _ = self.model.predict(obs, deterministic=True)
            obs, reward, dones, infos = env.step(action)
            done, total = bool(dones[0]), total + float(reward[0])
            t.append(len(t) * dt + dt)
            for key, value in infos[0].items():
                if isinstance(value, (float, int, np.floating)) and not isinstance(value, bool) \
                        and not key.startswith("reward/"):
                    signals.setdefault(key, []).append(float(value))
        out = dict(metrics.task_criterion(t, signals), **{"return": total})
        if "success" not in out and "success" in signals:  # the task signals reaching its goal
            out["success"] = bool(max(signals["success"]) > 0)
        return out


def _score(entry: dict) -> tuple:
    """Ranking of an evaluation: success rate, criterion fraction, return where the task has them."""
    if "success_rate" in entry:
        return entry["success_rate"], entry.get("criterion_fraction", 0.0), entry["mean_return"]
    return (entry["mean_return"],)


def save_checkpoint(model, run_dir: Path, noise=None, periodic=False) -> None:
    ck = run_dir / "checkpoints"
    _atomic_save(model.save, ck / "latest.zip")
    if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
        _atomic_save(model.save_replay_buffer, ck / "replay_buffer.pkl")
    if isinstance(model.get_env(), VecNormalize):
        _atomic_save(model.get_env().save, ck / "vecnormalize.pkl")
    state = dict(num_timesteps=int(model.num_timesteps))
    if isinstance(noise, DecayingOUNoise):
        state["noise"] = noise.state_dict()
    _atomic_write_text(ck / "state.json", json.dumps(state))
    if periodic:
        _atomic_save(model.save, ck / f"model_{model.num_timesteps}.zip")


def train(task: str, algo: str = "ddpg", config: str | None = None, arch: str | None = None, seed: int = 0,
          n_envs: int = 1, timesteps: int | None = None, out: str | None = None, resume: str | None = None,
          overrides=(), progress_bar: bool = True, max_minutes: float | None = None, argv=None) -> Path:
    """Train and return the run directory. ``resume``: continue that run (its configuration and seed);
    ``max_minutes``: stop cleanly after this wall-clock time."""
    th.set_num_threads(1)  # small networks: threads cost more than they give, and workers share the cores
    if resume is not None:
        run_dir = Path(resume)
        if not (run_dir / "checkpoints" / "latest.zip").exists():
            raise ValueError(f"'{resume}' is not a run directory with a checkpoint (checkpoints/latest.zip)")
        cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
        meta = json.loads((run_dir / "meta.json").read_text())
        task, algo, seed, n_envs = cfg["task"], cfg["algo"], meta["seed"], meta["n_envs"]
    else:
        gym_id(task)  # validates the name
        cfg = cfgmod.resolve(algo, task, config, arch, overrides)
        run_dir = Path(out or f"runs/{task.replace('/', '-')}-{algo}-{cfg['net_arch']}-s{seed}")
        if (run_dir / "checkpoints" / "latest.zip").exists():
            raise ValueError(f"'{run_dir}' already holds a run; use --resume {run_dir} or another --out")
        run_dir.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(run_dir / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))
        meta = dict(package_version=auv_mujoco.__version__, git_commit=_git_commit(), task=task, algo=algo,
                    seed=seed, n_envs=n_envs, gym_id=gym_id(task), started=time.strftime("%Y-%m-%dT%H:%M:%S"))
        _atomic_write_text(run_dir / "meta.json", json.dumps(meta, indent=1))
    total = int(timesteps if timesteps is not None else cfg["n_timesteps"])
    with open(run_dir / "command.txt", "a") as f:
        f.write(shlex.join(argv if argv is not None else sys.argv) + "\n")

    env = build_vec_env(task, n_envs, seed, cfg, run_dir / "monitor")
    eval_env = build_vec_env(task, 1, 10_000 + seed, cfg)  # held-out seeds
    if cfg.get("normalize"):
        opts = cfgmod.normalize_options(cfg["normalize"])
        env = VecNormalize(env, gamma=float(cfg.get("gamma", 0.99)), **opts)
        eval_env = VecNormalize(eval_env, training=False, norm_obs=opts["norm_obs"], norm_reward=False)
    control_dt = float(env.get_attr("control_dt")[0])
    noise = _noise(cfg, env.action_space.shape[0], control_dt, seed) if algo != "ppo" else None

    cls = ALGO_CLASSES[algo]
    if resume is not None:
        ck = run_dir / "checkpoints"
        if cfg.get("normalize"):
            env = VecNormalize.load(str(ck / "vecnormalize.pkl"), env.venv)
        model = cls.load(ck / "latest.zip", env=env, device="cpu")
        if (ck / "replay_buffer.pkl").exists() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(ck / "replay_buffer.pkl")
        state = json.loads((ck / "state.json").read_text())
        if isinstance(noise, DecayingOUNoise) and "noise" in state:
            noise.load_state_dict(state["noise"])
        if noise is not None:
            model.action_noise = noise
    else:
        kwargs = {k: cfg[k] for k in cfgmod._SB3_KEYS[algo] if k in cfg}
        policy_kwargs = dict(net_arch=cfgmod.parse_arch(cfg["net_arch"]), activation_fn=_ACT[cfg.get("activation",
                                                                                                       "relu")])
        if cfg.get("weight_decay"):
            policy_kwargs["optimizer_kwargs"] = dict(weight_decay=float(cfg["weight_decay"]))
        if algo in ("ddpg", "td3"):
            kwargs["critic_learning_rate"] = cfg.get("critic_learning_rate")
        if noise is not None:
            kwargs["action_noise"] = noise
        model = cls("MlpPolicy", env, seed=seed, device="cpu", policy_kwargs=policy_kwargs, verbose=0, **kwargs)
    model.set_logger(configure(str(run_dir / "logs"), ["csv", "tensorboard"]))
    wall_limit = None if max_minutes is None else 60.0 * max_minutes
    callback = RunCallback(run_dir, cfg, eval_env, noise, wall_limit_s=wall_limit)
    if resume is not None and (run_dir / "evaluations.json").exists():  # the best so far stays the bar to beat
        callback.history = json.loads((run_dir / "evaluations.json").read_text())
        callback.best = max((_score(e) for e in callback.history), default=None)
    remaining = max(0, total - model.num_timesteps)
    previous = {s: signal.signal(s, callback.request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        model.learn(remaining, callback=callback, reset_num_timesteps=False, progress_bar=progress_bar,
                    tb_log_name="tb")
        if not callback.history and not callback.stop_requested:  # a short run still gets an evaluated best
            callback.evaluate()
    finally:  # Ctrl-C, a crash or the end: the latest state is always on disk
        for s, handler in previous.items():
            signal.signal(s, handler)
        save_checkpoint(model, run_dir, noise)
        env.close()
        eval_env.close()
    if callback.stop_requested:
        raise KeyboardInterrupt(f"training stopped at {model.num_timesteps} steps; resume with --resume {run_dir}")
    return run_dir
