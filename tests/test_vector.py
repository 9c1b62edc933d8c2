"""Batched environments (``gymnasium.make_vec`` of our ids, and the SB3 adapter) against N single environments
stepped one after another: the same observations, rewards, ends, infos and autoresets, bit for bit."""

import functools
import gc
import json
import weakref

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import auv_mujoco  # noqa: F401 - registers the ids
from auv_mujoco import tasks
from auv_mujoco.registration import GYM_IDS
from auv_mujoco.tasks import registry
from auv_mujoco.tasks.batch_env import BatchVectorEnv
from auv_mujoco.tasks.vector_env import AUVVectorEnv
from auv_mujoco.train.batch_adapter import BatchVecEnv
from auv_mujoco.train.envs import make_batched_env, make_env
from auv_mujoco.train.vec_adapter import BatchedVecEnv

N, STEPS, SEED = 3, 36, 7
# One task per domain, with episodes short enough that every rollout crosses episode ends: time limits (truncation)
# and, on the obstacle course (stochastic current, sonar), a return floor that ends episodes early (termination).
CASES = {
    "auv_mujoco/SeafloorFollowingFast-v0": {"time_limit": 1.2},
    "auv_mujoco/ObstacleCourseCurrent-v0": {"time_limit": 2.0, "min_reward": 0.5},
    "auv_mujoco/Position-v0": {"time_limit": 1.0},
}
TASKS = {"auv_mujoco/SeafloorFollowingFast-v0": "seafloor_following/fast",
         "auv_mujoco/ObstacleCourseCurrent-v0": "obstacle_course/current", "auv_mujoco/Position-v0": "eca_a9/position"}


def _actions(env_id, size):
    return np.random.default_rng(3).uniform(-1.2, 1.2, size=(STEPS, N, size))  # beyond [-1, 1]: clipping too


def _assert_same(a, b, where="info"):
    """Equal values of equal types, through dicts, lists and object arrays."""
    assert type(a) is type(b), (where, type(a), type(b))
    if isinstance(a, dict):
        assert list(a) == list(b), (where, list(a), list(b))
        for k in a:
            _assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)) or (isinstance(a, np.ndarray) and a.dtype == object):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b), where
    else:
        assert a == b or (a != a and b != b), (where, a, b)


def _rollout(venv, actions):
    out = [venv.reset(seed=SEED)]
    out += [venv.step(a) for a in actions]
    venv.close()
    return out


@functools.cache
def _sync_rollout(env_id, mode="NextStep"):
    kwargs = dict(task_kwargs=CASES[env_id])
    venv = SyncVectorEnv([lambda: gymnasium.make(env_id, **kwargs)] * N, autoreset_mode=mode)
    return _rollout(venv, _actions(env_id, venv.single_action_space.shape[0]))


def _check_rollouts(ours, ref):
    ends = 0
    for t, (a, b) in enumerate(zip(ours, ref)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y, f"step {t}")
        if len(a) == 5:
            ends += int(np.sum(a[2] | a[3]))
    return ends


@pytest.mark.parametrize("nthread", [1, 2])
@pytest.mark.parametrize("env_id", sorted(CASES))
def test_make_vec_matches_n_single_envs(env_id, nthread):
    venv = gymnasium.make_vec(env_id, batched=False, num_envs=N, vectorization_mode="vector_entry_point",
                              nthread=nthread, task_kwargs=CASES[env_id])
    assert isinstance(venv, AUVVectorEnv) and venv.nthread == nthread
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    ends = _check_rollouts(_rollout(venv, _actions(env_id, venv.single_action_space.shape[0])), _sync_rollout(env_id))
    assert ends >= N  # every environment crossed an episode end, and was reset on the step after
    if env_id == "auv_mujoco/ObstacleCourseCurrent-v0":
        assert any(r[2].any() for r in _sync_rollout(env_id)[1:])  # terminations as well as truncations


def test_same_step_autoreset_matches_sync_vector_env():
    env_id = "auv_mujoco/Position-v0"
    venv = gymnasium.make_vec(env_id, batched=False, num_envs=N, nthread=2, autoreset_mode="SameStep",
                              task_kwargs=CASES[env_id])
    ours = _rollout(venv, _actions(env_id, 5))
    assert _check_rollouts(ours, _sync_rollout(env_id, "SameStep")) >= N
    assert any("final_obs" in r[4] for r in ours[1:])


