"""The CPU batched env (``tasks/batch_env.py``) against N single environments: the same transitions (bit for bit
here; to the last bit numpy may round otherwise for other array lengths, :func:`_same`), on every task that has
one, through resets, stochastic currents, per-world seafloors and divergence; its SB3 adapter
against the per-world one (``DummyVecEnv`` semantics, monitor files); and its refusals."""

import csv
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

from auv_mujoco.tasks import registry
from auv_mujoco.tasks.batch_env import BatchVectorEnv
from auv_mujoco.tasks.gym_env import AUVEnv

TINY_SONAR = {"n_horizontal": 3, "n_vertical": 3, "cone_rays": 4}
#: task -> kwargs giving short episodes, so that every run goes through resets
CASES = {("seafloor_following", "fast"): {"time_limit": 2.0},
         ("seafloor_following", "paper"): {"time_limit": 6.0},
         ("seafloor_following", "paper_mss"): {"time_limit": 6.0},
         ("seafloor_following", "terrain"): {"time_limit": 6.0},
         ("obstacle_course", "paper"): {"time_limit": 1.5, "sonar": TINY_SONAR},
         ("obstacle_course", "dense"): {"time_limit": 1.5, "sonar": TINY_SONAR},
         # the whole echo model on (sonar/echo.py): noise, detection by incidence and range, clutter, quantisation
         ("obstacle_course", "current"): {"time_limit": 1.5, "sonar": {**TINY_SONAR, "preset": "typical",
                                                                        "dropout": 0.1, "clutter_rate": 2.0}},
         ("eca_a9", "posture"): {"time_limit": 1.0},
         ("eca_a9", "position"): {"time_limit": 1.0},
         ("eca_a9", "trajectory"): {"time_limit": 1.0, "max_path_error": 2.5}}  # some starts lose the reference
N, STEPS = 3, 30


