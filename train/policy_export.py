"""Exporting a stable-baselines3 or sbx-rl model to the safe policy format (:mod:`auv_mujoco.train.policy_format`):
the deterministic actor, rebuilt layer by layer, with SB3's pre- and post-processing (sbx shares them)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from auv_mujoco.train import learners
from auv_mujoco.train.policy_format import (
    ACTIVATIONS,
    FORMAT,
    FORMAT_VERSION,
    SPEC,
    WEIGHTS,
    ExportedActor,
    load_exported,
    validate,
)
from auv_mujoco.train.rundir import atomic_save
from auv_mujoco.train.trust import digest


def _algo_of(model) -> str:
    if learners.lib_of(model) == "sbx":  # sbx-rl: the same names, its own classes
        import sbx

        for name, cls in (("ddpg", sbx.DDPG), ("td3", sbx.TD3), ("sac", sbx.SAC)):  # DDPG subclasses TD3: first
            if isinstance(model, cls):
                return name
        raise ValueError(f"cannot export an sbx {type(model).__name__}: only DDPG, TD3 and SAC are supported")
    from stable_baselines3 import DDPG, PPO, SAC, TD3

    for name, cls in (("ddpg", DDPG), ("td3", TD3), ("sac", SAC), ("ppo", PPO)):  # DDPG subclasses TD3: first
        if isinstance(model, cls):
            return name
    raise ValueError(f"cannot export a {type(model).__name__}: only DDPG, TD3, SAC and PPO models are supported")


def _walk(module, layers: list, tensors: dict) -> None:
    """Append the modules of ``module`` (a Sequential, Linear or activation) to ``layers`` in forward order."""
    from torch import nn

    if isinstance(module, nn.Sequential):
        for child in module:
            _walk(child, layers, tensors)
        return
    k = len(layers)
    if type(module) is nn.Linear:
        tensors[f"layers.{k}.weight"] = module.weight.detach().cpu().contiguous()
        if module.bias is not None:
            tensors[f"layers.{k}.bias"] = module.bias.detach().cpu().contiguous()
        layers.append(dict(type="linear", **{"in": module.in_features}, out=module.out_features,
                           bias=module.bias is not None))
    elif type(module) is nn.ReLU:
        layers.append(dict(type="relu"))
    elif type(module) is nn.Tanh:
        layers.append(dict(type="tanh"))
    elif type(module) is nn.ELU:
        layers.append(dict(type="elu", alpha=float(module.alpha)))
    elif type(module) is nn.Hardtanh:
        layers.append(dict(type="hardtanh", min_val=float(module.min_val), max_val=float(module.max_val)))
    elif type(module) in (nn.Identity, nn.Flatten):
        return
    else:
        raise ValueError(f"cannot export a policy with a {type(module).__name__} layer (MLP policies only)")


def _sbx_actor_layers(model, algo: str) -> tuple[list, dict, bool]:
    """The deterministic actor of an sbx-rl model from its flax parameters: its hidden Dense layers with the
    activation, the output Dense (SAC: the mean's, the first after the hidden ones), then tanh (DDPG and TD3's
    squashing, the mode of SAC's squashed Gaussian). Kernels are (in, out): transposed into linear weights."""
    import numpy as np
    import torch

    policy = model.policy
    params = policy.actor_state.params["params"]
    hidden = list(policy.net_arch_pi)
    dense = [params[f"Dense_{i}"] for i in range(len(hidden) + 1)]
    act = getattr(policy.activation_fn, "__name__", "")
    if act not in ACTIVATIONS:
        raise ValueError(f"cannot export an sbx policy with activation {policy.activation_fn!r}")
    layers, tensors = [], {}
    for i, p in enumerate(dense):
        kernel, bias = np.asarray(p["kernel"], dtype=np.float32), np.asarray(p["bias"], dtype=np.float32)
        k = len(layers)
        tensors[f"layers.{k}.weight"] = torch.from_numpy(np.array(kernel.T, order="C"))  # writable copies
        tensors[f"layers.{k}.bias"] = torch.from_numpy(np.array(bias))
        layers.append(dict(type="linear", **{"in": int(kernel.shape[0])}, out=int(kernel.shape[1]), bias=True))
        if i < len(hidden):
            layers.append(dict(type=act, alpha=1.0) if act == "elu" else dict(type=act))
    layers.append(dict(type="tanh"))
    return layers, tensors, True


def _actor_layers(model, algo: str) -> tuple[list, dict, bool]:
    """The deterministic actor of ``model`` as (layers, tensors, squashed) — see the module docstring."""
    if learners.lib_of(model) == "sbx":
        return _sbx_actor_layers(model, algo)
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = model.policy
    layers, tensors = [], {}
    if algo in ("ddpg", "td3"):
        actor = policy.actor
        _check_extractor(actor.features_extractor, FlattenExtractor)
        _walk(actor.mu, layers, tensors)
        squashed = bool(actor.squash_output)
    elif algo == "sac":
        actor = policy.actor
        _check_extractor(actor.features_extractor, FlattenExtractor)
        _walk(actor.latent_pi, layers, tensors)
        _walk(actor.mu, layers, tensors)
        layers.append(dict(type="tanh"))  # the mode of SAC's squashed Gaussian (gSDE: its tanh bijector)
        squashed = bool(actor.squash_output)
    else:
        from stable_baselines3.common.distributions import DiagGaussianDistribution, StateDependentNoiseDistribution

        if not isinstance(policy.action_dist, (DiagGaussianDistribution, StateDependentNoiseDistribution)):
            raise ValueError(f"cannot export a PPO policy with a {type(policy.action_dist).__name__} "
                             "(continuous actions only)")
        _check_extractor(policy.pi_features_extractor, FlattenExtractor)
        _walk(policy.mlp_extractor.policy_net, layers, tensors)
        _walk(policy.action_net, layers, tensors)
        squashed = bool(policy.squash_output)
        bijector = getattr(policy.action_dist, "bijector", None)
        if squashed != (bijector is not None):
            raise ValueError("cannot export a PPO policy whose squash_output and distribution disagree")
        if squashed:
            layers.append(dict(type="tanh"))
    if not any(x["type"] == "linear" for x in layers):
        raise ValueError("cannot export a policy without a linear layer")
    return layers, tensors, squashed


def _check_extractor(extractor, cls) -> None:
    if type(extractor) is not cls:
        raise ValueError(f"cannot export a policy with a {type(extractor).__name__} features extractor "
                         "(flat Box observations only)")


def _floats(values, what: str) -> list[float]:
    out = [float(v) for v in np.asarray(values).ravel()]
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what} is not finite")
    return out