def _sb3_rollout(vec, actions):
    vec.seed(SEED)
    out = [(vec.reset(),)]
    out += [vec.step(a) for a in actions]
    vec.close()
    for *_, infos in out[1:]:  # the episode's wall time is the only thing allowed to differ
        for info in infos:
            info.get("episode", {}).pop("t", None)
    return out


@pytest.mark.parametrize("nthread", [1, 2])
@pytest.mark.parametrize("env_id", sorted(CASES))
def test_sb3_adapter_matches_dummy_vec_env(env_id, nthread, tmp_path):
    task, kwargs = TASKS[env_id], CASES[env_id]
    ref_dir, our_dir = tmp_path / "dummy", tmp_path / "batched"
    ref_dir.mkdir(), our_dir.mkdir()
    ref = DummyVecEnv([make_env(task, SEED + i, kwargs, str(ref_dir / f"worker{i}")) for i in range(N)])
    ours = make_batched_env(task, SEED, N, kwargs, our_dir, nthread=nthread)
    batched = registry.entry(*tasks.resolve(task)).batch is not None  # the CPU batched env where the task has one
    assert isinstance(ours, BatchVecEnv if batched else BatchedVecEnv) and ours.venv.nthread == nthread
    assert ours.env_is_wrapped(Monitor) == [True] * N and ours.get_attr("control_dt") == ref.get_attr("control_dt")
    actions = _actions(env_id, ref.action_space.shape[0]).astype(np.float32)
    a, b = _sb3_rollout(ours, actions), _sb3_rollout(ref, actions)
    _check_rollouts(a, b)
    assert sum(int(r[2].sum()) for r in a[1:]) >= N and any("episode" in i for r in a[1:] for i in r[3])
    for i in range(N):  # the same monitor files, row for row (times apart)
        x, y = (_monitor_rows(d / f"worker{i}.monitor.csv") for d in (our_dir, ref_dir))
        assert len(x[1]) > 1 and x[1] == y[1] and x[0]["env_id"] == y[0]["env_id"] == env_id


def _monitor_rows(path):
    header, *rows = path.read_text().splitlines()
    return json.loads(header[1:]), [row.split(",")[:2] for row in rows]


@pytest.mark.parametrize("env_id", sorted(GYM_IDS))
def test_make_vec_builds_every_id(env_id):
    venv = gymnasium.make_vec(env_id, num_envs=2)  # the default mode: our vector entry point
    batched = registry.entry(*GYM_IDS[env_id]).batch is not None  # the batched env where the task has one
    assert isinstance(venv, BatchVectorEnv if batched else AUVVectorEnv) and venv.spec.id == env_id
    obs, _ = venv.reset(seed=0)
    obs2, rewards, terminated, truncated, infos = venv.step(venv.action_space.sample())
    assert obs.shape == obs2.shape == venv.observation_space.shape and rewards.shape == (2,)
    assert infos["diverged"].tolist() == [False, False] and infos["_diverged"].all()
    venv.close()


def test_bad_input_gives_clear_errors():
    env_id = "auv_mujoco/Position-v0"
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="num_envs must be a positive integer"):
            gymnasium.make_vec(env_id, batched=False, num_envs=bad)
    with pytest.raises(ValueError, match="nthread must be a positive integer"):
        gymnasium.make_vec(env_id, batched=False, num_envs=2, nthread=0)
    venv = gymnasium.make_vec(env_id, batched=False, num_envs=2)
    with pytest.raises(ResetNeeded, match="before reset"):
        venv.step(np.zeros((2, 5)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions have shape \(5,\), expected \(2, 5\)"):
        venv.step(np.zeros(5))
    with pytest.raises(ValueError, match="environment 1: action has non-finite"):
        venv.step(np.array([np.zeros(5), np.full(5, np.nan)]))
    with pytest.raises(ValueError, match="one seed per environment"):
        venv.reset(seed=[1, 2, 3])
    venv.close()
    venv.close()
    vec = BatchedVecEnv(gymnasium.make_vec(env_id, batched=False, num_envs=2))
    with pytest.raises(ResetNeeded):
        vec.step(np.zeros((2, 5)))
    vec.reset()
    with pytest.raises(ValueError, match=r"expected \(2, 5\)"):
        vec.step(np.zeros((3, 5)))
    vec.close()
    vec.close()


def test_an_unclosed_vector_env_frees_its_envs():
    """Reference counting alone frees every world (and stops the pool's thread) of a dropped vector env."""
    venv = gymnasium.make_vec("auv_mujoco/Position-v0", batched=False, num_envs=2, nthread=2)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 5)))
    refs = [weakref.ref(e.physics.data.ptr) for e in venv.envs] + [weakref.ref(venv.batch)]
    gc.disable()
    try:
        del venv
        assert all(r() is None for r in refs)
    finally:
        gc.enable()


