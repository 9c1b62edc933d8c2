"""PPO on the MuJoCo Warp backend, with rsl_rl (ETH Zurich / NVIDIA's PPO on batched torch tensors, Isaac Lab's).

    auv-mujoco train seafloor_following/fast --backend warp --n-envs 4096 --device cuda:0 --timesteps 50000000

:class:`RslRlEnv` presents a :class:`~auv_mujoco.tasks.warp_env.WarpVectorEnv` as rsl_rl's ``VecEnv`` (observations
in a TensorDict, ``dones``, ``time_outs`` for bootstrapping truncated episodes); :func:`train` runs rsl_rl's
``OnPolicyRunner`` in a run directory: ``config.json``, rsl_rl's checkpoints ``model_<iteration>.pt`` every
``save_interval`` iterations and on an interrupt, a wall-clock limit, ``--resume`` from the latest checkpoint, and
the validation of the final policy on fixed seeds (our criterion, :func:`evaluate`) in ``evaluation.json``.
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from pathlib import Path

import torch

from auv_mujoco.train import trust
from auv_mujoco.train.rundir import atomic_write

#: rsl_rl's runner configuration; PPO's hyperparameters are rsl_rl's defaults except where a comment says why.
DEFAULTS = {
    "num_steps_per_env": 32,
    "save_interval": 50,
    "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
    "actor": {"class_name": "MLPModel", "hidden_dims": [64, 64], "activation": "elu",
              "obs_normalization": True,  # dz spans +-50 m, the sines +-1
              "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.5}},  # actions in [-1, 1]
    "critic": {"class_name": "MLPModel", "hidden_dims": [64, 64], "activation": "elu", "obs_normalization": True},
    "algorithm": {"class_name": "PPO", "num_learning_epochs": 5, "num_mini_batches": 4, "learning_rate": 1e-3,
                  "schedule": "adaptive", "desired_kl": 0.01, "gamma": 0.99, "lam": 0.95, "entropy_coef": 0.005,
                  "clip_param": 0.2, "value_loss_coef": 1.0, "max_grad_norm": 1.0},
    "multi_gpu": None,
    "logger": "tensorboard",
}
_CHECKPOINT = re.compile(r"model_(\d+)\.pt$")
#: ``train --backend warp --set KEY=VALUE``: the task's constants, and the final validation's size and first seed
TASK_KEYS = ("time_limit", "c", "depth_offset", "pitch_offset")
SET_KEYS = (*TASK_KEYS, "validation_envs", "validation_seed")


class RslRlEnv:
    """rsl_rl's ``VecEnv`` interface over a :class:`WarpVectorEnv` (duck-typed: rsl_rl checks no base class)."""

    def __init__(self, env):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = int(env.single_action_space.shape[0])
        self.max_episode_length = env.max_steps
        self.device = env.device
        self.cfg = {"domain": env.domain, "task": env.task_name, "num_envs": env.num_envs}
        self._obs = None

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.env._steps

    @episode_length_buf.setter
    def episode_length_buf(self, value) -> None:
        self.env._steps[:] = value

    def _dict(self, obs):
        from tensordict import TensorDict

        return TensorDict({"policy": obs}, batch_size=[self.num_envs], device=self.device)

    def get_observations(self):
        if self._obs is None:
            self._obs = self.env.reset()[0]
        return self._dict(self._obs)

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        self._obs = obs
        done = terminated | truncated
        return self._dict(obs), reward, done.to(torch.long), {"time_outs": truncated}


class NotARunDirectory(FileNotFoundError, ValueError):
    """A directory without a ``--backend warp`` run's files (a ValueError too: the CLI prints it in one line)."""


def _record(run_dir: Path) -> dict:
    path = run_dir / "config.json"
    if not path.is_file():
        raise NotARunDirectory(f"{run_dir} is not a --backend warp run directory: no config.json")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path} cannot be read: {e}") from None


