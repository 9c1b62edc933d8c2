"""Training configurations: per-algorithm YAML files in ``train/hyperparams/`` (rl-zoo style), named
configurations, ``--arch`` and ``--set key=value`` overrides, all validated (names, types and ranges:
:mod:`auv_mujoco.train.schema`) with errors that name the problem, before anything is written."""

from __future__ import annotations

import copy
from pathlib import Path

from auv_mujoco.train import schema, yamlio
from auv_mujoco.train.schema import normalize_options, parse_arch  # noqa: F401 - part of this module's API

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"
ALGOS = ("ddpg", "td3", "sac", "ppo")

# Keys passed to the stable-baselines3 constructor, per algorithm.
SB3_KEYS = {
    # DDPG: SB3 updates actor and targets every step (the paper's "target update frequency 1").
    "ddpg": {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
             "gradient_steps"},
    "sac": {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
            "gradient_steps", "ent_coef", "target_update_interval", "target_entropy", "use_sde"},
    "ppo": {"learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
            "ent_coef", "vf_coef", "max_grad_norm", "target_kl", "use_sde"},
}
SB3_KEYS["td3"] = SB3_KEYS["ddpg"] | {"policy_delay", "target_policy_noise", "target_noise_clip"}
# Keys our runner interprets. checkpoint_seconds: wall-clock interval of the "latest" checkpoint (a kill loses
# at most that much training); checkpoint_freq: steps between kept periodic models; vec_env: how the training
# environments run (schema.VEC_ENVS; default "batched"); lib: the learning library (learners.LIBS, default sb3);
# eval_seed_start: every evaluation runs the same episodes, seeds eval_seed_start.. (validation courses, to select
# checkpoints on), instead of new ones seeded from the run's.
RUN_KEYS = {"n_timesteps", "net_arch", "activation", "normalize", "eval_freq", "eval_episodes", "eval_seed_start",
            "checkpoint_freq", "checkpoint_seconds", "task_kwargs", "weight_decay", "stop_on_success", "vec_env",
            "lib"}
OFF_POLICY_KEYS = {"critic_learning_rate", "noise"}
RECORD_KEYS = {"algo", "task", "config_source"}  # written by resolve() into config.yaml
DEFAULT_CHECKPOINT_SECONDS = 60.0


def valid_keys(algo: str) -> set[str]:
    _check_algo(algo)
    return SB3_KEYS[algo] | RUN_KEYS | (OFF_POLICY_KEYS if algo != "ppo" else set())


def _check_algo(algo):
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm '{algo}'; valid: {', '.join(ALGOS)}")


def _file(algo) -> dict:
    return yamlio.load(HYPERPARAMS / f"{algo}.yml", "hyperparameter file")


def named_configs(algo: str) -> list[str]:
    return sorted(k for k in _file(algo) if "/" not in k and k != "default")


def parse_override(item: str, option: str = "--set") -> tuple[str, object]:
    """``key=value`` -> (key, value parsed as YAML: ``1e-3`` is a number); errors name ``option``."""
    if not isinstance(item, str) or "=" not in item:
        raise ValueError(f"{option} expects key=value, got {item!r}")
    key, text = item.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ValueError(f"{option} expects key=value, got {item!r}")
    return key, yamlio.loads(text, f"{option} {key}")


def _base(algo: str, task: str, config: str | None) -> tuple[dict, str]:
    table = _file(algo)
    if config is None:
        return table.get(task, table["default"]), f"{algo}.yml:{task if task in table else 'default'}"
    if config in table and "/" not in config:
        return table[config], f"{algo}.yml:{config}"
    if Path(config).suffix in (".yml", ".yaml") and Path(config).exists():
        cfg = yamlio.load(config, "configuration file")
        if cfg is None:
            cfg = {}
        if not isinstance(cfg, dict):
            raise ValueError(f"configuration file '{config}' must be a mapping of key: value")
        return cfg, str(config)
    raise ValueError(f"unknown configuration '{config}' for {algo}; valid: {', '.join(named_configs(algo))} or a "
                     f"YAML file")


def resolve(algo: str, task: str, config: str | None = None, arch: str | None = None, overrides=()) -> dict:
    """The full configuration of a run: task defaults or a named / file configuration, then overrides."""
    _check_algo(algo)
    cfg, source = _base(algo, task, config)
    cfg = copy.deepcopy(cfg)
    for item in overrides:
        key, value = parse_override(item)
        target = cfg
        *parents, leaf = key.split(".")
        for p in parents:
            target = target.setdefault(p, {})
            if not isinstance(target, dict):
                raise ValueError(f"--set {key}: '{p}' is not a mapping")
        target[leaf] = value
    if arch is not None:
        cfg["net_arch"] = arch
    validate(algo, cfg, task)
    cfg["net_arch"] = "-".join(str(n) for n in parse_arch(cfg.get("net_arch", "64-64")))
    return dict(cfg, algo=algo, task=task, config_source=source)


def validate(algo: str, cfg: dict, task: str | None = None) -> None:
    """Every key known for ``algo``, of its type and in its range; ``task_kwargs`` accepted by ``task``."""
    keys = valid_keys(algo)
    bad = sorted(set(cfg) - keys - RECORD_KEYS)
    if bad:
        raise ValueError(f"unknown configuration key(s) {bad} for {algo}; valid keys: {', '.join(sorted(keys))}")
    for key, value in cfg.items():
        if key in schema.RULES:
            schema.check(key, value, schema.RULES[key])
    if cfg.get("noise") is not None:
        schema.check_noise(cfg["noise"])
    parse_arch(cfg.get("net_arch", "64-64"))
    if "normalize" in cfg:
        normalize_options(cfg["normalize"])
    if cfg.get("lib", "sb3") != "sb3":  # the library installed and training this algorithm, before anything starts
        from auv_mujoco.train.learners import check_lib

        check_lib(algo, cfg["lib"])
    if algo == "ppo" and cfg.get("batch_size", 64) < 2:
        raise ValueError(f"configuration key 'batch_size' = {cfg['batch_size']!r}: PPO needs at least 2")
    if "task_kwargs" in cfg:
        from auv_mujoco.train.envs import check_task_kwargs

        if task is None:
            raise ValueError("task_kwargs needs the task to check them against")
        check_task_kwargs(task, cfg["task_kwargs"])
