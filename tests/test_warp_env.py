"""The MuJoCo Warp vector env (Warp's CPU device) against the CPU env: the same starts and actions give the same
observations, rewards and ends to float32; autoreset, divergence and bad input per world."""

import importlib.util

import gymnasium
import numpy as np
import pytest
import torch

from auv_mujoco.tasks import ALL_TASKS
from auv_mujoco.tasks.seafloor_following.task import CRASH

pytestmark = pytest.mark.skipif(importlib.util.find_spec("mujoco_warp") is None,
                                reason="MuJoCo Warp is not installed: pip install -e '.[warp]'")
#: float32 against float64 over 10 s: observations within OBS_ATOL, rewards within REWARD_ATOL + 1e-4 relative.
OBS_ATOL, REWARD_ATOL = 2e-4, 2e-3


@pytest.fixture(scope="module")
def make():
    import warp

    warp.config.quiet = True
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    return lambda n, task="fast", **kw: WarpVectorEnv(n, "seafloor_following", task, device="cpu", **kw)


def test_the_batched_terms_are_the_tasks_terms(make):
    """Same seafloor; three CPU episodes' starts copied into three worlds: 10 s of the same random actions give the
    CPU env's observations, rewards, reward terms and (no) ends."""
    from auv_mujoco.tasks.gym_env import AUVEnv

    cpu = [AUVEnv("seafloor_following", "fast") for _ in range(3)]
    warp = make(3)
    obs_c = np.stack([e.reset(seed=10 + i)[0] for i, e in enumerate(cpu)])
    warp.reset(seed=0)
    d = [e.physics.data for e in cpu]
    warp.set_state([x.qpos for x in d], [x.qvel for x in d], [x.act for x in d])
    assert np.abs(warp._obs.numpy() - obs_c).max() < OBS_ATOL
    rng = np.random.default_rng(0)
    worst_obs = worst_reward = 0.0
    for _ in range(100):
        a = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
        out = [e.step(a[i]) for i, e in enumerate(cpu)]
        obs, reward, terminated, truncated, info = warp.step(torch.from_numpy(a))
        ref = np.array([o[1] for o in out])
        worst_obs = max(worst_obs, float(np.abs(obs.numpy() - np.stack([o[0] for o in out])).max()))
        worst_reward = max(worst_reward, float((np.abs(reward.numpy() - ref) / (1 + 1e-4 * np.abs(ref))).max()))
        for term in ("altitude", "pitch", "pitch_rate", "control_change"):
            assert np.allclose(info[f"reward/{term}"].numpy(), [o[4][f"reward/{term}"] for o in out],
                               atol=REWARD_ATOL, rtol=1e-4), term
        assert terminated.tolist() == [o[2] for o in out] and truncated.tolist() == [o[3] for o in out]
    assert worst_obs < OBS_ATOL and worst_reward < REWARD_ATOL, (worst_obs, worst_reward)
    for e in cpu:
        e.close()


def test_a_crash_ends_one_world_which_restarts_in_the_same_step(make):
    env = make(3)
    obs0, _ = env.reset(seed=1)
    qpos, qvel, act = env.qpos.numpy().copy(), env.qvel.numpy().copy(), env.act.numpy().copy()
    qpos[1, 2] = -0.3  # breaking the surface
    env.set_state(qpos, qvel, act)
    obs, reward, terminated, truncated, info = env.step(torch.zeros(3, 1))
    assert terminated.tolist() == [False, True, False] and not truncated.any()
    assert reward[1] < -9000 and info["final_obs"][1, 0] < -27  # dz of the crash: 27.7 m above the reference
    assert abs(float(obs[1, 0])) <= 2.5  # a new start within the depth offset
    assert torch.equal(obs[[0, 2]], info["final_obs"][[0, 2]])
    assert int(env._steps[1]) == 0 and int(env._steps[0]) == 1