def _same(a, b) -> bool:
    """Equal, up to the last bit numpy may round differently for one world and for N: its SIMD loops can take other
    paths for other array lengths on some CPUs. Float32 observations within one of their ulps (a float64 difference
    of 1e-16 may round the other way), float64 within 1e-12 relative; on the development machine they are equal."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == np.float32 or b.dtype == np.float32:
        return bool(np.all(np.abs(a - b) <= np.spacing(np.abs(b.astype(np.float32)))))
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        return bool(np.all((a == b) | (np.abs(a - b) <= 1e-12 * np.abs(b)) | (np.isnan(a) & np.isnan(b))))
    return bool(np.array_equal(a, b))


def test_every_task_with_a_batched_env_is_tested_here():
    assert {(e.domain, e.task) for e in registry.TASKS if e.batch} == set(CASES)


def _compare_info(batched: dict, i: int, single: dict):
    for k, v in single.items():
        assert batched[f"_{k}"][i], k
        assert _same(batched[k][i], v), k
    extra = [k for k in batched if not k.startswith("_") and batched[f"_{k}"][i] and k not in single]
    assert not extra


@pytest.mark.parametrize("domain, task", list(CASES), ids=[f"{d}/{t}" for d, t in CASES])
def test_the_batched_env_steps_as_n_single_envs(domain, task):
    kwargs = CASES[(domain, task)]
    batch = BatchVectorEnv(N, domain, task, kwargs, nthread=2)
    singles = [AUVEnv(domain, task, kwargs) for _ in range(N)]
    try:
        obs, infos = batch.reset(seed=7)
        for i, env in enumerate(singles):
            o, info = env.reset(seed=7 + i)
            assert _same(obs[i], o)
            _compare_info(infos, i, info)
        rng = np.random.default_rng(0)
        ended, episodes, failures, kinds = np.zeros(N, dtype=bool), 0, 0, set()
        for _ in range(STEPS):
            actions = rng.uniform(-1.0, 1.0, (N, *batch.single_action_space.shape))
            obs, reward, terminated, truncated, infos = batch.step(actions)
            for i, env in enumerate(singles):
                if ended[i]:  # NEXT_STEP: the world restarts in this step
                    (o, info), r, te, tr = env.reset(), 0.0, False, False
                else:
                    o, r, te, tr, info = env.step(actions[i])
                assert _same(obs[i], o) and _same(reward[i], r) and (terminated[i], truncated[i]) == (te, tr)
                _compare_info(infos, i, info)
                ended[i] = te or tr
                failures += int(info.get("failure", 0.0) > 0)
                if task == "trajectory":
                    kinds.add(env.env.task.path.kind)
            episodes += int((terminated | truncated).sum())
        assert episodes >= N
        if task == "trajectory":  # every kind of path, and losing the reference, met in the batch
            assert kinds == {"line", "circle", "helix", "lemniscate"} and failures, (kinds, failures)
    finally:
        batch.close()
        for env in singles:
            env.close()


def test_same_step_autoreset_gives_the_final_observation_and_info_as_the_per_world_vector_env():
    kwargs = {"time_limit": 1.0}
    batch = BatchVectorEnv(N, "seafloor_following", "fast", kwargs, autoreset_mode="SameStep")
    ref = gymnasium.make_vec("auv_mujoco/SeafloorFollowingFast-v0", num_envs=N, batched=False,
                             autoreset_mode="SameStep", task_kwargs=kwargs)
    try:
        assert _same(batch.reset(seed=1)[0], ref.reset(seed=1)[0])
        ended_any = False
        for _ in range(12):
            a = np.full((N, 1), 0.3)
            got, want = batch.step(a), ref.step(a)
            for x, y in zip(got[:4], want[:4]):
                assert _same(x, y)
            if "final_obs" in want[4]:
                ended_any = True
                ended = want[4]["_final_obs"]
                assert np.array_equal(got[4]["_final_obs"], ended)
                for i in np.flatnonzero(ended):
                    assert _same(got[4]["final_obs"][i], want[4]["final_obs"][i])
                    for k, v in want[4]["final_info"].items():
                        if not k.startswith("_") and want[4]["final_info"][f"_{k}"][i]:
                            assert _same(got[4]["final_info"][k][i], v[i]), k
        assert ended_any
    finally:
        batch.close()
        ref.close()


def test_a_diverged_world_ends_with_the_tasks_failure_and_leaves_the_others_alone():
    batch = BatchVectorEnv(3, "seafloor_following", "fast", nthread=2)
    single = AUVEnv("seafloor_following", "fast")
    try:
        obs0, _ = batch.reset(seed=0)
        single.reset(seed=0)
        shard, j = batch.world(1)
        shard.qvel[j] = np.nan  # world 1's state breaks; MuJoCo's checks catch it in the step
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            obs, reward, terminated, truncated, info = batch.step(np.zeros((3, 1)))
        o, r, *_ = single.step(np.zeros(1))
        assert info["diverged"].tolist() == [False, True, False] and terminated.tolist() == [False, True, False]
        assert reward[1] == -10000.0 and np.array_equal(obs[1], obs0[1]) and np.all(np.isfinite(obs))
        assert _same(obs[0], o) and _same(reward[0], r)  # world 0 is world 0 of seed 0, untouched
        obs, reward, terminated, _, info = batch.step(np.zeros((3, 1)))  # world 1 restarts
        assert reward[1] == 0.0 and not terminated[1] and np.all(np.isfinite(shard.qvel))
    finally:
        batch.close()
        single.close()


def test_bad_calls_are_refused_by_name_and_change_nothing():
    with pytest.raises(ValueError, match="num_envs"):
        BatchVectorEnv(0, "seafloor_following", "fast")
    with pytest.raises(ValueError, match="nthread"):
        BatchVectorEnv(2, "seafloor_following", "fast", nthread=0)
    with pytest.raises(ValueError, match="time_limit"):
        BatchVectorEnv(2, "seafloor_following", "fast", {"time_limit": -1.0})
    with pytest.MonkeyPatch.context() as mp:  # a task added without batched terms is refused by name
        entry = registry.entry("eca_a9", "trajectory")
        mp.setitem(registry._BY_NAME, ("eca_a9", "trajectory"), entry._replace(batch=None))
        with pytest.raises(ValueError, match="no batched CPU env"):
            BatchVectorEnv(2, "eca_a9", "trajectory")
    batch = BatchVectorEnv(2, "seafloor_following", "fast", {"time_limit": 0.2}, autoreset_mode="Disabled")
    try:
        with pytest.raises(ResetNeeded):
            batch.step(np.zeros((2, 1)))
        batch.reset(seed=0)
        before = [s.batch.state.copy() for s in batch.shards]
        with pytest.raises(ValueError, match="shape"):
            batch.step(np.zeros((3, 1)))
        with pytest.raises(ValueError, match=r"worlds \[1\]"):
            batch.step(np.array([[0.0], [np.nan]]))
        with pytest.raises(ValueError, match="seed"):
            batch.reset(seed=[1, 2, 3])
        assert all(np.array_equal(s.batch.state, b) for s, b in zip(batch.shards, before))  # nothing was stepped
        batch.step(np.zeros((2, 1)))
        batch.step(np.zeros((2, 1)))
        with pytest.raises(ResetNeeded, match="DISABLED"):
            batch.step(np.zeros((2, 1)))
    finally:
        batch.close()
    with pytest.raises(RuntimeError, match="after close"):
        batch.step(np.zeros((2, 1)))


def test_make_vec_picks_the_batched_env_where_the_task_has_one():
    venv = gymnasium.make_vec("auv_mujoco/SeafloorFollowingFast-v0", num_envs=2)
    assert isinstance(venv, BatchVectorEnv) and venv.nthread == 1  # two worlds: one shard
    venv.close()
    venv = gymnasium.make_vec("auv_mujoco/SeafloorFollowingFast-v0", num_envs=2, nthread=2)
    assert venv.nthread == 2 and len(venv.shards) == 2
    venv.close()
    venv = gymnasium.make_vec("auv_mujoco/Trajectory-v0", num_envs=2, batched=False)
    assert not isinstance(venv, BatchVectorEnv)
    venv.close()


def _rows(path):
    with open(path) as f:
        next(f)  # the JSON header line
        return [(float(r["r"]), int(r["l"])) for r in csv.DictReader(f)]


def test_the_sb3_adapter_matches_the_per_world_one_and_writes_the_same_monitor_files(tmp_path):
    from stable_baselines3.common.monitor import Monitor

    from auv_mujoco.train import envs
    from auv_mujoco.train.batch_adapter import BatchVecEnv
    from auv_mujoco.train.vec_adapter import BatchedVecEnv

    kwargs = {"time_limit": 1.0}
    new = envs.make_batched_env("seafloor_following/fast", 5, 2, kwargs, tmp_path / "new", nthread=2)
    venv = gymnasium.make_vec("auv_mujoco/SeafloorFollowingFast-v0", num_envs=2, batched=False, task_kwargs=kwargs)
    old = BatchedVecEnv(venv, [lambda e, i=i: Monitor(e, str(tmp_path / "old" / f"worker{i}")) for i in range(2)])
    old.seed(5)
    old.reset()
    try:
        assert isinstance(new, BatchVecEnv) and new.env_is_wrapped(Monitor) == [True, True]
        rng = np.random.default_rng(1)
        for _ in range(25):
            a = rng.uniform(-1, 1, (2, 1))
            for env in (new, old):
                env.step_async(a)
            (o1, r1, d1, i1), (o2, r2, d2, i2) = new.step_wait(), old.step_wait()
            assert _same(o1, o2) and _same(r1, r2) and np.array_equal(d1, d2)
            for x, y in zip(i1, i2):
                assert set(x) == set(y)
                for k in y:
                    if k == "episode":
                        assert x[k]["l"] == y[k]["l"] and _same(x[k]["r"], y[k]["r"])
                    else:
                        assert _same(x[k], y[k]), k
    finally:
        new.close()
        old.close()
    for i in range(2):
        rows = _rows(tmp_path / "new" / f"worker{i}.monitor.csv")
        old_rows = _rows(tmp_path / "old" / f"worker{i}.monitor.csv")
        assert rows and [r[1] for r in rows] == [r[1] for r in old_rows]
        assert _same([r[0] for r in rows], [r[0] for r in old_rows])


@pytest.mark.parametrize("nthread", [1, 2, 4])
def test_the_shards_and_threads_change_no_transition(nthread):
    """One shard, two, or as many as worlds (4 threads for 3 worlds: 3 shards): the same transitions."""
    kwargs = {"time_limit": 1.0}
    ref = BatchVectorEnv(3, "obstacle_course", "current", {**kwargs, "sonar": TINY_SONAR}, nthread=1)
    env = BatchVectorEnv(3, "obstacle_course", "current", {**kwargs, "sonar": TINY_SONAR}, nthread=nthread)
    try:
        assert len(env.shards) == min(nthread, 3)
        assert _same(ref.reset(seed=4)[0], env.reset(seed=4)[0])
        rng = np.random.default_rng(2)
        for _ in range(15):
            a = rng.uniform(-1, 1, (3, 3))
            for x, y in zip(ref.step(a)[:4], env.step(a)[:4]):
                assert _same(x, y)
    finally:
        ref.close()
        env.close()


def test_a_masked_reset_restarts_those_worlds_only():
    batch = BatchVectorEnv(3, "eca_a9", "posture", {"time_limit": 1.0})
    singles = [AUVEnv("eca_a9", "posture", {"time_limit": 1.0}) for _ in range(3)]
    try:
        with pytest.raises(ResetNeeded, match="before a full reset"):
            batch.reset(options={"reset_mask": np.array([True, False, False])})
        batch.reset(seed=0)
        for i, e in enumerate(singles):
            e.reset(seed=i)
        a = np.zeros((3, 5))
        batch.step(a)
        for e in singles:
            e.step(a[0])
        with pytest.raises(ValueError, match="reset_mask"):
            batch.reset(options={"reset_mask": np.array([False, False, False])})
        obs, info = batch.reset(seed=[None, 9, None], options={"reset_mask": np.array([False, True, False])})
        o1, _ = singles[1].reset(seed=9)
        assert _same(obs[1], o1) and info["_failure"].tolist() == [False, True, False]
        obs, *_ = batch.step(a)
        for i, e in enumerate(singles):
            assert _same(obs[i], e.step(a[i])[0])
    finally:
        batch.close()
        for e in singles:
            e.close()


def test_the_sb3_adapter_appends_to_a_resumed_runs_monitor_files_and_refuses_other_envs(tmp_path):
    from auv_mujoco.train import envs
    from auv_mujoco.train.batch_adapter import BatchVecEnv

    kwargs = {"time_limit": 0.3}
    for elapsed in (0.0, 100.0):  # a first session, then a resumed one
        env = envs.make_batched_env("seafloor_following/fast", 0, 2, kwargs, tmp_path, monitor_elapsed_s=elapsed)
        for _ in range(3):
            env.step_async(np.zeros((2, 1)))
            env.step_wait()
        env.close()
        env.close()  # twice is fine
    rows = _rows(tmp_path / "worker0.monitor.csv")
    assert [r[1] for r in rows] == [3, 3]
    with pytest.raises(TypeError, match="SAME_STEP"):
        BatchVecEnv(BatchVectorEnv(2, "seafloor_following", "fast"))
    with pytest.raises(TypeError, match="BatchVectorEnv"):
        BatchVecEnv(AUVEnv("seafloor_following", "fast"))
