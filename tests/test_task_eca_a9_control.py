"""ECA A9 posture / position / trajectory control (paper 000): terminations, rewards, targets, paths, and a
hand-written controller that makes progress on each task."""

import math

import numpy as np
import pytest

from auv_mujoco.hydro.model.fossen import wrap_angle
from auv_mujoco.tasks.eca_a9 import task as eca
from auv_mujoco.tasks.scenes import place_vehicle
from auv_mujoco.vehicles import eca_fins

TASKS = ("posture", "position", "trajectory")


def _env(task, seed=0, **kwargs):
    env = getattr(eca, task)(random=seed, **kwargs)
    env.reset()
    return env


def attitude_pd(physics, ref, speed):
    """PD on (roll, pitch, yaw) through the X-tail mix plus a speed loop. Signs of the mix: +roll command rolls
    to port (roll < 0), +pitch pitches bow-down, +yaw turns counter-clockwise; bow-up rate is -q (FLU)."""
    e = wrap_angle(np.asarray(ref) - physics.euler())
    u, _, _, p, q, r = physics.body_velocity()
    roll = np.clip(-(0.4 * e[0] - 0.05 * p), -0.1, 0.1)
    pitch = np.clip(-(0.3 * e[1] + 0.3 * q), -0.15, 0.15)
    yaw = np.clip(0.3 * e[2] - 0.3 * r, -0.15, 0.15)
    return np.r_[np.clip(eca_fins(roll, pitch, yaw), -0.35, 0.35), np.clip(404 * speed + 400 * (speed - u), 0, 1500)]


def line_of_sight(physics, point):
    """Level roll, pitch and yaw that point the bow at ``point``."""
    d = point - physics.position()
    return 0.0, math.atan2(d[2], math.hypot(d[0], d[1])), math.atan2(d[1], d[0])


# -- actions, terminations --------------------------------------------------------------------------------
def test_action_limits_are_the_documented_keyword_arguments():
    env = _env("posture")
    spec = env.action_spec()
    assert spec.name.split("\t") == ["fin0", "fin1", "fin2", "fin3", "thruster"]
    assert np.allclose(spec.minimum, [-0.35] * 4 + [0.0]) and np.allclose(spec.maximum, [0.35] * 4 + [1500.0])
    env.physics.free()
    env = _env("posture", fin_limit=0.2, thrust_range=(-500.0, 1000.0))
    spec = env.action_spec()
    assert np.allclose(spec.minimum, [-0.2] * 4 + [-500.0]) and np.allclose(spec.maximum, [0.2] * 4 + [1000.0])
    env.physics.free()


@pytest.mark.parametrize("task", TASKS)
def test_surface_seafloor_and_region_terminations(task):
    env = _env(task, **({"max_path_error": 1e3} if task == "trajectory" else {}))  # only the region matters
    ph, tk = env.physics, env.task
    assert tk.get_termination(ph) is None and tk.reward_terms(ph)["failure"] == 0.0
    # CO within 0.99 m (half a hull) of the surface or the seafloor at -100 m, or beyond 300 m horizontally
    for pos, ends in [((0.0, 0.0, -0.9), True), ((0.0, 0.0, -1.1), False), ((0.0, 0.0, -99.1), True),
                      ((0.0, 0.0, -98.9), False), ((250.0, 170.0, -50.0), True), ((250.0, 160.0, -50.0), False)]:
        place_vehicle(ph, pos, speed=2.0)
        assert (tk.get_termination(ph) == 0.0) == ends, pos
        assert tk.reward_terms(ph)["failure"] == (-10.0 if ends else 0.0)
    ph.free()


def test_position_success_ends_the_episode_with_the_bonus():
    env = _env("position", seed=3)
    ph, tk = env.physics, env.task
    place_vehicle(ph, tk.target + [2.5, 0.0, 0.0], speed=2.0)
    assert tk.get_termination(ph) is None and tk.reward_terms(ph)["success"] == 0.0
    place_vehicle(ph, tk.target + [1.5, 0.0, 0.0], speed=2.0)
    assert tk.get_termination(ph) == 0.0
    terms = tk.reward_terms(ph)
    assert terms["success"] == 10.0 and terms["failure"] == 0.0
    ph.free()


