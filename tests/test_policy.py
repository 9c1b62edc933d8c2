"""Policies without pickles: the safe export acts bit for bit as the SB3 model it came from, a released folder loads
with no unpickling at all, and a run directory's pickles load only when this machine wrote them or with --trust."""

import base64
import io
import json
import pickle
import zipfile
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch
import yaml
from gymnasium import spaces

from auv_mujoco.train import policy as policy_mod
from auv_mujoco.train import trust
from auv_mujoco.train.evaluate import evaluate, run_episode
from auv_mujoco.train.policy import Policy, PolicyFormatError, export, load_exported, load_policy

POLICIES = Path(__file__).resolve().parents[1] / "experiments" / "policies"


@pytest.fixture(autouse=True)
def _key_dir(tmp_path, monkeypatch):
    """This machine's signing key in a temporary folder (never the user's)."""
    monkeypatch.setenv("AUV_MUJOCO_KEY_DIR", str(tmp_path / "key"))


class _Box(gymnasium.Env):
    """Only spaces: enough to build an SB3 model (never stepped)."""

    def __init__(self, n_obs=7, low=(-2.0, 0.0, -1.0), high=(1.0, 3.0, 1.0)):
        self.observation_space = spaces.Box(-10.0, 10.0, shape=(n_obs,), dtype=np.float32)
        self.action_space = spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.observation_space.shape, np.float32), 0.0, True, False, {}


def _model(algo, env=None, arch=(16, 8), activation="relu", seed=0, **kwargs):
    from auv_mujoco.train.algos import ALGO_CLASSES

    act = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}[activation]
    extra = dict(learning_starts=10, buffer_size=100) if algo != "ppo" else dict(n_steps=16, batch_size=16)
    policy_kwargs = dict(net_arch=list(arch), activation_fn=act, **kwargs.pop("policy_kwargs", {}))
    model = ALGO_CLASSES[algo]("MlpPolicy", env or _Box(), seed=seed, device="cpu", policy_kwargs=policy_kwargs,
                               **extra, **kwargs)
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():  # weights of a trained size, so that tanh saturates and PPO's clip is exercised
        for p in model.policy.parameters():
            p.copy_(torch.randn(p.shape, generator=g))
    return model


def _normalised(x, rms):
    return np.clip((x - rms["mean"]) / np.sqrt(rms["var"] + rms["epsilon"]), -rms["clip_obs"],
                   rms["clip_obs"]).astype(np.float32)


CASES = [("ddpg", "relu", {}), ("td3", "tanh", {}), ("sac", "elu", {}), ("sac", "relu", dict(use_sde=True)),
         ("ppo", "tanh", {}), ("ppo", "relu", dict(use_sde=True, policy_kwargs=dict(squash_output=True)))]


@pytest.mark.parametrize("algo,activation,kwargs", CASES,
                         ids=[f"{a}-{act}" + ("-sde" if k else "") for a, act, k in CASES])
@pytest.mark.parametrize("normalised", [False, True], ids=["raw", "vecnormalize"])
def test_export_is_bit_identical_to_sb3_predict(tmp_path, algo, activation, kwargs, normalised):
    model = _model(algo, activation=activation, **kwargs)
    rng = np.random.default_rng(1)
    rms = None
    if normalised:
        rms = dict(mean=rng.normal(size=7), var=rng.uniform(0.01, 4.0, size=7), clip_obs=2.5, epsilon=1e-8)
    export(model, tmp_path, None if rms is None else {k: rms[k] for k in ("mean", "var")},
           **({} if rms is None else dict(clip_obs=rms["clip_obs"], epsilon=rms["epsilon"])))
    spec = json.loads((tmp_path / "policy.json").read_text())
    assert spec["format_version"] == policy_mod.FORMAT_VERSION and spec["algo"] == algo
    assert spec["action"]["postprocess"] == ("clip" if algo == "ppo" and not kwargs else "unscale")
    actor = load_exported(tmp_path)
    x = (rng.normal(size=(256, 7)) * 4).astype(np.float32)
    x[0], x[1], x[2] = 100.0, -100.0, 0.0  # clipped by the normalisation, saturating, zero
    seen = x if rms is None else _normalised(x, rms)
    ref = model.predict(seen, deterministic=True)[0]
    got = actor.predict(x)
    assert got.dtype == ref.dtype == np.float32 and got.shape == ref.shape == (256, 3)
    assert np.array_equal(got, ref)
    for k in range(8):  # one observation at a time, as an episode acts
        one = model.predict(seen[k], deterministic=True)[0]
        assert one.shape == (3,) and np.array_equal(actor.predict(x[k]), one)
    assert np.all(got >= model.action_space.low) and np.all(got <= model.action_space.high)
    if algo == "ppo" and not kwargs:
        assert np.any(got == model.action_space.low) and np.any(got == model.action_space.high)  # clip exercised