def export(model, folder, obs_rms=None, clip_obs: float = 10.0, epsilon: float = 1e-8) -> Path:
    """Write ``policy.safetensors`` and ``policy.json`` of ``model`` (an SB3 DDPG / TD3 / SAC / PPO model with an MLP
    policy on a flat Box observation) into ``folder``; returns the ``policy.json`` path.

    ``obs_rms``: the observation statistics the model was trained on (``VecNormalize.obs_rms``, anything with
    ``mean`` and ``var``, or a ``{"mean", "var"}`` mapping), None without normalisation; ``clip_obs`` and
    ``epsilon``: VecNormalize's. Each file is written to a temporary name and renamed; ``policy.json`` (written
    last) names the digest of the tensors it goes with.
    """
    from gymnasium import spaces
    from safetensors.torch import save_file

    algo = _algo_of(model)
    obs_space, act_space = model.observation_space, model.action_space
    if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
        raise ValueError(f"cannot export a policy on observations {obs_space}: a flat Box only")
    if not isinstance(act_space, spaces.Box):
        raise ValueError(f"cannot export a policy on actions {act_space}: a Box only")
    layers, tensors, squashed = _actor_layers(model, algo)
    import torch

    if any(t.dtype != torch.float32 for t in tensors.values()):
        raise ValueError("cannot export a policy whose weights are not float32")
    n_obs, n_act = int(obs_space.shape[0]), int(np.prod(act_space.shape))
    normalisation = None
    if obs_rms is not None:
        mean = obs_rms["mean"] if isinstance(obs_rms, dict) else obs_rms.mean
        var = obs_rms["var"] if isinstance(obs_rms, dict) else obs_rms.var
        if np.shape(mean) != (n_obs,) or np.shape(var) != (n_obs,):
            raise ValueError(f"observation statistics of shape {np.shape(mean)} / {np.shape(var)} for "
                             f"observations {obs_space.shape}")
        normalisation = dict(mean=_floats(mean, "obs_rms.mean"), var=_floats(var, "obs_rms.var"),
                             clip_obs=float(clip_obs), epsilon=float(epsilon))
    spec = dict(format=FORMAT, format_version=FORMAT_VERSION, algo=algo, observation_shape=[n_obs],
                action_shape=[int(n) for n in act_space.shape],
                net_arch=[x["out"] for x in layers if x["type"] == "linear"][:-1],
                activation=next((x["type"] for x in layers if x["type"] in ACTIVATIONS), None),
                layers=layers, obs_normalization=normalisation,
                action=dict(postprocess="unscale" if squashed else "clip", dtype=str(act_space.dtype),
                            low=_floats(act_space.low, "action low"), high=_floats(act_space.high, "action high")))
    validate(spec, {k: tuple(v.shape) for k, v in tensors.items()})
    if spec["layers"][-1]["type"] == "linear" and spec["layers"][-1]["out"] != n_act:
        raise ValueError(f"the actor gives {spec['layers'][-1]['out']} outputs for {n_act} actions")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_save(lambda p: save_file(tensors, str(p), metadata=dict(format=FORMAT)), folder / WEIGHTS)
    spec["weights_sha256"] = digest(folder / WEIGHTS)
    atomic_save(lambda p: Path(p).write_text(json.dumps(spec, indent=1, allow_nan=False) + "\n"), folder / SPEC)
    return folder / SPEC


def actor_of(model, obs_rms=None, clip_obs: float = 10.0, epsilon: float = 1e-8) -> ExportedActor:
    """The :class:`ExportedActor` of an SB3 model in memory (what :func:`export` then :func:`load_exported`
    give, without the files)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        export(model, tmp, obs_rms, clip_obs, epsilon)
        return load_exported(tmp)