def test_an_error_in_one_world_is_raised_and_every_step_cleans_up(monkeypatch):
    """A MuJoCo call that fails in the pool is raised (the first environment's), after every world's step has run
    its clean-up: sensors back on everywhere, as a single environment's step leaves them."""
    import mujoco

    from auv_mujoco.sensors.schedule import sensors_disabled

    venv = gymnasium.make_vec("auv_mujoco/Position-v0", batched=False, num_envs=3, nthread=2)
    venv.reset(seed=0)
    bad = venv.envs[1].physics.data.ptr
    step = mujoco.mj_step

    def failing(m, d, n=1):
        if d is bad:
            raise mujoco.FatalError("injected")
        step(m, d, n)

    monkeypatch.setattr(mujoco, "mj_step", failing)
    with pytest.raises(mujoco.FatalError, match="injected"):
        venv.step(np.zeros((3, 5)))
    assert not any(sensors_disabled(e.physics.model.ptr) for e in venv.envs)
    venv.close()


def test_training_uses_the_batched_envs_and_learns_what_dummy_vec_env_would(tmp_path, monkeypatch):
    """``auv-mujoco train --n-envs 2`` batches by default; PPO then writes the policy and the monitor files that it
    writes over ``DummyVecEnv`` (``vec_env: dummy``), byte for byte apart from times."""
    from auv_mujoco import cli
    from auv_mujoco.train import config, runner

    with pytest.raises(ValueError, match="'vec_env' = 'threads': must be one of batched, subproc, dummy"):
        config.resolve("ppo", "seafloor_following/fast", overrides=["vec_env=threads"])
    built = []
    monkeypatch.setattr(runner, "make_batched_env", lambda *a, **k: built.append(a) or make_batched_env(*a, **k))
    policies, monitors = [], []
    for extra in ([], ["--set", "vec_env=dummy"]):
        out = tmp_path / str(len(policies))
        assert cli.main(["train", "seafloor_following/fast", "--algo", "ppo", "--n-envs", "2", "--timesteps", "128",
                         "--out", str(out), "--set", "n_steps=64", "--set", "batch_size=32", "--set",
                         "task_kwargs.time_limit=3", "--set", "eval_episodes=1", "--no-progress", *extra]) == 0
        policies.append((sorted((out / "checkpoints").glob("step-*"))[-1] / "policy.safetensors").read_bytes())
        monitors.append([_monitor_rows(out / "monitor" / f"worker{i}.monitor.csv")[1] for i in range(2)])
    assert len(built) == 1  # the default run, not the dummy one
    assert policies[0] == policies[1] and monitors[0] == monitors[1] and all(len(m) >= 2 for m in monitors[0])


@pytest.mark.parametrize("n_envs", [1, 3])
def test_off_policy_updates_per_transition_do_not_change_with_the_number_of_envs(n_envs, tmp_path):
    """``gradient_steps`` is per step of one env: N batched envs make N updates per rollout step (the paper's one
    update per transition), in a new run and in one resumed from a checkpoint."""
    from stable_baselines3.common.save_util import load_from_zip_file

    from auv_mujoco import cli
    from auv_mujoco.train.rundir import RunDir

    out = tmp_path / "run"
    args = ["train", "seafloor_following/fast", "--algo", "ddpg", "--arch", "8-8", "--n-envs", str(n_envs), "--out",
            str(out), "--set", "learning_starts=30", "--set", "task_kwargs.time_limit=5", "--set", "eval_episodes=1",
            "--no-progress"]
    assert cli.main(args + ["--timesteps", "90"]) == 0
    assert cli.main(["train", "--resume", str(out), "--timesteps", "180", "--no-progress"]) == 0
    data, _, _ = load_from_zip_file(RunDir(out).latest_checkpoint() / "model.zip", load_data=True)
    assert data["gradient_steps"] == n_envs
    assert data["num_timesteps"] == 180 and data["_n_updates"] == 180 - 30  # one per transition after the start