def _open_run(out: Path, domain: str, name: str, resume: bool, hidden, num_envs: int, seed: int, task_kwargs):
    """``(runner config, num_envs, seed, task_kwargs)`` of a new run (refused over a non-empty directory) or of
    the run being resumed (its record's; refused for another task)."""
    if resume:
        record = _record(out)
        if (record["domain"], record["task"]) != (domain, name):
            raise ValueError(f"{out} is a run of {record['domain']}/{record['task']}, not {domain}/{name}")
        return record["runner"], record["num_envs"], record["seed"], dict(record.get("task_kwargs") or {})
    if out.exists() and any(out.iterdir()):
        raise FileExistsError(f"{out} exists and is not empty; pass resume=True (--resume) to continue it")
    if not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    cfg = json.loads(json.dumps(DEFAULTS))
    if hidden is not None:
        cfg["actor"]["hidden_dims"] = cfg["critic"]["hidden_dims"] = [int(h) for h in hidden]
    return cfg, num_envs, seed, dict(task_kwargs or {})


def _latest_checkpoint(out: Path) -> Path | None:
    found = [(int(m.group(1)), p) for p in out.glob("model_*.pt") if (m := _CHECKPOINT.search(p.name))]
    return max(found)[1] if found else None


def _signed_saves(runner, out: Path) -> None:
    """Make ``runner.save`` (rsl_rl's, also called inside ``learn``) atomic, and sign each checkpoint into the run's
    manifest: they are pickles (``torch.load(weights_only=False)``), loaded only when this machine wrote them."""
    save = runner.save

    def signed_save(path, infos=None):
        path = Path(path)
        tmp = path.with_name(f".{path.name}.tmp")
        save(str(tmp), infos)
        os.replace(tmp, path)  # a kill mid-write leaves the previous checkpoint the latest
        manifest = trust.read_manifest(out)
        files = dict(manifest["files"]) if manifest and trust.verified(manifest) else {}
        files[path.name] = trust.digest(path)
        atomic_write(out / trust.MANIFEST, json.dumps(trust.signed({"kind": "warp-ppo"}, files), indent=1))

    runner.save = signed_save


def _load_latest(runner, out: Path, trust_files: bool, map_location: str | None = None) -> Path | None:
    """Load the run's latest checkpoint into ``runner`` (UntrustedFileError unless this machine wrote it, or
    ``trust_files``); None when it has none."""
    latest = _latest_checkpoint(out)
    if latest is not None:
        trust.check_file(latest, trust.read_manifest(out), trust_files)
        runner.load(str(latest), map_location=map_location)
    return latest


