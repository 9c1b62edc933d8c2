"""The algorithms ``train`` builds: stable-baselines3's, DDPG / TD3 with the critic's own learning rate, and the
exploration noise of a configuration."""

from __future__ import annotations

import json
import os
import zipfile
import zlib

import numpy as np
import torch as th
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

from auv_mujoco.train import safeio
from auv_mujoco.train.noise import DecayingOUNoise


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
ACTIVATIONS = {"relu": th.nn.ReLU, "tanh": th.nn.Tanh, "elu": th.nn.ELU}


def make_noise(cfg: dict, n_actions: int, control_dt: float, seed: int):
    """The configuration's exploration noise (None without one); ``sigma``: fractions of the action range."""
    spec = cfg.get("noise")
    if not spec:
        return None
    sigma = float(spec.get("sigma", 0.1)) * 2.0  # SB3 actions span [-1, 1]
    mean, sig = np.zeros(n_actions), np.full(n_actions, sigma)
    if spec["type"] == "normal":
        return NormalActionNoise(mean, sig)
    if spec["type"] == "ou":
        return OrnsteinUhlenbeckActionNoise(mean, sig, theta=float(spec.get("theta", 0.15)), dt=control_dt)
    return DecayingOUNoise(mean, sig, theta=float(spec.get("theta", 0.15)), dt=control_dt,
                           decay=float(spec.get("decay", 0.0)), sigma_min=float(spec.get("sigma_min", 0.0)) * 2.0,
                           rng=np.random.default_rng(seed + 7919))


def _policy_module(cls) -> str:
    return cls.policy_aliases["MlpPolicy"].__module__


def check_saved_model(path, algo: str, cls=None) -> None:
    """ValueError when the SB3 zip ``path`` is not a zip or names the policy class of another algorithm than
    ``algo`` (of class ``cls``, default SB3's; an sbx-rl class for an sbx run) in its ``data`` JSON, read without
    unpickling anything (SB3 itself, given another algorithm's zip, fails deep inside with a KeyError or
    AttributeError). A zip that names none is left to SB3."""
    fd, _ = safeio.open_regular(path, "checkpoint")
    try:
        with os.fdopen(fd, "rb") as f, zipfile.ZipFile(f) as z:
            info = z.getinfo("data")
            if info.file_size > safeio.MAX_DOCUMENT_BYTES:
                raise ValueError(f"its data is larger than {safeio.MAX_DOCUMENT_BYTES} bytes")
            data = json.loads(z.read(info))
    except (zipfile.BadZipFile, zlib.error, KeyError, ValueError, RecursionError, OSError, EOFError, RuntimeError,
            NotImplementedError) as exc:  # RuntimeError: an encrypted entry; NotImplementedError: its compression
        raise ValueError(f"cannot read the checkpoint {path}: {exc!r}") from None
    policy_class = data.get("policy_class") if isinstance(data, dict) else None
    module = policy_class.get("__module__") if isinstance(policy_class, dict) else None
    if module is not None and module != _policy_module(cls or ALGO_CLASSES[algo]):
        saved = [a for a, c in ALGO_CLASSES.items() if _policy_module(c) == module]
        if module.split(".")[0] == "sbx":
            saved = [f"sbx {module.split('.')[1]}"]
        raise ValueError(f"{path} holds a {' or '.join(saved) or module} model, not a {algo} one: the algorithm "
                         f"given for it (a run's config.yaml 'algo') does not match")