def test_trajectory_fails_when_the_reference_is_lost():
    env = _env("trajectory", seed=1)
    ph, tk = env.physics, env.task
    _, p, t = tk.reference(ph)
    side = np.cross(t, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    place_vehicle(ph, p + 19.0 * side, speed=1.5)
    assert tk.get_termination(ph) is None and tk.path_error(ph) == pytest.approx(19.0)
    place_vehicle(ph, p + 21.0 * side, speed=1.5)
    assert tk.get_termination(ph) == 0.0 and tk.reward_terms(ph)["failure"] == -10.0
    ph.free()


# -- rewards and observations ----------------------------------------------------------------------------
@pytest.mark.parametrize("task", TASKS)
def test_reward_is_the_sum_of_terms_within_bounds_and_observations_within_bounds(task):
    env = _env(task, seed=4)
    lo, hi = env.task.reward_bounds(env.physics)
    spec, rng = env.action_spec(), np.random.default_rng(4)
    obs = [env.reset().observation]
    for _ in range(200):
        ts = env.step(rng.uniform(spec.minimum, spec.maximum))
        assert ts.reward == pytest.approx(sum(env.task.terms.values()))
        assert lo <= ts.reward <= hi
        assert list(env.task.terms) == list(env.task.TERMS)
        obs.append(ts.observation)
        if ts.last():
            break
    for k, (blo, bhi) in env.task.OBS_BOUNDS.items():
        v = np.array([o[k] for o in obs])
        assert np.all(np.isfinite(v)) and v.min() >= blo and v.max() <= bhi, k
    flat = np.array([np.concatenate([np.ravel(v) for v in o.values()]) for o in obs])
    assert np.all(flat.std(axis=0) > 0)
    env.physics.free()


def test_posture_reward_is_highest_on_target_at_cruise_speed():
    env = _env("posture", seed=2)
    ph, tk = env.physics, env.task
    roll, pitch, yaw = tk.target
    place_vehicle(ph, eca.START, roll, pitch, yaw, speed=2.0)
    terms = tk.reward_terms(ph)
    assert terms["attitude"] == pytest.approx(0.5) and terms["precision"] == pytest.approx(0.5)
    assert terms["speed"] == pytest.approx(0.0, abs=1e-9)
    on_target = sum(terms.values())
    assert on_target == pytest.approx(tk.reward_bounds(ph)[1])
    place_vehicle(ph, eca.START, roll, pitch, yaw + 0.5, speed=1.0)
    terms = tk.reward_terms(ph)
    assert terms["precision"] < 0.01 and terms["speed"] == pytest.approx(-0.05) and sum(terms.values()) < on_target
    ph.free()


# -- targets and paths -------------------------------------------------------------------------------------
def _target(task, seed):
    env = _env(task, seed)
    target = env.task.target.copy()
    env.physics.free()  # detach the hydrodynamics callback
    return target


def test_targets_are_seeded_within_their_ranges_and_differ_across_seeds():
    for task in ("posture", "position"):
        a, b, c = (_target(task, s) for s in (0, 0, 1))
        assert np.array_equal(a, b) and not np.allclose(a, c)
    for s in range(20):
        r, p, _ = _target("posture", s)
        assert abs(r) <= 0.3 and abs(p) <= 0.3
        d = _target("position", s) - np.array(eca.START)
        assert 30.0 <= math.hypot(d[0], d[1]) <= 60.0 and abs(d[2]) <= 15.0


def test_path_kind_is_drawn_per_episode_from_the_tasks_generator():
    def kinds(seed):
        env = eca.trajectory(random=seed)
        out = [(env.reset(), env.task.path.kind)[1] for _ in range(24)]
        env.physics.free()
        return out

    assert kinds(7) == kinds(7) != kinds(8)
    assert set(kinds(7)) == set(eca.Path.KINDS)


@pytest.mark.parametrize("kind", eca.Path.KINDS)
def test_paths_start_at_the_origin_with_unit_speed_tangents(kind):
    paths = [eca.Path(np.random.RandomState(s), eca.START, (kind,)) for s in (5, 5, 6)]
    s = np.linspace(0.0, 180.0, 37)
    pts = [np.array([p.point(x) for x in s]) for p in paths]
    assert np.array_equal(pts[0], pts[1]) and not np.allclose(pts[0], pts[2])
    path = paths[0]
    assert np.allclose(path.point(0.0), eca.START)
    h = 1e-3
    for x in s:
        t = path.tangent(x)
        assert np.linalg.norm(t) == pytest.approx(1.0)
        assert np.allclose((path.point(x + h) - path.point(x - h)) / (2 * h), t, atol=1e-3)  # arc length
    local = (pts[0] - eca.START) @ path.R  # undo the random heading
    if kind == "line":
        assert np.allclose(local[:, 1], 0.0) and np.allclose(np.linalg.norm(local, axis=1), s)
    elif kind in ("circle", "helix"):
        centre = np.array([0.0, path.turn * path.radius])
        assert np.allclose(np.linalg.norm(local[:, :2] - centre, axis=1), path.radius)
        assert np.allclose(local[:, 2], s * math.sin(path.climb))
        assert (kind == "circle") == (path.climb == 0.0) and abs(path.climb) <= 0.15
        radial = local[:, :2] - centre
        assert np.allclose(np.einsum("ij,ij->i", radial, (np.array([path.tangent(x) for x in s]) @ path.R)[:, :2]),
                           0.0, atol=1e-9)  # the tangent is perpendicular to the radius
    else:  # Gerono's figure eight: crosses itself at the start half-way and closes after one period
        period = path._s[-1]
        assert np.allclose(path.point(period / 2), eca.START, atol=1e-6)
        assert np.allclose(path.point(period + 3.0), path.point(3.0))
        x, y, z = local.T  # x = A sin t, y = (A/2) sin 2t = x cos t, z = H sin t
        assert np.allclose(y ** 2, x ** 2 * (1 - (x / path.A) ** 2), atol=1e-6) and np.allclose(z, path.H * x / path.A)


# -- a hand-written controller makes progress ----------------------------------------------------------
@pytest.mark.parametrize("seed", [5, 8])
def test_pd_controller_reaches_the_posture_target(seed):
    env = _env("posture", seed=seed)
    ph, tk = env.physics, env.task
    e0 = np.abs(tk.error(ph))
    assert e0[2] > 1.0  # a real yaw change, and roll and pitch changes of about 0.2-0.3 rad
    for _ in range(400):  # 40 s
        ts = env.step(attitude_pd(ph, tk.target, 2.0))
        assert not ts.last()
    e = np.abs(tk.error(ph))
    assert np.all(e < 0.06) and np.all(e < e0), (e0, e)
    assert tk.terms["precision"] > 0.3
    ph.free()


@pytest.mark.parametrize("seed", [0, 1])
def test_line_of_sight_reaches_the_position_target(seed):
    env = _env("position", seed=seed)
    ph, tk = env.physics, env.task
    ret, ts = 0.0, None
    for _ in range(600):
        ts = env.step(attitude_pd(ph, line_of_sight(ph, tk.target), 2.0))
        ret += ts.reward
        if ts.last():
            break
    assert ts.last() and ts.discount == 0.0 and tk.terms["success"] == 10.0 and ph.time() < 60.0
    assert ret > 100.0
    ph.free()


@pytest.mark.parametrize("kind", eca.Path.KINDS)
def test_carrot_guidance_follows_each_path_kind(kind):
    env = _env("trajectory", seed=3, path_kinds=(kind,))
    ph, tk = env.physics, env.task
    errors = []
    for _ in range(400):  # 40 s, 60 m of path
        _, p, t = tk.reference(ph)
        along = t @ (p - ph.position())  # speed up when behind the reference
        ts = env.step(attitude_pd(ph, line_of_sight(ph, p + 6.0 * t), 1.5 + 0.3 * along))
        errors.append(tk.path_error(ph))
        assert not ts.last()
    assert max(errors) < 4.0 and np.mean(errors[-100:]) < 2.0, (max(errors), np.mean(errors[-100:]))
    assert tk.terms["tracking"] > 0.2
    ph.free()


def test_posture_progress_term_rewards_closing_the_error_and_is_off_by_default():
    """``progress`` = clip(gain (|e|_1 before - after), -1, 1): weight 0 by default (the reward as released); with a
    weight it sums, under PID, to the gain times the error closed (no step is clipped)."""
    import gymnasium
    import numpy as np

    from auv_mujoco.train.envs import gym_id
    from auv_mujoco.train.policy import load_policy

    for weights in ({}, {"progress": 1.0}):
        env = gymnasium.make(gym_id("eca_a9/posture"), task_kwargs=dict(weights=weights, time_limit=20))
        base = env.unwrapped
        pid = load_policy("pid", env, seed=400_000)
        flat, _ = env.reset(seed=400_000)
        pid.reset()
        e0 = float(np.abs(base.env.task.error(base.physics)).sum())
        progress, done = [], False
        while not done:
            flat, _, term, trunc, info = env.step(pid(flat))
            progress.append(info["reward/progress"])
            done = term or trunc
        e1 = float(np.abs(base.env.task.error(base.physics)).sum())
        env.close()
        if not weights:
            assert not any(progress)
        else:
            assert e0 - e1 > 0.5 and max(np.abs(progress)) < 1.0
            assert sum(progress) == pytest.approx(10.0 * (e0 - e1), rel=1e-9)