def test_a_diverging_world_is_flagged_and_never_poisons_the_others(make):
    clean, bad = make(3), make(3)
    clean.reset(seed=2)
    bad.reset(seed=2)
    a = torch.full((3, 1), 0.3)
    poisoned = a.clone()
    poisoned[1, 0] = float("nan")
    _, _, _, _, _ = clean.step(a)
    obs, reward, terminated, _, info = bad.step(poisoned)
    assert info["diverged"].tolist() == [False, True, False] and terminated.tolist() == [False, True, False]
    assert torch.isfinite(obs).all() and torch.isfinite(reward).all() and reward[1] == CRASH  # the task's failure
    for _ in range(3):
        o_c, r_c, _, _, _ = clean.step(a)
        o_b, r_b, _, _, _ = bad.step(a)
    assert torch.equal(o_c[[0, 2]], o_b[[0, 2]]) and torch.equal(r_c[[0, 2]], r_b[[0, 2]])
    qvel = bad.qvel.numpy().copy()
    qvel[2, 0] = np.nan  # a state gone non-finite: the check after the step flags it
    bad.set_state(bad.qpos.numpy(), qvel, bad.act.numpy())
    _, _, terminated, _, info = bad.step(a)
    assert info["diverged"].tolist() == [False, False, True]
    assert torch.isfinite(bad.qvel).all()  # restarted


def _on_reference(env):
    """Every world on the reference at x = 0 (10 m over the crest, level), at the start speed."""
    qpos, qvel, act = env.qpos.numpy().copy(), env.qvel.numpy().copy(), env.act.numpy().copy()
    qpos[:, :3] = [0.0, 0.0, -28.0]
    qpos[:, 3:7] = [1.0, 0.0, 0.0, 0.0]
    qvel[:, :6] = [1.2566, 0, 0, 0, 0, 0]
    return qpos, qvel, act


def test_time_limit_seeds_and_bad_input(make):
    env = make(2, task_kwargs={"time_limit": 0.5})
    first, _ = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    assert torch.equal(first, again) and not torch.equal(first[0], first[1])
    for k in range(5):
        _, _, terminated, truncated, info = env.step(torch.zeros(2, 1))
        assert truncated.all() == (k == 4) and not terminated.any()
    # a 0.5 s episode: the criterion's window is the whole episode; a start 1-2 m off is never within 0.1 m
    assert info["criterion_fraction"].tolist() == [0.0, 0.0] and not info["success"].any()
    env.set_state(*_on_reference(env))
    for _ in range(5):
        _, _, _, truncated, info = env.step(torch.zeros(2, 1))
    assert truncated.all() and info["success"].all() and info["criterion_fraction"].min() > 0.9
    with pytest.raises(ValueError, match=r"shape \(2,\), expected \(2, 1\)"):
        env.step(torch.zeros(2))
    with pytest.raises(gymnasium.error.ResetNeeded):
        make(1).step(torch.zeros(1, 1))
    env.close()
    with pytest.raises(RuntimeError, match="after close"):
        env.step(torch.zeros(2, 1))
    with pytest.raises(ValueError, match="unknown task_kwargs for the Warp backend: sonar"):
        make(1, task_kwargs={"sonar": 1})
    with pytest.raises(ValueError, match="bad task_kwargs for seafloor_following/terrain: .*'sonar'"):
        make(1, task="terrain", task_kwargs={"sonar": 1})
    with pytest.raises(ValueError, match="time_limit .* positive and finite, got 0"):
        make(1, task_kwargs={"time_limit": 0})


def test_backend_warp_through_gymnasium(make):
    from auv_mujoco.tasks.vector_env import make_vector_env

    envs = gymnasium.make_vec("auv_mujoco/SeafloorFollowingFast-v0", num_envs=2, backend="warp")
    obs, _ = envs.reset(seed=0)
    assert tuple(obs.shape) == (2, 10) and envs.metadata["backend"] == "warp"
    with pytest.raises(ValueError, match="takes task_kwargs and device only; got nthread"):
        make_vector_env(2, "seafloor_following", "fast", nthread=1, backend="warp")
    with pytest.raises(ValueError, match="SAME_STEP"):
        make_vector_env(2, "seafloor_following", "fast", autoreset_mode="NextStep", backend="warp")
    with pytest.raises(ValueError, match="unknown backend 'gpu'"):
        make_vector_env(2, "seafloor_following", "fast", backend="gpu")


def _course(n, **kw):
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    return WarpVectorEnv(n, "obstacle_course", "paper", device="cpu", task_kwargs=kw)


@pytest.mark.parametrize("domain, task", [t for t in ALL_TASKS if t != ("seafloor_following", "fast")],
                         ids=[f"{d}/{t}" for d, t in ALL_TASKS if (d, t) != ("seafloor_following", "fast")])
