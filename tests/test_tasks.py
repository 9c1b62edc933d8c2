"""dm_control suite-style checks over every task, the Gymnasium adapter, and seafloor-following specifics."""

import ctypes
import gc
import math
import os
import time
import warnings
import weakref

import gymnasium
import mujoco
import numpy as np
import pytest
from dm_env import StepType

import auv_mujoco  # noqa: F401  (importing the package registers the Gymnasium ids)
from auv_mujoco import tasks
from auv_mujoco.registration import GYM_IDS
from auv_mujoco.tasks.seafloor_following import task as seafloor_following

ALL = tasks.ALL_TASKS
IDS = [f"{d}-{t}" for d, t in ALL]


def attached_hydrodynamics_count() -> int:
    """Number of MjData with hydrodynamics attached in this process (for leak checks)."""
    from auv_mujoco.hydro.callback import handle as hook
    from auv_mujoco.hydro.plugin import handle as plugin_handle

    return len(hook._HANDLES) + len(plugin_handle.ATTACHED)


def _rollout(env, n, seed):
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    ts = env.reset()
    obs, rewards, actions = [ts.observation], [], []
    for _ in range(n):
        a = rng.uniform(spec.minimum, spec.maximum)
        ts = env.step(a)
        obs.append(ts.observation)
        rewards.append(ts.reward)
        actions.append(a)
        if ts.last():
            break
    return obs, rewards, actions


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_specs_match_observations_and_terms_sum_to_reward(domain, task):
    env = tasks.load(domain, task, {"random": 0})
    obs_spec = env.observation_spec()
    obs, rewards, _ = _rollout(env, 40, 0)
    for o in obs:
        assert list(o) == list(obs_spec)
        for k, v in o.items():
            assert v.shape == obs_spec[k].shape and v.dtype == obs_spec[k].dtype and np.all(np.isfinite(v)), k
    lo, hi = env.task.reward_bounds(env.physics)
    assert all(lo <= r <= hi for r in rewards)
    assert sum(env.task.terms.values()) == pytest.approx(rewards[-1])
    # no observation element stays constant along a random episode; a task may name observations that are
    # legitimately all-zero until something comes into view (the sonar before the first obstacle is in range)
    sparse = getattr(env.task, "SPARSE_OBSERVATIONS", ())
    flat = np.array([np.concatenate([np.ravel(v) for k, v in o.items() if k not in sparse]) for o in obs])
    assert np.all(flat.std(axis=0) > 0), [k for k in obs_spec]
    env.physics.free()


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_same_seed_same_trajectory_different_seeds_differ(domain, task):
    runs = {}
    for seed in (1, 1, 2):
        env = tasks.load(domain, task, {"random": seed})
        obs, rewards, _ = _rollout(env, 15, 0)
        runs.setdefault(seed, []).append((obs, rewards))
        env.physics.free()
    (o1, r1), (o1b, r1b) = runs[1]
    assert r1 == r1b and all(np.array_equal(a[k], b[k]) for a, b in zip(o1, o1b) for k in a)
    o2 = runs[2][0][0]
    assert any(not np.array_equal(o1[0][k], o2[0][k]) for k in o1[0])


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_bad_actions_are_named_errors(domain, task):
    env = tasks.load(domain, task, {"random": 0})
    env.reset()
    n = env.action_spec().shape[0]
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(n + 1))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.full(n, np.nan))
    env.physics.free()


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_divergence_ends_the_episode_with_a_flag_and_finite_observations(domain, task):
    env = tasks.load(domain, task, {"random": 0})
    env.reset()
    ts = env.step(np.zeros(env.action_spec().shape))
    env.physics.data.qvel[:] = 1e15  # MuJoCo flags it, dm_control's check turns it into divergence
    ts = env.step(np.zeros(env.action_spec().shape))
    assert ts.step_type == StepType.LAST and ts.discount == 0.0
    assert env.task.info(env.physics)["diverged"]
    assert all(np.all(np.isfinite(v)) for v in ts.observation.values())
    assert env.step(np.zeros(env.action_spec().shape)).step_type == StepType.FIRST  # auto-reset works
    env.physics.free()


def test_every_task_has_a_gymnasium_id():
    assert sorted(GYM_IDS.values()) == sorted(ALL)


@pytest.mark.parametrize("env_id", list(GYM_IDS))
def test_gymnasium_and_sb3_env_checkers_pass_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gymnasium.make(env_id, render_mode="rgb_array", width=64, height=48)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
        sb3_check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    obs2, *_ = gymnasium.make(env_id).reset(seed=3)
    assert np.array_equal(obs, obs2)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert "diverged" in info
    assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward/")))
    assert env.render().shape == (48, 64, 3)
    env.close()


