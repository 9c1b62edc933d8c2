"""The learning libraries a configuration's ``lib`` names: stable-baselines3 (``sb3``, PyTorch, the default) or sbx-rl
(``sbx``: SB3's API, loop, buffers and noise objects, its networks and updates in JAX, jit-compiled).

The same configuration means the same algorithm in both: DDPG and TD3 keep the critic's own learning rate (sbx's
``qf_learning_rate``), the weight decay is L2 added to the gradient before Adam (torch Adam's ``weight_decay``;
``optax.add_decayed_weights`` then ``optax.adam``), the networks and activations are the configuration's. What
differs is the arithmetic (JAX float32 against torch float32) and the initialisation (flax's lecun-normal kernels and
zero biases against torch's kaiming-uniform): a run of one library is not bit-comparable with the other's.
``benchmarks/bench_learners.json`` measures both.
"""

from __future__ import annotations

import importlib.util
import os

from auv_mujoco.outputs import user_cache

LIBS = ("sb3", "sbx")
SBX_ALGOS = ("ddpg", "td3", "sac")
SBX_MISSING = "lib sbx needs sbx-rl (JAX): pip install 'auv_mujoco[sbx]'"
JAX_CACHE_BYTES = 256 * 2**20  # least recently used entries go past this; a run of paper001-ddpg writes ~0.5 MB


def _sbx():
    try:
        import sbx
    except ImportError as exc:
        raise ValueError(f"{SBX_MISSING} ({exc})") from None
    persistent_jax_cache()
    return sbx


def persistent_jax_cache() -> str | None:
    """Keep XLA's compiled programs between processes: a new sbx run, or a resumed one, skips the ~60 compilations
    of its networks and updates (half of a 300-step run's time here). The folder is ``$JAX_COMPILATION_CACHE_DIR``
    (JAX's own setting) or the user's cache; size-bounded, so entries are read and written under JAX's file lock
    (processes share it). An unwritable folder leaves it off. Returns the folder in use, or None."""
    import jax

    path = jax.config.jax_compilation_cache_dir or user_cache("jax")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK | os.X_OK):
        return None
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_compilation_cache_max_size", JAX_CACHE_BYTES)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)  # also the many small ones of a set-up
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path


def check_lib(algo: str, lib: str) -> None:
    """``lib`` known, installed and training ``algo``, without importing it (JAX takes seconds): a sweep checks
    every trial's configuration before it starts one. ValueError naming the valid ones."""
    if lib not in LIBS:
        raise ValueError(f"unknown lib {lib!r}; valid: {', '.join(LIBS)}")
    if lib == "sbx":
        if algo not in SBX_ALGOS:
            raise ValueError(f"lib sbx trains {', '.join(SBX_ALGOS)}, not {algo}: use lib sb3")
        if importlib.util.find_spec("sbx") is None:
            raise ValueError(f"{SBX_MISSING} (no module named 'sbx')")


def algo_class(algo: str, lib: str = "sb3"):
    """The model class of ``algo`` in ``lib``; ValueError naming the valid ones."""
    check_lib(algo, lib)
    if lib == "sb3":
        from auv_mujoco.train.algos import ALGO_CLASSES

        return ALGO_CLASSES[algo]
    sbx = _sbx()
    return {"ddpg": sbx.DDPG, "td3": sbx.TD3, "sac": sbx.SAC}[algo]


def lib_of(model) -> str:
    """``"sbx"`` for an sbx-rl model, ``"sb3"`` otherwise."""
    return "sbx" if type(model).__module__.split(".")[0] == "sbx" else "sb3"


def _decayed_adam(weight_decay: float):
    """Adam with L2 weight decay added to the gradient, as torch's ``Adam(weight_decay=...)``."""
    import optax

    def make(learning_rate, b1: float = 0.9, b2: float = 0.999, eps: float = 1e-8):  # named: optax injects them
        return optax.chain(optax.add_decayed_weights(weight_decay), optax.adam(learning_rate, b1=b1, b2=b2, eps=eps))

    return make


def rollout_gradient_steps(gradient_steps: int, n_envs: int) -> int:
    """SB3's ``gradient_steps`` (updates per rollout of ``train_freq`` steps of every env) for a configuration's
    ``gradient_steps`` per step of one env: the update-to-data ratio does not change with the number of envs.
    -1 (SB3's "as many as steps collected") is already per env step."""
    return gradient_steps if gradient_steps < 0 else gradient_steps * n_envs


def model_arguments(lib: str, algo: str, cfg: dict, kwargs: dict, net_arch, activation: str,
                    n_envs: int = 1) -> tuple[dict, dict]:
    """``(constructor keyword arguments, policy_kwargs)`` of ``lib`` from the library-neutral ``kwargs`` (the
    configuration's SB3 keys), ``net_arch`` and ``activation``, for ``n_envs`` training envs; the critic's rate,
    the weight decay and the gradient steps (per env step in a configuration) mapped."""
    kwargs = dict(kwargs)
    if "gradient_steps" in kwargs:
        kwargs["gradient_steps"] = rollout_gradient_steps(int(kwargs["gradient_steps"]), n_envs)
    critic_lr = cfg.get("critic_learning_rate")
    wd = float(cfg.get("weight_decay") or 0.0)
    if lib == "sb3":
        from auv_mujoco.train.algos import ACTIVATIONS

        policy_kwargs = dict(net_arch=net_arch, activation_fn=ACTIVATIONS[activation])
        if wd:
            policy_kwargs["optimizer_kwargs"] = dict(weight_decay=wd)
        if algo in ("ddpg", "td3"):
            kwargs["critic_learning_rate"] = critic_lr
        return dict(kwargs, device="cpu"), policy_kwargs
    import flax.linen as nn

    policy_kwargs = dict(net_arch=net_arch, activation_fn={"relu": nn.relu, "tanh": nn.tanh, "elu": nn.elu}[activation])
    if wd:
        policy_kwargs["optimizer_class"] = _decayed_adam(wd)
    if algo in ("ddpg", "td3", "sac"):
        # sbx's critic rate: given, or the actor's (SB3's single rate); None would be its own 1e-3 for DDPG
        kwargs["qf_learning_rate"] = float(critic_lr if critic_lr is not None else kwargs.get("learning_rate", 3e-4))
    return kwargs, policy_kwargs
