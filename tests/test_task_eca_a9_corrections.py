"""The named corrections of paper 000's tasks (``tasks/eca_a9/corrections.py``): each changes what its table says on
every engine, and a bad one is refused by name before anything is built."""

import numpy as np
import pytest

from auv_mujoco import tasks
from auv_mujoco.tasks.batch_env import BatchVectorEnv
from auv_mujoco.tasks.eca_a9 import corrections
from auv_mujoco.tasks.eca_a9.base import FIN_LIMIT
from auv_mujoco.tasks.eca_a9.task import Position, Posture, Trajectory
from auv_mujoco.tasks.gym_env import AUVEnv

CLASSES = {"posture": Posture, "position": Position, "trajectory": Trajectory}


def test_every_correction_changes_terms_its_tasks_have():
    for name, c in corrections.CORRECTIONS.items():
        assert c.tasks and set(c.tasks) <= set(CLASSES), name
        assert c.weights or c.fin_limit is not None, name
        for task in c.tasks:
            assert set(c.weights) <= set(CLASSES[task].TERMS), (name, task)
            assert all(w != CLASSES[task].TERMS[k][0] for k, w in c.weights.items()), (name, task)  # a change
        assert c.fin_limit is None or 0 < c.fin_limit < FIN_LIMIT


@pytest.mark.parametrize("task", list(CLASSES))
def test_each_correction_sets_its_weights_and_fin_range(task):
    for name, c in corrections.CORRECTIONS.items():
        if task not in c.tasks:
            continue
        env = tasks.load("eca_a9", task, {"corrections": [name]})
        t, plain = env.task, tasks.load("eca_a9", task).task
        assert t.corrections == (name,)
        assert t.weights == {**plain.weights, **c.weights}
        limit = FIN_LIMIT if c.fin_limit is None else c.fin_limit
        spec = env.action_spec()
        np.testing.assert_array_equal(spec.maximum[:4], [limit] * 4)
        np.testing.assert_array_equal(spec.minimum[:4], [-limit] * 4)
    assert tasks.load("eca_a9", task).task.corrections == ()


def test_a_corrected_task_steps_the_same_in_the_batched_env_as_alone():
    """The batched env reads the corrected weights and action range from the task: the same rewards, world by
    world, as single envs (the parity test of tests/test_batch_env.py, on a corrected task)."""
    kwargs = {"time_limit": 1.0, "corrections": ["fin_range", "smooth_control", "arrival_bonus"]}
    batch = BatchVectorEnv(2, "eca_a9", "position", kwargs)
    singles = [AUVEnv("eca_a9", "position", kwargs) for _ in range(2)]
    try:
        obs, _ = batch.reset(seed=3)
        for i, env in enumerate(singles):
            np.testing.assert_array_equal(obs[i], env.reset(seed=3 + i)[0])
        rng = np.random.default_rng(0)
        for _ in range(8):
            actions = rng.uniform(-1.0, 1.0, (2, *batch.single_action_space.shape))
            _, reward, _, _, infos = batch.step(actions)
            for i, env in enumerate(singles):
                _, r, _, _, info = env.step(actions[i])
                assert reward[i] == pytest.approx(r, rel=1e-12, abs=1e-15)
                assert infos["reward/control"][i] == pytest.approx(info["reward/control"], rel=1e-12, abs=1e-15)
        assert singles[0].env.task.weights["control"] == 1.0 and singles[0].env.task.weights["success"] == 300.0
    finally:
        batch.close()
        for env in singles:
            env.close()


@pytest.mark.parametrize("kwargs, message", [
    ({"corrections": ["arrival"]}, r"unknown correction\(s\) 'arrival'; valid: arrival_bonus, progress_reward"),
    ({"corrections": 3}, r"corrections must be a name or a list of names"),
    ({"corrections": ["fin_range", "fin_range"]}, r"corrections lists a name twice"),
    ({"corrections": ["arrival_bonus"]}, r"correction 'arrival_bonus' is for the position task, not posture"),
    ({"corrections": ["fin_range"], "fin_limit": 0.2}, r"correction 'fin_range' sets fin_limit, which is also given"),
    ({"corrections": ["progress_reward"], "weights": {"progress": 2.0}},
     r"correction 'progress_reward' sets the weight of progress, which weights also sets"),
    ({"weights": {"succes": 300.0}}, r"weights: unknown term\(s\) 'succes' of the posture task; its terms: attitude"),
])
def test_bad_corrections_and_weights_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        tasks.load("eca_a9", "posture", kwargs)


def test_a_single_name_is_one_correction():
    assert tasks.load("eca_a9", "posture", {"corrections": "progress_reward"}).task.corrections == ("progress_reward",)