def test_export_writes_atomically_and_checks_its_pair(tmp_path):
    model = _model("ddpg")
    export(model, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.json", "policy.safetensors"]  # no temporaries
    export(model, tmp_path)  # overwrites in place
    (tmp_path / "policy.safetensors").write_bytes((tmp_path / "policy.safetensors").read_bytes()[:-4] + b"\0" * 4)
    with pytest.raises(PolicyFormatError, match="SHA-256 differs"):
        load_exported(tmp_path)
    export(model, tmp_path)
    spec = json.loads((tmp_path / "policy.json").read_text())
    (tmp_path / "policy.json").write_text(json.dumps(dict(spec, format_version=99)))
    with pytest.raises(PolicyFormatError, match="format version 99"):
        load_exported(tmp_path)
    bad = dict(spec, layers=spec["layers"][:-2])  # a layer less than the tensors
    (tmp_path / "policy.json").write_text(json.dumps(bad))
    with pytest.raises(PolicyFormatError):
        load_exported(tmp_path)


def test_export_refuses_what_it_cannot_rebuild(tmp_path):
    from stable_baselines3 import A2C

    with pytest.raises(ValueError, match="only DDPG, TD3, SAC and PPO"):
        export(A2C("MlpPolicy", _Box(), device="cpu"), tmp_path)
    model = _model("ddpg")
    model.policy.actor.mu[1] = torch.nn.LeakyReLU()
    with pytest.raises(ValueError, match="LeakyReLU"):
        export(model, tmp_path)
    assert not (tmp_path / "policy.json").exists()


class _SB3Actor:
    """``model.predict`` behind the exported actor's interface (what evaluate ran before the export)."""

    def __init__(self, model, rms=None):
        self.model, self.rms, self.source = model, rms, "sb3"
        self.observation_shape, self.action_shape = model.observation_space.shape, model.action_space.shape

    def predict(self, obs):
        obs = obs if self.rms is None else _normalised(obs, self.rms)
        return self.model.predict(np.asarray(obs, np.float32), deterministic=True)[0]


def test_an_episode_of_the_export_is_the_episode_of_the_sb3_model(tmp_path):
    """Closed loop, in one process: every step's action and every metric equal (bit for bit by construction: the
    same float32 modules, kernels and post-processing)."""
    env = gymnasium.make("auv_mujoco/Position-v0", task_kwargs={"time_limit": 10})
    model = _model("ddpg", env=env.unwrapped, arch=(32, 32), seed=3)
    with torch.no_grad():
        for p in model.policy.actor.parameters():
            p.mul_(0.3)  # a policy that steers without saturating every step
    rng = np.random.default_rng(0)
    rms = dict(mean=rng.normal(size=19), var=rng.uniform(0.1, 10.0, size=19), clip_obs=10.0, epsilon=1e-8)
    export(model, tmp_path, {k: rms[k] for k in ("mean", "var")})
    ours = run_episode(env, load_policy(str(tmp_path), env), seed=400_000)
    theirs = run_episode(env, Policy("sb3", env, actor=_SB3Actor(model, rms)), seed=400_000)
    env.close()
    assert len(ours["action"]) == 100
    assert np.array_equal(np.array(ours["action"]), np.array(theirs["action"]))
    assert ours["reward"] == theirs["reward"] and ours["signals"] == theirs["signals"]


def test_shapes_are_checked_against_the_task(tmp_path):
    export(_model("ddpg"), tmp_path)  # 7 observations, 3 actions
    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    with pytest.raises(ValueError, match=r"trained on observations \(7,\) and actions \(3,\), but task has "
                                         r"\(10,\) and \(1,\)"):
        load_policy(str(tmp_path), env)
    env.close()


# -- no pickles -------------------------------------------------------------------------------------------------
def _no_unpickling(monkeypatch):
    import cloudpickle

    def refuse(*args, **kwargs):
        raise AssertionError("something was unpickled")

    for mod, name in ((pickle, "loads"), (pickle, "load"), (pickle, "Unpickler"), (cloudpickle, "loads"),
                      (cloudpickle, "load"), (torch, "load")):
        monkeypatch.setattr(mod, name, refuse)


def test_a_released_folder_evaluates_and_renders_without_unpickling_anything(monkeypatch, tmp_path):
    from auv_mujoco.render.video import render_video

    rel = POLICIES / "paper000-ddpg-position-s0"  # with VecNormalize statistics
    assert not list(rel.rglob("*.zip")) and not list(rel.rglob("*.pkl"))
    _no_unpickling(monkeypatch)
    res = evaluate(str(rel), episodes=1, seed_start=400_000, task_kwargs={"time_limit": 5})
    assert res["task"] == "eca_a9/position" and res["per_episode"][0]["length"] == 50
    from auv_mujoco.tasks.gym_env import AUVEnv

    env = AUVEnv("eca_a9", "position")
    s = render_video(env, load_policy(str(rel), env), tmp_path / "frames/", seconds=0.3, fps=10, width=32, height=24)
    env.close()
    assert s["frames"] == 3
    for name in sorted(p.name for p in POLICIES.iterdir() if p.is_dir()):
        spec = json.loads((POLICIES / name / "policy.json").read_text())
        assert spec["format"] == policy_mod.FORMAT and load_exported(POLICIES / name).algo == spec["algo"]


# -- crafted run directories ---------------------------------------------------------------------------------------
class _Payload:
    """Unpickling this creates ``path``: what a crafted checkpoint could do with any code."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return open, (self.path, "w")


def _crafted_zip(path: Path, marker: Path) -> None:
    """An SB3-looking model zip whose ``data`` holds a cloudpickled "observation space" that creates ``marker``."""
    payload = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    data = {"observation_space": {":type:": "<class 'gymnasium.spaces.box.Box'>", ":serialized:": payload}}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("data", json.dumps(data))
        z.writestr("_stable_baselines3_version", "2.9.2")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buf.getvalue())


def _run_dir(path: Path, normalize=True) -> Path:
    path.mkdir(parents=True)
    cfg = dict(algo="ddpg", task="seafloor_following/fast", net_arch="8-8", normalize=normalize)
    (path / "config.yaml").write_text(yaml.safe_dump(cfg))
    (path / "meta.json").write_text(json.dumps(dict(algo="ddpg", seed=0, n_envs=1, task=cfg["task"])))
    return path


def _forged_manifest(folder: Path) -> None:
    files = {p.name: trust.digest(p) for p in folder.iterdir() if p.is_file()}
    body = dict(num_timesteps=100, files=files)
    (folder / trust.MANIFEST).write_text(json.dumps(dict(body, signature="0" * 64)))


def test_a_crafted_model_zip_is_refused_without_trust(tmp_path):
    marker = tmp_path / "pwned"
    run = _run_dir(tmp_path / "run")
    _crafted_zip(run / "best" / "model.zip", marker)
    _forged_manifest(run / "best")
    with pytest.raises(trust.UntrustedFileError, match="--trust") as exc:
        evaluate(str(run), episodes=1)
    assert "model.zip" in str(exc.value) and "could run any code" in str(exc.value)
    assert not marker.exists()
    import argparse

    from auv_mujoco.render import cli as render_cli

    args = render_cli.add_arguments(argparse.ArgumentParser()).parse_args(
        ["--policy", str(run), "--seconds", "0.1", "--width", "32", "--height", "24", "--out", str(tmp_path / "v.mp4")])
    with pytest.raises(trust.UntrustedFileError, match="--trust"):  # render loads the same way
        render_cli.run(args)
    assert not marker.exists()
    with pytest.raises(Exception):  # noqa: B017 - the proof that the file is hostile: trusted, it runs
        evaluate(str(run), episodes=1, trust=True)
    assert marker.exists()


def test_a_swapped_vecnormalize_pickle_is_refused_without_trust(tmp_path):
    """best/ signed by this machine, then its vecnormalize.pkl replaced: the model passes, the swapped file not."""
    marker = tmp_path / "pwned"
    run = _run_dir(tmp_path / "run")
    best = run / "best"
    best.mkdir()
    _model("ddpg", env=_Box(10, (-1.0,), (1.0,))).save(best / "model.zip")
    (best / "vecnormalize.pkl").write_bytes(pickle.dumps({"statistics": 1}))
    files = {p.name: trust.digest(p) for p in best.iterdir()}
    (best / trust.MANIFEST).write_text(json.dumps(trust.signed(dict(num_timesteps=100), files)))
    (best / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(trust.UntrustedFileError, match="vecnormalize.pkl.*--trust"):
        evaluate(str(run), episodes=1)
    assert not marker.exists()


def test_a_legacy_run_directory_needs_trust(tmp_path):
    marker = tmp_path / "pwned"
    run = _run_dir(tmp_path / "run")
    _crafted_zip(run / "best" / "best_model.zip", marker)
    with pytest.raises(trust.UntrustedFileError, match="before signed manifests.*--trust"):
        evaluate(str(run), episodes=1)
    assert not marker.exists()
    with pytest.raises(Exception):  # noqa: B017 - trusted, the crafted file runs
        evaluate(str(run), episodes=1, trust=True)
    assert marker.exists()


def test_a_legacy_run_directory_with_trust_acts_as_its_model(tmp_path):
    run = _run_dir(tmp_path / "run", normalize=False)
    model = _model("ddpg", env=_Box(10, (-1.0,), (1.0,)))
    (run / "checkpoints").mkdir()
    model.save(run / "checkpoints" / "latest.zip")
    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    pol = load_policy(str(run), env, trust=True)
    x = np.random.default_rng(0).normal(size=(32, 10)).astype(np.float32)
    assert np.array_equal(pol.actor.predict(x), model.predict(x, deterministic=True)[0])
    env.close()


def test_a_run_directory_written_here_loads_its_safe_export(tmp_path, monkeypatch):
    """The layout training writes: best/ with model.zip, policy.* and this machine's manifest; evaluate reads the
    safe export and unpickles nothing."""
    run = _run_dir(tmp_path / "run", normalize=False)
    best = run / "best"
    best.mkdir()
    model = _model("ddpg", env=_Box(10, (-1.0,), (1.0,)))
    model.save(best / "model.zip")
    export(model, best)
    files = {p.name: trust.digest(p) for p in best.iterdir()}
    (best / trust.MANIFEST).write_text(json.dumps(trust.signed(dict(num_timesteps=100), files)))
    _no_unpickling(monkeypatch)
    res = evaluate(str(run), episodes=1, task_kwargs={"time_limit": 3})
    assert res["per_episode"][0]["length"] == 30


def test_bad_sources_are_clear_errors(tmp_path):
    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    with pytest.raises(ValueError, match="neither a run directory"):
        load_policy(str(tmp_path / "nothing"), env)
    run = _run_dir(tmp_path / "run")
    with pytest.raises(ValueError, match="holds no model"):
        load_policy(str(run), env)
    env.close()