@pytest.mark.parametrize("env_id", list(GYM_IDS))
def test_step_after_the_end_or_before_reset_raises_reset_needed(env_id):
    """dm_control auto-resets on the step after the last one (reward None); the adapter refuses that step."""
    from gymnasium.error import ResetNeeded

    from auv_mujoco.tasks.gym_env import AUVEnv

    # truncated: a time limit shorter than one control step ends every episode at its first step
    env = gymnasium.make(env_id, task_kwargs={"time_limit": 1e-6})
    a = np.zeros(env.action_space.shape, np.float32)
    with pytest.raises(ResetNeeded, match=r"before reset\(\); call reset\(\)"):
        env.unwrapped.step(a)  # unwrapped: no OrderEnforcing wrapper in front
    env.reset(seed=0)
    *_, terminated, truncated, _ = env.step(a)
    assert truncated and not terminated
    for _ in range(2):
        with pytest.raises(ResetNeeded, match=r"ended \(truncated\); call reset\(\)"):
            env.step(a)
    env.reset(seed=0)
    _, reward, _, truncated, _ = env.step(a)
    assert truncated and isinstance(reward, float)
    env.close()
    # terminated: divergence at the first step (no time limit in the way)
    domain, task = GYM_IDS[env_id]
    env = AUVEnv(domain, task)
    env.reset(seed=0)
    env.physics.data.qvel[:] = 1e15
    _, _, terminated, truncated, info = env.step(a)
    assert terminated and not truncated and info["diverged"]
    last = env.last_observation
    with pytest.raises(ResetNeeded, match=r"ended \(terminated\); call reset\(\)"):
        env.step(a)
    assert env.last_observation is last  # no new episode started behind the error
    env.reset(seed=0)
    _, reward, terminated, _, _ = env.step(a)
    assert not terminated and isinstance(reward, float)
    env.close()


def test_unknown_domain_and_task():
    with pytest.raises(ValueError, match="valid domains"):
        tasks.load("nope", "paper")
    with pytest.raises(ValueError, match="valid tasks: paper, fast, paper_mss, terrain"):
        tasks.load("seafloor_following", "nope")


