"""Training configurations: per-algorithm YAML files in ``train/hyperparams/`` (rl-zoo style), named
configurations, ``--arch`` and ``--set key=value`` overrides, all validated with errors that name the problem."""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"
ALGOS = ("ddpg", "td3", "sac", "ppo")

# Keys passed to the stable-baselines3 constructor, per algorithm.
_SB3_KEYS = {
    # DDPG: SB3 updates actor and targets every step (the paper's "target update frequency 1").
    "ddpg": {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
             "gradient_steps"},
    "sac": {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
            "gradient_steps", "ent_coef", "target_update_interval", "target_entropy", "use_sde"},
    "ppo": {"learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
            "ent_coef", "vf_coef", "max_grad_norm", "target_kl", "use_sde"},
}
_SB3_KEYS["td3"] = _SB3_KEYS["ddpg"] | {"policy_delay", "target_policy_noise", "target_noise_clip"}
# Keys our runner interprets.
_RUN_KEYS = {"n_timesteps", "net_arch", "activation", "normalize", "eval_freq", "eval_episodes",
             "checkpoint_freq", "task_kwargs", "weight_decay", "stop_on_success"}
_OFF_POLICY_KEYS = {"critic_learning_rate", "noise"}
NOISE_KEYS = {"type", "sigma", "theta", "decay", "sigma_min"}
NOISE_TYPES = ("normal", "ou", "decaying_ou")
ACTIVATIONS = ("relu", "tanh", "elu")


NORMALIZE_KEYS = ("norm_obs", "norm_reward")


def normalize_options(value) -> dict:
    """``normalize: true`` (observations and rewards) or ``{norm_obs: .., norm_reward: ..}`` -> VecNormalize's."""
    if isinstance(value, bool):
        return dict(norm_obs=value, norm_reward=value)
    if not isinstance(value, dict) or set(value) - set(NORMALIZE_KEYS):
        raise ValueError(f"bad normalize setting {value!r}: true, false or a mapping of {', '.join(NORMALIZE_KEYS)}")
    return dict(norm_obs=bool(value.get("norm_obs", True)), norm_reward=bool(value.get("norm_reward", True)))


def valid_keys(algo: str) -> set[str]:
    _check_algo(algo)
    return _SB3_KEYS[algo] | _RUN_KEYS | (_OFF_POLICY_KEYS if algo != "ppo" else set())


def _check_algo(algo):
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm '{algo}'; valid: {', '.join(ALGOS)}")


def _file(algo) -> dict:
    with open(HYPERPARAMS / f"{algo}.yml") as f:
        return yaml.safe_load(f)


def named_configs(algo: str) -> list[str]:
    return sorted(k for k in _file(algo) if "/" not in k and k != "default")


def parse_arch(arch) -> list[int]:
    """``"100-50-25"`` or ``[100, 50, 25]`` -> ``[100, 50, 25]``."""
    if isinstance(arch, str):
        try:
            layers = [int(x) for x in arch.split("-")]
        except ValueError:
            raise ValueError(f"bad architecture '{arch}': expected hidden sizes like 100-50-25") from None
    else:
        layers = [int(x) for x in arch]
    if not layers or any(n <= 0 for n in layers):
        raise ValueError(f"bad architecture '{arch}': hidden sizes must be positive integers")
    return layers


def _parse_value(text: str):
    value = yaml.safe_load(text)
    return value


def resolve(algo: str, task: str, config: str | None = None, arch: str | None = None,
            overrides=()) -> dict:
    """The full configuration of a run: task defaults or a named / file configuration, then overrides."""
    _check_algo(algo)
    table = _file(algo)
    if config is None:
        cfg = table.get(task, table["default"])
        source = f"{algo}.yml:{task if task in table else 'default'}"
    elif config in table and "/" not in config:
        cfg, source = table[config], f"{algo}.yml:{config}"
    elif Path(config).suffix in (".yml", ".yaml") and Path(config).exists():
        with open(config) as f:
            cfg, source = yaml.safe_load(f) or {}, str(config)
    else:
        raise ValueError(f"unknown configuration '{config}' for {algo}; valid: "
                         f"{', '.join(named_configs(algo))} or a YAML file")
    cfg = copy.deepcopy(cfg)
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"--set expects key=value, got '{item}'")
        key, text = item.split("=", 1)
        target = cfg
        *parents, leaf = key.split(".")
        for p in parents:
            target = target.setdefault(p, {})
        target[leaf] = _parse_value(text)
    if arch is not None:
        cfg["net_arch"] = arch
    validate(algo, cfg)
    cfg["net_arch"] = "-".join(str(n) for n in parse_arch(cfg.get("net_arch", "64-64")))
    return dict(cfg, algo=algo, task=task, config_source=source)


def validate(algo: str, cfg: dict) -> None:
    keys = valid_keys(algo)
    bad = sorted(set(cfg) - keys - {"algo", "task", "config_source"})
    if bad:
        raise ValueError(f"unknown configuration key(s) {bad} for {algo}; valid keys: {', '.join(sorted(keys))}")
    if "noise" in cfg:
        noise = cfg["noise"] or {}
        bad = sorted(set(noise) - NOISE_KEYS)
        if bad:
            raise ValueError(f"unknown noise key(s) {bad}; valid: {', '.join(sorted(NOISE_KEYS))}")
        if noise.get("type") not in NOISE_TYPES:
            raise ValueError(f"unknown noise type {noise.get('type')!r}; valid: {', '.join(NOISE_TYPES)}")
    if cfg.get("activation", "relu") not in ACTIVATIONS:
        raise ValueError(f"unknown activation {cfg['activation']!r}; valid: {', '.join(ACTIVATIONS)}")
    parse_arch(cfg.get("net_arch", "64-64"))
    if "normalize" in cfg:
        normalize_options(cfg["normalize"])
