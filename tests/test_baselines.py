"""PID baselines through the evaluation's own episode loop (``run_episode``) on held-out seeds (the gains were tuned
on seeds 100-119; ``auv-mujoco evaluate`` starts at 100000)."""


import gymnasium
import numpy as np
import pytest

import auv_mujoco  # noqa: F401  (registers the Gymnasium ids)
from auv_mujoco.hydro.model.fossen import wrap_angle
from auv_mujoco.train import baselines, metrics
from auv_mujoco.train.evaluate import run_episode

SEED = 100_000


def _run(env_id, seed=SEED, **task_kwargs):
    """One PID episode as ``evaluate`` builds it; returns the record and the (still open) environment."""
    env = gymnasium.make(env_id, task_kwargs=task_kwargs)
    base = env.unwrapped
    policy = baselines.make("pid", base.domain, base._lo, base._hi, base.control_dt, seed=seed)
    return run_episode(env, policy, seed), env


def test_unknown_domain_lists_the_available_ones():
    with pytest.raises(ValueError, match="available: eca_a9, obstacle_course, seafloor_following"):
        baselines.make("pid", "unknown_domain", [0.0], [1.0], 0.1)


def test_eca_controller_rejects_an_observation_of_no_known_task():
    with pytest.raises(ValueError, match="none of posture"):
        baselines.ECA9PID(0.1)({"velocity": np.zeros(3), "angular_velocity": np.zeros(3)})


def test_obstacle_course_pid_reaches_the_paper_target_without_collision():
    hist, env = _run("auv_mujoco/ObstacleCourse-v0")
    assert hist["terminated"] and hist["terms"]["target"][-1] == 100.0
    assert min(hist["terms"]["collision"]) == 0.0 and min(hist["signals"]["clearance"]) > 1.0
    assert hist["t"][-1] < 300.0  # 400 m at 2 m/s through the water plus the detours, well inside 400 s
    m = metrics.episode_metrics(hist, ["thrust", "rudder", "elevator"])  # paper 002's metrics
    assert m["success"] and not m["collision"] and m["time_to_success_s"] == pytest.approx(hist["t"][-1])
    assert len(hist["obstacles"]["radii"]) == 10 and len(hist["obstacles"]["target"]) == 3
    env.close()


def test_posture_pid_holds_the_target_attitude():
    hist, env = _run("auv_mujoco/Posture-v0", time_limit=30.0)
    task, physics = env.unwrapped.env.task, env.unwrapped.physics
    e0 = np.abs(wrap_angle(task.target - np.array(hist["euler"][0])))
    e = np.abs(task.error(physics))
    assert not hist["terminated"] and e0.max() > 0.5  # a real manoeuvre, held to the end of the episode
    assert e.max() < 0.01, e  # the integrals remove the PD's 0.02-0.05 rad roll / pitch offsets
    assert np.mean(hist["terms"]["precision"][-50:]) > 0.49  # of at most 0.5
    m = metrics.episode_metrics(hist, [])
    assert "success" not in m and not m["failure"]  # posture has no success event, only failures
    assert m["attitude_error_max_abs"] >= e0.max() * 0.99 and m["roll_error_mse"] < m["attitude_error_mse"]
    env.close()


def test_position_pid_reaches_the_target():
    hist, env = _run("auv_mujoco/Position-v0")
    assert hist["terminated"] and hist["terms"]["success"][-1] == 10.0 and max(hist["terms"]["failure"]) == 0.0
    assert hist["t"][-1] < 45.0
    m = metrics.episode_metrics(hist, [])
    assert m["success"] and m["time_to_success_s"] == pytest.approx(hist["t"][-1]) and m["position_error_max_abs"] > 20
    env.close()


@pytest.mark.parametrize("kind", ["line", "circle", "helix", "lemniscate"])
def test_trajectory_pid_keeps_the_path_error_bounded(kind):
    hist, env = _run("auv_mujoco/Trajectory-v0", time_limit=45.0, path_kinds=(kind,))
    task, physics = env.unwrapped.env.task, env.unwrapped.physics
    # the path error from the tracking term exp(-e / 2 m) (weight 0.5): run_episode records terms, not positions
    e = -task.tracking_scale * np.log(np.array(hist["terms"]["tracking"]) / task.weights["tracking"])
    assert not hist["terminated"] and e[-1] == pytest.approx(task.path_error(physics), abs=1e-6)
    assert e.max() < 4.0 and np.mean(e[-150:]) < 0.5, (e.max(), np.mean(e[-150:]))
    assert np.allclose(hist["signals"]["path_error"], e, atol=1e-6)
    env.close()