def _rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.heavy
def test_ten_thousand_resets_leak_nothing():
    """Resident memory and attached-callback count are flat over 10,000 resets (one task per domain)."""
    envs = [tasks.load(d, tasks.tasks_of(d)[0], {"random": 0}) for d in sorted({d for d, _ in ALL})]
    for env in envs:
        for _ in range(300):
            env.reset()
    gc.collect()
    rss, handles = _rss_bytes(), attached_hydrodynamics_count()
    for env in envs:
        for _ in range(10_000 // len(envs)):
            env.reset()
    gc.collect()
    assert _rss_bytes() - rss < 8 * 2**20
    assert attached_hydrodynamics_count() == handles
    for env in envs:
        env.physics.free()
    assert attached_hydrodynamics_count() == handles - len(envs)


def _trimmed_rss_bytes():
    """RSS once the allocator has handed its free heap back (glibc keeps freed MjData-sized chunks resident, a few
    envs' worth of noise); memory still referenced stays resident, so a leak still shows."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: plain RSS
        pass
    return _rss_bytes()


def _unclosed_env_growth(n, warmup=10):
    """(RSS growth in bytes, seconds) over ``n`` ``gymnasium.make`` calls never closed, after ``warmup`` of them."""
    env_id = "auv_mujoco/SeafloorFollowingFast-v0"
    for _ in range(warmup):
        gymnasium.make(env_id)
    gc.collect()
    rss, handles, t0 = _trimmed_rss_bytes(), attached_hydrodynamics_count(), time.perf_counter()
    for _ in range(n):
        gymnasium.make(env_id)
    elapsed = time.perf_counter() - t0
    assert attached_hydrodynamics_count() == handles
    gc.collect()
    return _trimmed_rss_bytes() - rss, elapsed


def test_an_unclosed_env_frees_its_model_and_data():
    """A dropped env takes its MjModel / MjData with it (reference counting alone: no cycle keeps them)."""
    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    refs = [weakref.ref(env.unwrapped.physics.model.ptr), weakref.ref(env.unwrapped.physics.data.ptr)]
    gc.disable()
    try:
        del env
        assert all(r() is None for r in refs)
    finally:
        gc.enable()
    # The smaller of two windows: a leak grows both; the heap of a long test session can add a few MB to one (a full
    # suite once measured 5.4 MB over 40 envs here, 134 KB an env, where the same code alone grows 0.4-14.5 KB).
    growth = min(_unclosed_env_growth(40)[0] for _ in range(2))
    assert growth / 40 < 0.1 * 2**20, growth  # each env held 7.4 MB


@pytest.mark.slow
def test_five_hundred_unclosed_envs_grow_rss_by_under_50_mb():
    growth, elapsed = _unclosed_env_growth(500)
    print(f"500 unclosed envs: RSS +{growth / 2**20:.1f} MB in {elapsed:.1f} s")
    assert growth < 50 * 2**20, growth


# -- seafloor following ---------------------------------------------------------------------------------
def _seafloor_env(variant="paper", seed=0):
    env = tasks.load("seafloor_following", variant, {"random": seed})
    env.reset()
    return env


def test_seafloor_surface_and_seabed_terminations():
    env = _seafloor_env()
    ph, task = env.physics, env.task
    from auv_mujoco.tasks.scenes import place_vehicle

    assert task.get_termination(ph) is None
    place_vehicle(ph, (100.0, 0.0, seafloor_following.paper_seafloor(100.0)[0] + 0.5), speed=1.25)
    assert task.get_termination(ph) == 0.0 and task.reward_terms(ph)["crash"] == -10000.0
    place_vehicle(ph, (100.0, 0.0, -0.3), speed=1.25)
    assert task.get_termination(ph) == 0.0
    ph.free()


def test_seafloor_observation_is_the_papers_and_heightfield_matches_the_function():
    env = _seafloor_env()
    obs = env.reset().observation
    assert list(obs) == ["dz", "sin_dtheta", "cos_dtheta", "dtheta_rate", "sin_theta_ref", "cos_theta_ref",
                         "w", "q", "sin_theta", "cos_theta"]
    m = env.physics.model.ptr
    import mujoco

    hid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_HFIELD, "seafloor")
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "seafloor")
    ncol = m.hfield_ncol[hid]
    xs = m.geom_pos[gid, 0] + np.linspace(-m.hfield_size[hid, 0], m.hfield_size[hid, 0], ncol)
    z = m.geom_pos[gid, 2] + m.hfield_size[hid, 2] * m.hfield_data[m.hfield_adr[hid]:m.hfield_adr[hid] + ncol]
    assert np.allclose(z, [seafloor_following.paper_seafloor(x)[0] for x in xs], atol=1e-5)
    env.physics.free()


def test_terrain_variant_draws_a_new_seeded_seafloor_each_episode():
    env = _seafloor_env("terrain", seed=5)
    a = env.physics.seafloor
    env.reset()
    b = env.physics.seafloor
    assert not np.allclose(a.amp, b.amp)
    env2 = _seafloor_env("terrain", seed=5)
    assert np.allclose(env2.physics.seafloor.amp, a.amp)
    for e in (env, env2):
        e.physics.free()


def pd_controller(obs):
    """Altitude -> pitch command -> stern planes (negative planes pitch the bow up)."""
    theta_cmd = np.clip(0.1 * obs["dz"][0], -0.3, 0.3)
    dtheta = math.atan2(obs["sin_dtheta"][0], obs["cos_dtheta"][0])
    return np.clip([-(1.0 * (dtheta + theta_cmd) + 3.0 * obs["dtheta_rate"][0])], -0.349, 0.349)


@pytest.mark.parametrize("variant", ["paper", "fast"])
def test_pd_controller_keeps_altitude_within_a_metre_for_the_whole_episode(variant):
    env = _seafloor_env(variant, seed=0)
    ts = env.reset()
    worst, steps = 0.0, 0
    while not ts.last():
        ts = env.step(pd_controller(ts.observation))
        worst = max(worst, abs(ts.observation["dz"][0]))
        steps += 1
    assert ts.discount == 1.0 and env.physics.time() == pytest.approx(600.0, abs=1e-6)  # time limit, no crash
    assert worst < 1.0, worst
    env.physics.free()


def test_gym_ids_registered_on_import():
    assert all(i in gymnasium.registry for i in GYM_IDS)
    assert sorted(GYM_IDS.values()) == sorted(tasks.ALL_TASKS)  # every task has exactly one Gymnasium id


def test_each_task_declares_its_criterion_and_the_vec_env_reaches_it():
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    t = np.arange(1.0, 601.0)
    ok = {"altitude_error": np.full(600, 0.05), "pitch_error": np.zeros(600), "crash": np.zeros(600)}
    late = dict(ok, altitude_error=np.r_[np.zeros(540), np.full(60, 0.5)])  # 60 of the last 300 s off
    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    assert env.unwrapped.criterion(t, ok) == {"paper001_criterion_fraction": 1.0, "success": True}
    assert env.unwrapped.criterion(t, dict(ok, crash=np.r_[np.zeros(599), 1.0])) == \
        {"paper001_criterion_fraction": 0.0, "success": False}  # a crash scores 0
    assert env.unwrapped.criterion(t, late)["paper001_criterion_fraction"] == pytest.approx(0.8, abs=0.005)
    env.close()
    vec = VecNormalize(DummyVecEnv([lambda: gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")]), training=False)
    assert vec.env_method("criterion", t, ok, indices=0)[0] == {"paper001_criterion_fraction": 1.0, "success": True}
    vec.close()
    for env_id in ("auv_mujoco/Position-v0", "auv_mujoco/ObstacleCourse-v0"):  # no paper criterion: the default
        env = gymnasium.make(env_id)
        assert env.unwrapped.criterion(t, ok) == {}
        env.close()


@pytest.mark.parametrize("domain, task", tasks.ALL_TASKS)
def test_every_geom_is_named_and_flat_observations_have_a_flat_spec(domain, task):
    """Two of dm_control's suite checks: named geoms, and ``flat_observation=True`` flattening the spec too."""
    env = tasks.load(domain, task, {"random": 0}, environment_kwargs=dict(flat_observation=True))
    m = env.physics.model.ptr
    assert all(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom))
    spec = env.observation_spec()
    ts = env.reset()
    assert list(spec) == list(ts.observation) == ["observations"]
    spec["observations"].validate(ts.observation["observations"])
    env.physics.free()