def test_every_task_is_the_cpu_task(make, domain, task):
    """``benchmarks/warp_equivalence.py``'s env table: world i's episodes are the CPU env's of seed + i (start,
    target, layout, current, path, terrain, first scan), and 10 s of the same random actions give the CPU env's
    observations (the obstacle course's 225-beam sonar included), rewards and ends. Measured: observations within
    4.3e-5 of 1 + |value|, rewards within 4.4e-4 (the obstacle course's progress term differences positions ~400 m
    out in float32)."""
    from benchmarks.warp_equivalence import env_equivalence

    row = env_equivalence(domain, task)
    assert row["ends_agree"] and row["seconds"] > 0, row
    assert row["reset_obs"] < 1e-5 and row["obs"] < 1e-3 and row["reward"] < REWARD_ATOL, row
    if domain == "obstacle_course":
        assert row["sphere_in_view"], row
    if task == "trajectory":
        assert row["kinds"] == ["circle", "helix", "lemniscate", "line"], row


def test_a_collision_restarts_a_world_on_its_next_cpu_episode(make):
    from auv_mujoco.tasks.gym_env import AUVEnv

    warp = _course(2)
    warp.reset(seed=7)
    for _ in range(warp.task.REFILL_EVERY):  # the host draws every world's next episode by now
        warp.step(torch.zeros(2, 3))
    qpos, qvel, act = warp.qpos.numpy().copy(), warp.qvel.numpy().copy(), warp.act.numpy().copy()
    qpos[1, :3] = warp.task.live["centres"][1, 0].numpy()  # inside a sphere
    warp.set_state(qpos, qvel, act)
    obs, reward, terminated, _, info = warp.step(torch.zeros(2, 3))
    assert terminated.tolist() == [False, True] and info["collision"].tolist() == [False, True]
    assert reward[1] < -99
    cpu = AUVEnv("obstacle_course", "paper")
    cpu.reset(seed=8)
    second, _ = cpu.reset()  # the CPU env's next episode of the same generator
    assert np.abs(obs[1].numpy() - second).max() < 1e-5
    assert int(warp.task.starved.sum()) == 0
    qpos = warp.qpos.numpy().copy()
    qpos[1, :3] = warp.task.live["centres"][1, 0].numpy()
    warp.set_state(qpos, warp.qvel.numpy(), warp.act.numpy())
    warp.step(torch.zeros(2, 3))  # a second end before the next refill: counted, the episode replayed
    assert warp.task.starved.tolist() == [0, 1]
    cpu.close()


def test_closing_frees_the_host_side(make):
    warp = _course(1)
    warp.reset(seed=0)
    cpu = warp.task._cpu
    warp.close()
    assert warp.task._cpu is None and not cpu.physics.hydro.attached


def test_the_echo_model_on_warp_is_the_cpu_ones_on_the_same_host_drawn_noise(make):
    """The ``typical`` echo model with more clutter, dropout and multipath: each world's scans draw from its CPU
    episode's generator, so 10 s of the same actions give the CPU env's observations (its sonar through the model),
    rewards and ends. (Range bins off: a float32 range within 1e-5 m of a bin edge may round to the other bin.)"""
    from benchmarks.warp_equivalence import env_equivalence

    sonar = {"preset": "typical", "clutter_rate": 3.0, "range_resolution": 0.0, "dropout": 0.3, "multipath": 0.5,
             "multipath_plane": -40.0}  # the course runs at 50 m depth: a plane 10 m above
    row = env_equivalence("obstacle_course", "paper", task_kwargs={"sonar": sonar})
    assert row["ends_agree"] and row["seconds"] > 0 and row["sphere_in_view"], row
    assert row["reset_obs"] < 1e-5 and row["obs"] < 1e-3 and row["reward"] < REWARD_ATOL, row


def test_the_obstacle_course_refuses_an_imaging_sonar_and_a_bad_argument(make):
    with pytest.raises(ValueError, match="warp backend has no imaging sonar yet"):
        _course(1, imaging=True)
    with pytest.raises(ValueError, match="bad task_kwargs for obstacle_course/paper: .*'speed_of_light'"):
        _course(1, speed_of_light=1.0)
