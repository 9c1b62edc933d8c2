"""dm_control's own suite checks (``dm_control/suite/suite_test.py``, dm-control 1.0.52) over every
``auv_mujoco.tasks`` domain and task, with its policy and stepping helpers.

Ported as written, except: ``test_visualize_reward`` has no equivalent (no task declares ``REWARD_VIZ``
materials) and rewards are checked against each task's documented ``reward_bounds`` (dm_control's [0, 1] holds for
its ``BENCHMARKING`` tasks only, none of ours). Sonar cells that echo nothing read exactly 0 (a miss,
paper 002 Eq. 5) and stay constant: the check excludes those, and only those (the obstacle-course docstring gives
the measured counts); ``test_every_sonar_cell_sees_a_sphere_that_fills_its_beams`` shows that none is dead.
"""

import numpy as np
import pytest
from dm_control.rl import control

from auv_mujoco import tasks

ALL = list(tasks.ALL_TASKS)
IDS = [f"{d}-{t}" for d, t in ALL]
DOMAINS = sorted({d for d, _ in ALL})
OBJECTS = [("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"), ("site", "nsite"), ("camera", "ncam"),
           ("light", "nlight"), ("mesh", "nmesh"), ("hfield", "nhfield"), ("texture", "ntex"),
           ("material", "nmat"), ("equality", "neq"), ("tendon", "ntendon"), ("actuator", "nu"),
           ("sensor", "nsensor"), ("numeric", "nnumeric"), ("text", "ntext"), ("tuple", "ntuple")]


def step_environment(env, policy, **kwargs):
    # imported here, after auv_mujoco has set MUJOCO_GL=egl: dm_control.suite picks its GL backend on import
    from dm_control.suite import suite_test

    return suite_test.step_environment(env, policy, **kwargs)


def uniform_random_policy(action_spec, random=None):
    from dm_control.suite import suite_test

    return suite_test.uniform_random_policy(action_spec, random=random)


def _load(domain, task, seed=None, **environment_kwargs):
    kwargs = {} if seed is None else {"random": seed}
    return tasks.load(domain, task, task_kwargs=kwargs, environment_kwargs=environment_kwargs or None)


def _trajectory(domain, task, seed, **kwargs):
    env = _load(domain, task, seed)
    return step_environment(env, uniform_random_policy(env.action_spec(), random=seed), **kwargs)


def test_constants():
    assert len(ALL) == sum(len(tasks.tasks_of(d)) for d in DOMAINS) == len(set(ALL))


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_components_have_names(domain, task):
    model = _load(domain, task).physics.model
    for object_type, size in OBJECTS:
        for i in range(getattr(model, size)):
            assert model.id2name(i, object_type) != "", f"{model.name!r} has an unnamed {object_type} with ID {i}"


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_model_has_at_least_2_cameras(domain, task):
    assert _load(domain, task).physics.model.ncam >= 2


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_task_conforms_to_spec(domain, task):
    env = _load(domain, task)
    obs_spec = env.observation_spec()
    lo, hi = env.task.reward_bounds(env.physics)
    for ts in step_environment(env, uniform_random_policy(env.action_spec())):
        obs = dict(ts.observation)
        for name, spec in obs_spec.items():
            arr = obs.pop(name)
            assert arr.shape == spec.shape and arr.dtype == spec.dtype, name
            assert np.all(np.isfinite(arr)), f"{name!r} has non-finite value(s): {arr!r}"
        assert not obs, f"observation arrays not in the spec: {list(obs)}"
        if ts.first():
            assert ts.discount is None and ts.reward is None
        else:
            assert isinstance(ts.discount, float) and 0.0 <= ts.discount <= 1.0
            assert isinstance(ts.reward, float) and lo <= ts.reward <= hi


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_environment_is_deterministic(domain, task):
    for ts1, ts2 in zip(_trajectory(domain, task, 0), _trajectory(domain, task, 0)):
        assert ts1.step_type == ts2.step_type and ts1.reward == ts2.reward and ts1.discount == ts2.discount
        for key in ts1.observation:
            np.testing.assert_array_equal(ts1.observation[key], ts2.observation[key], err_msg=key)


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_task_supports_environment_kwargs(domain, task):
    env = _load(domain, task, flat_observation=True)
    assert set(env.observation_spec()) == {control.FLAT_OBSERVATION_KEY}
    assert set(env.reset().observation) == {control.FLAT_OBSERVATION_KEY}


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_observation_arrays_dont_share_memory(domain, task):
    env = _load(domain, task)
    first = env.reset()
    second = env.step(np.zeros(env.action_spec().shape))
    for name, array in first.observation.items():
        assert not np.may_share_memory(array, second.observation[name]), name


def _constant_elements(domain, task, steps):
    """Observation name -> mask of the elements that never change over 2 random episodes (seed 0); sonar cells
    that are constant at 0 (misses) are left out, any other constant sonar value is kept."""
    env = _load(domain, task)
    observations = {name: [] for name in env.observation_spec()}
    for ts in _trajectory(domain, task, 0, num_episodes=2, max_steps_per_episode=steps):
        for name, array in ts.observation.items():
            observations[name].append(array)
    failures = {}
    for name, arrays in observations.items():
        stacked = np.array(arrays)
        constant = np.all(stacked == stacked[0], axis=0)
        if name in getattr(env.task, "SPARSE_OBSERVATIONS", ()):
            constant &= stacked[0] != 0.0
        if np.any(constant):
            failures[name] = constant
    return failures


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_observations_dont_contain_constant_elements(domain, task):
    failures = _constant_elements(domain, task, 1000)  # dm_control's length: 8 s for all tasks on 2 cores
    assert not failures, failures


@pytest.mark.parametrize("domain, task", ALL, ids=IDS)
def test_initial_state_is_randomized(domain, task):
    env = _load(domain, task, 42)
    obs1, obs2 = env.reset().observation, env.reset().observation
    assert not all(np.all(obs1[k] == obs2[k]) for k in obs1)


@pytest.mark.parametrize("task", tasks.tasks_of("obstacle_course"))
def test_every_sonar_cell_sees_a_sphere_that_fills_its_beams(task):
    """A sphere of 20 m radius around the vehicle (rays from inside meet its far side): every cell echoes, so a
    sonar cell constant at 0 over a rollout is a miss, not a dead beam."""
    env = _load("obstacle_course", task, 0)
    env.reset()
    physics = env.physics
    n = len(physics.obstacle_ids)
    centres = np.array([0.0, 0.0, 5e3]) + 30.0 * np.arange(n)[:, None] * np.array([1.0, 0.0, 0.0])  # parked
    radii = np.ones(n)
    centres[0], radii[0] = physics.position(), 20.0
    physics.set_obstacles(centres, radii)
    physics.forward()
    env.task.after_step(physics)
    sonar = env.task.get_observation(physics)["sonar"]
    assert sonar.shape == (8, 8) and np.all(sonar > 0.0), sonar
