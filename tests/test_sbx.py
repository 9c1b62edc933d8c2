"""Training with sbx-rl (``lib: sbx``, :mod:`auv_mujoco.train.learners`): the same CLI, configurations, run
directories, checkpoints, resumes and pickle-free policies as with stable-baselines3."""

import importlib.util
import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_mujoco import cli
from auv_mujoco.train import config, evaluate, learners
from auv_mujoco.train.policy import export, load_exported
from auv_mujoco.train.rundir import RunDir

sbx = pytest.importorskip("sbx", reason="sbx-rl (the [sbx] extra) is not installed")

SHORT = ["--set", "task_kwargs.time_limit=20", "--set", "eval_episodes=1", "--set", "learning_starts=50",
         "--set", "lib=sbx", "--no-progress"]


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_an_sbx_run_trains_checkpoints_and_evaluates(algo, tmp_path):
    out = tmp_path / algo
    assert cli.main(["train", "seafloor_following/fast", "--algo", algo, "--arch", "32-16", "--timesteps", "300",
                     "--out", str(out), *SHORT]) == 0
    assert yaml.safe_load((out / "config.yaml").read_text())["lib"] == "sbx"
    folder = RunDir(out).latest_checkpoint()
    assert (folder / "model.zip").exists() and (folder / "replay_buffer.pkl").exists()
    spec = json.loads((out / "best" / "policy.json").read_text())
    assert spec["algo"] == algo and spec["net_arch"] == [32, 16] and spec["layers"][-1]["type"] == "tanh"
    res = evaluate.evaluate(str(out), episodes=1, seed_start=500)
    assert res["task"] == "seafloor_following/fast" and np.isfinite(res["summary"]["return"]["mean"])


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
@pytest.mark.parametrize("activation", ["relu", "tanh"])
def test_the_exported_actor_is_the_model_s_deterministic_action(algo, activation, tmp_path):
    import gymnasium

    import auv_mujoco  # noqa: F401 - registers the ids

    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    cfg = {"critic_learning_rate": 1e-3, "weight_decay": 1e-4}
    kwargs, policy_kwargs = learners.model_arguments("sbx", algo, cfg, {"learning_rate": 1e-4}, [24, 12], activation)
    model = learners.algo_class(algo, "sbx")("MlpPolicy", env, seed=3, policy_kwargs=policy_kwargs, **kwargs)
    export(model, tmp_path)
    actor = load_exported(tmp_path)
    obs = np.random.default_rng(0).uniform(-3, 3, size=(64, *env.observation_space.shape)).astype(np.float32)
    want, _ = model.predict(obs, deterministic=True)
    got = np.stack([actor.predict(o) for o in obs])
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    env.close()


def test_an_sbx_run_resumes_its_steps_and_replay_buffer(tmp_path):
    out = tmp_path / "run"
    base = ["train", "seafloor_following/fast", "--algo", "ddpg", "--arch", "16-16", "--out", str(out), *SHORT]
    assert cli.main(base + ["--timesteps", "200"]) == 0
    assert cli.main(["train", "seafloor_following/fast", "--resume", str(out), "--timesteps", "350",
                     "--no-progress"]) == 0
    from stable_baselines3.common.save_util import load_from_pkl

    assert RunDir(out).steps_done() == 350
    assert load_from_pkl(RunDir(out).latest_checkpoint() / "replay_buffer.pkl").size() == 350


def test_the_library_is_checked_before_anything_starts():
    with pytest.raises(ValueError, match="lib sbx trains ddpg, td3, sac, not ppo"):
        config.validate("ppo", {"lib": "sbx"})
    with pytest.raises(ValueError, match="lib"):
        config.validate("ddpg", {"lib": "jax"})
    with pytest.raises(ValueError, match="unknown lib 'jax'"):
        learners.algo_class("ddpg", "jax")


def test_checking_a_configuration_imports_no_jax_and_names_a_missing_sbx(monkeypatch):
    """A sweep validates every trial's configuration first: that does not import sbx (JAX takes seconds), and
    an environment without sbx-rl gets the install line before anything starts."""
    import subprocess
    import sys

    code = ("import sys; from auv_mujoco.train import config; config.validate('ddpg', {'lib': 'sbx'}); "
            "print(sorted(m for m in ('sbx', 'jax', 'flax') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.split() == ["[]"], out.stderr[-2000:]
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "sbx" else real(name, *a))
    with pytest.raises(ValueError, match=r"lib sbx needs sbx-rl \(JAX\): pip install 'auv_mujoco\[sbx\]'"):
        config.validate("ddpg", {"lib": "sbx"})


def test_an_sb3_zip_is_refused_as_an_sbx_model_by_name(tmp_path):
    from auv_mujoco.train.algos import check_saved_model

    out = tmp_path / "sb3"
    assert cli.main(["train", "seafloor_following/fast", "--algo", "ddpg", "--arch", "16-16", "--timesteps", "100",
                     "--out", str(out), *SHORT[:-3], "--no-progress"]) == 0
    with pytest.raises(ValueError, match="not a ddpg one"):
        check_saved_model(RunDir(out).latest_checkpoint() / "model.zip", "ddpg", learners.algo_class("ddpg", "sbx"))


def test_compiled_programs_are_kept_between_processes_and_an_unwritable_cache_is_left_off(tmp_path, monkeypatch):
    """A second set-up of the same model compiles nothing new: every program comes from the persistent cache (the
    in-memory caches cleared in between, as a new process has them). An unwritable folder: no cache, no error."""
    import gymnasium
    import jax
    from jax._src import compilation_cache, monitoring

    import auv_mujoco  # noqa: F401 - registers the ids

    before, events = jax.config.jax_compilation_cache_dir, []
    monitoring.register_event_listener(listen := lambda name, **_: events.append(name))

    def set_up():
        env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
        kwargs, policy_kwargs = learners.model_arguments("sbx", "ddpg", {"weight_decay": 1e-4},
                                                         {"learning_rate": 1e-4, "learning_starts": 20}, [8, 8], "relu")
        learners.algo_class("ddpg", "sbx")("MlpPolicy", env, seed=0, policy_kwargs=policy_kwargs, **kwargs).learn(40)
        env.close()

    try:
        for unwritable in ("/dev/null/cache", str(tmp_path / "ro")):
            monkeypatch.setenv("XDG_CACHE_HOME", unwritable)
            jax.config.update("jax_compilation_cache_dir", None)
            (tmp_path / "ro").mkdir(mode=0o500, exist_ok=True)
            if unwritable.endswith("ro") and os.access(unwritable, os.W_OK):
                continue  # root writes anywhere: the first case covers it
            assert learners.persistent_jax_cache() is None and jax.config.jax_compilation_cache_dir is None
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
        jax.config.update("jax_compilation_cache_dir", None)
        folder = Path(learners.persistent_jax_cache())
        assert folder == tmp_path / "cache" / "auv_mujoco" / "jax"
        counts = []
        for _ in range(2):
            compilation_cache.reset_cache()
            jax.clear_caches()
            events.clear()
            set_up()
            counts.append({k: events.count(f"/jax/compilation_cache/{k}") for k in ("cache_hits", "cache_misses")})
        assert counts[0]["cache_misses"] > 10 and counts[0]["cache_hits"] == 0  # initialisation, update, prediction
        assert counts[1] == {"cache_hits": counts[0]["cache_misses"], "cache_misses": 0}
        assert len(list(folder.glob("*-cache"))) == counts[0]["cache_misses"]
    finally:
        monitoring.unregister_event_listener(listen)
        jax.config.update("jax_compilation_cache_dir", before)
        compilation_cache.reset_cache()