def train(task: str, out: str | Path, *, num_envs: int = 4096, timesteps: int = 10_000_000, seed: int = 0,
          device: str = "cpu", max_minutes: float | None = None, resume: bool = False, hidden=None,
          task_kwargs: dict | None = None, validation_seed: int = 400_000, validation_envs: int = 64,
          trust_files: bool = False) -> dict:
    """Train PPO on ``task`` (a Warp-backed ``domain/task``, with ``task_kwargs``) into ``out``; returns the final
    evaluation on ``validation_envs`` worlds from ``validation_seed``. ``trust_files``: resume from a checkpoint
    this machine did not write."""
    from rsl_rl.runners import OnPolicyRunner

    from auv_mujoco.tasks import resolve
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    domain, name = resolve(task)
    out = Path(out)
    cfg, num_envs, seed, task_kwargs = _open_run(out, domain, name, resume, hidden, num_envs, seed, task_kwargs)
    torch.manual_seed(seed)
    env = RslRlEnv(WarpVectorEnv(num_envs, domain, name, device=device, task_kwargs=task_kwargs))
    env.env.reset(seed=seed)
    env._obs = env.env._obs.clone()
    atomic_write(out / "config.json", json.dumps(dict(domain=domain, task=name, num_envs=num_envs, seed=seed,
                                                      device=device, task_kwargs=task_kwargs, runner=cfg),
                                                 indent=1) + "\n")
    runner = OnPolicyRunner(env, json.loads(json.dumps(cfg)), log_dir=str(out), device=str(env.device))
    _signed_saves(runner, out)
    if resume:
        _load_latest(runner, out, trust_files)
    done_it = 0 if runner.current_learning_iteration is None else runner.current_learning_iteration + 1
    iterations = max(0, math.ceil(timesteps / (num_envs * cfg["num_steps_per_env"])) - done_it)
    deadline = None if max_minutes is None else time.monotonic() + 60.0 * max_minutes

    class _Stop(Exception):
        pass

    def stop_at_deadline(r, it, loss, stats):
        if deadline is not None and time.monotonic() > deadline:
            raise _Stop

    runner.iteration_callbacks.append(stop_at_deadline)
    try:
        runner.learn(iterations)
    except (_Stop, KeyboardInterrupt):
        pass  # a stop by time or Ctrl-C: the last finished iteration is saved below
    finally:
        if runner.current_learning_iteration is not None:
            runner.save(str(out / f"model_{runner.current_learning_iteration}.pt"))
    policy = runner.get_inference_policy(device=str(env.device))
    result = evaluate(policy, domain, name, validation_envs, validation_seed, device, task_kwargs)
    result.update(iterations=runner.current_learning_iteration, env_steps=(
        (runner.current_learning_iteration or 0) + 1) * num_envs * cfg["num_steps_per_env"])
    (out / "evaluation.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


@torch.inference_mode()
def evaluate(policy, domain: str, task: str, num_envs: int = 64, seed: int = 400_000, device: str = "cpu",
             task_kwargs: dict | None = None) -> dict:
    """One episode per world from ``reset(seed)``, the policy's mean action: the task's success rate (seafloor
    following: our criterion, and its mean fraction), the episodes that terminated (seafloor following: crashes) and
    the mean return (``policy``: obs TensorDict -> action tensor)."""
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    env = WarpVectorEnv(num_envs, domain, task, device=device, task_kwargs=task_kwargs)
    obs, _ = env.reset(seed=seed)
    from tensordict import TensorDict

    finished = torch.zeros(num_envs, dtype=torch.bool, device=env.device)
    ret = torch.zeros(num_envs, device=env.device)
    success = torch.zeros_like(finished)
    fraction = torch.zeros(num_envs, device=env.device)
    crashed = torch.zeros_like(finished)
    for _ in range(env.max_steps):
        action = policy(TensorDict({"policy": obs}, batch_size=[num_envs], device=env.device))
        obs, reward, terminated, truncated, info = env.step(action)
        live = ~finished
        ret += torch.where(live, reward, 0.0)
        ended = live & (terminated | truncated)
        success |= ended & info["success"]
        if "criterion_fraction" in info:  # seafloor following's
            fraction = torch.where(ended, info["criterion_fraction"].float(), fraction)
        crashed |= ended & terminated
        finished |= ended
    env.close()
    out = dict(task=f"{domain}/{task}", episodes=num_envs, seed=seed, success_rate=float(success.float().mean()),
               terminated=int(crashed.sum()), mean_return=float(ret.mean()))
    if domain == "seafloor_following":
        out.update(mean_criterion_fraction=float(fraction.mean()), crashes=out["terminated"])
    return out


def load_policy(run_dir: str | Path, device: str = "cpu", trust_files: bool = False):
    """The latest checkpoint's policy of a ``train --backend warp`` run (obs TensorDict -> mean action); its
    checkpoint must be one this machine wrote, unless ``trust_files``."""
    from rsl_rl.runners import OnPolicyRunner

    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    run_dir = Path(run_dir)
    record = _record(run_dir)
    if _latest_checkpoint(run_dir) is None:
        raise NotARunDirectory(f"{run_dir} holds no checkpoint (model_<iteration>.pt)")
    env = RslRlEnv(WarpVectorEnv(1, record["domain"], record["task"], device=device,
                                 task_kwargs=record.get("task_kwargs")))
    runner = OnPolicyRunner(env, json.loads(json.dumps(record["runner"])), log_dir=None, device=str(env.device))
    latest = _load_latest(runner, run_dir, trust_files, map_location=str(env.device))
    return runner.get_inference_policy(device=str(env.device)), record, latest


def evaluate_run(run_dir: str | Path, episodes: int = 64, seed: int = 100_000, device: str = "cpu",
                 trust_files: bool = False) -> dict:
    """:func:`evaluate` of a run's latest checkpoint, ``episodes`` worlds from ``seed``."""
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    policy, record, latest = load_policy(run_dir, device, trust_files)
    result = evaluate(policy, record["domain"], record["task"], episodes, seed, device, record.get("task_kwargs"))
    result["checkpoint"] = str(latest)
    return result
