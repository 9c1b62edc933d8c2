"""Obstacle course (paper 002, ECA A9): layout, sonar on re-laid spheres, observation, reward, terminations,
current, and a hand-written pilot that reaches the target."""

import math
import time

import numpy as np
import pytest
from dm_env import StepType

from auv_mujoco.hydro import OceanCurrent
from auv_mujoco.tasks.obstacle_course import task as oc
from auv_mujoco.tasks.scenes import place_vehicle

START = np.array(oc.START)
TERMS = ["obstacle", "speed", "distance", "target", "collision"]
FAR = np.array([0.0, 0.0, 5e3])  # parks unused spheres far above the scene


def _env(factory=oc.paper, seed=0, **kwargs):
    env = factory(random=seed, **kwargs)
    env.reset()
    return env


def _only_sphere(physics, centre, radius):
    """One sphere at ``centre``; the others parked out of sonar range, apart from each other."""
    n = len(physics.obstacle_ids)
    centres = FAR + 30.0 * np.arange(n)[:, None] * np.array([1.0, 0.0, 0.0])
    radii = np.ones(n)
    centres[0], radii[0] = centre, radius
    physics.set_obstacles(centres, radii)


def _ray_sphere(o, d, c, r):
    """Distance along the unit ray (o, d) to the sphere (c, r), inf on a miss (origins are outside)."""
    b = d @ (c - o)
    disc = b * b - (c - o) @ (c - o) + r * r
    return b - math.sqrt(disc) if disc >= 0 and b > 0 else math.inf


# -- layout ---------------------------------------------------------------------------------------------------
def _check_layout(centres, radii, start, target, gap=3.0, start_clearance=20.0, keepout=10.0):
    d = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    surface = d - radii[:, None] - radii[None]
    np.fill_diagonal(surface, np.inf)
    assert surface.min() >= gap
    assert np.all(np.linalg.norm(centres - start, axis=1) - radii >= start_clearance)
    assert np.all(np.linalg.norm(centres - target, axis=1) - radii >= keepout)
    assert np.all(centres[:, 2] + radii < 0.0)


def test_layout_has_no_overlaps_and_is_seeded():
    target = START + [300.0, 200.0, 30.0]
    layouts = [oc.layout_obstacles(np.random.RandomState(s), 30, START, target) for s in (4, 4, 5)]
    for c, r in layouts:
        _check_layout(c, r, START, target)
        assert np.all((r >= 2.0) & (r <= 8.0))
        # between start and target: projection on the segment inside it, within the 15 m spread of the line
        axis = (target - START) / np.linalg.norm(target - START)
        along = (c - START) @ axis
        assert np.all((along > 0) & (along < np.linalg.norm(target - START)))
        assert np.all(np.linalg.norm(c - START - along[:, None] * axis, axis=1) <= 15.0 + 1e-9)
    assert np.array_equal(layouts[0][0], layouts[1][0]) and np.array_equal(layouts[0][1], layouts[1][1])
    assert not np.allclose(layouts[0][0], layouts[2][0])


def test_environment_lays_a_new_valid_course_each_episode_and_the_seed_fixes_it():
    env = _env(oc.dense, seed=7)
    first = env.physics.obstacles()
    _check_layout(*first, START, env.physics.target())
    assert np.linalg.norm(env.physics.target() - START) == pytest.approx(400.0)
    env.reset()
    second = env.physics.obstacles()
    _check_layout(*second, START, env.physics.target())
    assert not np.allclose(first[0], second[0])
    again = _env(oc.dense, seed=7)
    assert np.array_equal(again.physics.obstacles()[0], first[0])
    for e in (env, again):
        e.physics.free()


def test_impossible_layout_raises_a_clear_error_after_bounded_attempts():
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"could not place obstacle \d+ of 1000 in 1000 attempts"):
        oc.layout_obstacles(np.random.RandomState(0), 1000, START, START + [400.0, 0, 0], radius=(40.0, 60.0))
    assert time.perf_counter() - t0 < 5.0
    env = oc.paper(random=0, n_obstacles=12, radius=(30.0, 40.0))
    with pytest.raises(ValueError, match="fewer or smaller obstacles"):
        env.reset()
    env.physics.free()


# -- sonar and observation --------------------------------------------------------------------------------------
def test_sonar_sees_moved_and_resized_spheres_after_a_reset():
    env = _env()
    ph, task = env.physics, env.task
    place_vehicle(ph, START, speed=1.5)
    _only_sphere(ph, START + [25.0, 0.0, 0.0], 6.0)  # larger than the compiled 1 m placeholder
    ph.forward()
    task.after_step(ph)
    R = ph.sonar.ranges(ph.data.ptr)
    bow = ph.data.site_xpos[ph.sonar.site_ids[7 * 15 + 7]][0] - START[0]
    assert R[7, 7] == pytest.approx(25.0 - 6.0 - bow, abs=1e-4)
    origins, dirs = ph.sonar.rays(ph.data.ptr)
    expect = np.array([_ray_sphere(o, d, START + [25.0, 0, 0], 6.0) for o, d in zip(origins, dirs)]).reshape(15, 15)
    expect = np.minimum(expect, 40.0)
    assert (expect < 40.0).sum() >= 9  # off-axis beams too: they need the updated bounding radius
    assert np.allclose(R, expect, atol=1e-4)
    # the env's own layout: every beam against every sphere, the vehicle just in front of one of them
    env.reset()
    c, r = ph.obstacles()
    for k in np.argsort(-r):  # the largest sphere with free water 12 m in front of it, toward the start
        pos = c[k] - (r[k] + 12.0) * (c[k] - START) / np.linalg.norm(c[k] - START)
        if np.all(np.linalg.norm(c - pos, axis=1) > r + 2.0):
            break
    place_vehicle(ph, pos, yaw=math.atan2(*(c[k] - pos)[1::-1]), speed=1.5)
    origins, dirs = ph.sonar.rays(ph.data.ptr)
    expect = np.array([min([_ray_sphere(o, d, ci, ri) for ci, ri in zip(c, r)] + [40.0])
                       for o, d in zip(origins, dirs)]).reshape(15, 15)
    assert (expect < 40.0).sum() > 15
    assert np.allclose(ph.sonar.ranges(ph.data.ptr), expect, atol=1e-4)
    ph.free()


def test_observation_is_tables_iii_72_values_with_correct_angle_errors():
    env = _env()
    ph, task = env.physics, env.task
    obs = env.reset().observation
    assert list(obs) == ["velocity", "angular_velocity", "angle_errors", "sonar"]
    assert sum(v.size for v in obs.values()) == 72 and obs["sonar"].shape == (8, 8)
    assert obs["velocity"] == pytest.approx([1.5, 0.0, 0.0], abs=1e-9)  # cruise through the water
    place_vehicle(ph, START, pitch=0.1, yaw=0.3, speed=1.5)
    ph.set_target(START + [100.0, 100.0, 20.0], 5.0)
    _only_sphere(ph, START + [20.0, 3.0, 0.0], 5.0)
    ph.forward()
    task.after_step(ph)
    obs = task.get_observation(ph)
    assert obs["angle_errors"][0] == pytest.approx(math.pi / 4 - 0.3, abs=1e-9)
    assert obs["angle_errors"][1] == pytest.approx(math.atan2(20.0, 100.0 * math.sqrt(2)) - 0.1, abs=1e-9)
    img = obs["sonar"]
    assert img.min() >= 0.0 and img.max() <= 1.0 and 0.0 < img.max()
    full = 1.0 - ph.sonar.ranges(ph.data.ptr) / 40.0
    assert img[3, 3] == pytest.approx(full[6:8, 6:8].max()) and img[7, 7] == pytest.approx(full[14, 14])
    assert obs["velocity"] == pytest.approx(ph.relative_velocity()[:3])
    ph.free()


# -- actions ----------------------------------------------------------------------------------------------------
def test_actions_thrust_rudder_and_elevator_signs_and_limits():
    env = _env()
    spec = env.action_spec()
    assert spec.shape == (3,) and spec.maximum == pytest.approx([32.0, math.radians(30), math.radians(30)])
    assert spec.minimum == pytest.approx([0.0, -math.radians(30), -math.radians(30)])
    assert env.task.map_action(np.array([32.0, 0.0, 0.0]), env.physics)[4] == pytest.approx(808.1, abs=0.1)
    fins = env.task.map_action(np.array([18.0, math.radians(30), math.radians(30)]), env.physics)[:4]
    assert np.max(np.abs(fins)) == pytest.approx(math.radians(30))  # each fin clipped, not only the commands
    for action, check in (([18.0, 0.1, 0.0], lambda y0, p0: env.physics.euler()[2] > y0 + 0.2),  # bow to port
                          ([18.0, 0.0, 0.05], lambda y0, p0: env.physics.euler()[1] > p0 + 0.05)):  # bow up
        env.reset()
        _, p0, y0 = env.physics.euler()
        for _ in range(20):
            env.step(np.array(action))
        assert check(y0, p0), env.physics.euler()
    env.physics.free()


# -- reward -----------------------------------------------------------------------------------------------------
def test_reward_is_the_sum_of_terms_within_bounds():
    env = _env()
    lo, hi = env.task.reward_bounds(env.physics)
    weights = sum((1 - abs(a) / 70) * (1 - abs(e) / 70) + 0.05 for a in range(-70, 71, 10) for e in range(-70, 71, 10))
    assert lo == pytest.approx(-0.5 * weights - 0.08 - 1.0 - 100.0) and hi == pytest.approx(101.0)
    rng = np.random.default_rng(0)
    spec = env.action_spec()
    for _ in range(30):
        ts = env.step(rng.uniform(spec.minimum, spec.maximum))
        assert ts.reward == pytest.approx(sum(env.task.terms.values())) and lo <= ts.reward <= hi
        info = env.task.info(env.physics)
        assert [k for k in info if k.startswith("reward/")] == [f"reward/{k}" for k in TERMS]
        assert ts.reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward/")))
        assert info["target_distance"] == pytest.approx(np.linalg.norm(env.physics.target() - env.physics.position()))
        assert info["clearance"] == pytest.approx(env.physics.clearance()) and not info["diverged"]
    env.physics.free()


def test_distance_reward_is_positive_toward_the_target_and_clipped():
    env = _env()
    ph, task = env.physics, env.task
    to_target = (ph.target() - START) / 400.0
    for shift, expect in ((0.1, 0.1 / 0.15), (-0.1, -0.1 / 0.15), (0.3, 1.0), (-0.3, -1.0)):
        place_vehicle(ph, START, speed=1.5)
        task.after_step(ph)
        place_vehicle(ph, START + shift * to_target, speed=1.5)
        task.after_step(ph)
        assert task.reward_terms(ph)["distance"] == pytest.approx(expect, rel=1e-6)
    ph.free()


def test_obstacle_penalty_matches_a_hand_computation_and_speed_penalty():
    env = _env()
    ph, task = env.physics, env.task
    place_vehicle(ph, START, speed=1.5)
    _only_sphere(ph, START + [15.0, -4.0, 2.0], 7.0)
    ph.forward()
    task.after_step(ph)
    R = ph.sonar.ranges(ph.data.ptr)
    assert (R < 40.0).sum() > 10
    angles = [70 - 10 * k for k in range(15)]  # column: azimuth, row: elevation (deg)
    hand = sum(((1 - abs(angles[j]) / 70) * (1 - abs(angles[i]) / 70) + 0.05) * (1 - R[i, j] / 40)
               for i in range(15) for j in range(15)) * -0.5
    assert task.reward_terms(ph)["obstacle"] == pytest.approx(hand)
    env.reset()  # cruise through the water: no speed penalty
    assert task.reward_terms(ph)["speed"] == pytest.approx(0.0, abs=1e-9)
    ph.hydro.current = OceanCurrent()  # still water: the speed over ground is the speed through the water
    place_vehicle(ph, START, speed=2.5)
    task.after_step(ph)
    assert task.reward_terms(ph)["speed"] == pytest.approx(-0.08 * 1.0 / 2.0)
    ph.free()


# -- terminations -----------------------------------------------------------------------------------------------
def _state(env, pos, yaw=0.0):
    place_vehicle(env.physics, pos, yaw=yaw, speed=1.5)
    env.task.after_step(env.physics)
    return env.task.termination(env.physics), env.task.reward_terms(env.physics)


def test_each_termination_from_a_constructed_state():
    env = _env()
    ph, task = env.physics, env.task
    assert _state(env, START)[0] is None
    done, terms = _state(env, ph.target() + [3.0, 0.0, 0.0])
    assert done == 0.0 and terms["target"] == 100.0 and terms["collision"] == 0.0
    _only_sphere(ph, START + [30.0, 0.0, 0.0], 5.0)
    for lateral, hit in ((5.0 + 0.11, True), (5.0 + 0.12, False)):  # alongside: capsule radius 0.115 m
        done, terms = _state(env, START + [30.0, lateral, 0.0])
        assert (done == 0.0, terms["collision"] == -100.0) == (hit, hit), lateral
    for gap, hit in ((-0.01, True), (0.01, False)):  # nose-on: capsule tip 0.99 m ahead of CO
        done, terms = _state(env, START + [30.0 - 5.0 - 0.99 - gap, 0.0, 0.0])
        assert (done == 0.0) == hit and (terms["collision"] == -100.0) == hit, gap
    away = (START - ph.target()) / 400.0
    assert _state(env, START + 99.0 * away)[0] is None
    assert _state(env, START + 101.0 * away)[0] == 0.0  # beyond target distance + 100 m
    _state(env, START)
    task.episode_return = -499.0
    assert task.termination(ph) is None
    task.episode_return = -500.5
    assert task.termination(ph) == 0.0
    ph.free()


def test_return_below_min_reward_ends_the_episode_next_to_a_sphere():
    env = _env()
    ph, task = env.physics, env.task
    _only_sphere(ph, START + [17.0, 0.0, 0.0], 12.0)  # its surface 4 m ahead of the bow
    place_vehicle(ph, START, speed=0.0, act={"thruster": 0.0})
    task.after_step(ph)
    ts, n = None, 0
    while ts is None or not ts.last():
        ts = env.step(np.array([0.0, 0.0, 0.0]))
        n += 1
        assert task.terms["obstacle"] < -15.0
    assert ts.discount == 0.0 and task.episode_return < -500.0 and task.terms["collision"] == 0.0
    assert n < 40 and ph.clearance() > 2.0 and ph.target_distance() < 400.1
    ph.free()


def test_time_limit_truncates():
    env = oc.paper(random=0, time_limit=1.0)
    ts, n = env.reset(), 0
    while not ts.last():
        ts = env.step(np.array([18.0, 0.0, 0.0]))
        n += 1
    assert n == 10 and ts.step_type == StepType.LAST and ts.discount == 1.0
    env.physics.free()


# -- ocean current ----------------------------------------------------------------------------------------------
def _current_trace(seed, steps=50):
    env = _env(oc.current, seed=seed)
    trace = [env.physics.hydro.current.velocity]
    for _ in range(steps):
        env.step(np.array([18.0, 0.0, 0.0]))
        trace.append(env.physics.hydro.current.velocity)
    env.physics.free()
    return np.array(trace)


def test_current_variant_is_strong_seeded_and_gauss_markov():
    a, b, c = _current_trace(3), _current_trace(3), _current_trace(4)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    assert np.all(np.linalg.norm(a[:, :2], axis=1) > 0.05) and np.all(a[:, 2] == 0.0)
    steps = np.linalg.norm(np.diff(a, axis=0), axis=1)
    assert np.all(steps > 0) and np.linalg.norm(a[-1] - a[0]) > 0.01  # changes within 5 s, continuously
    speeds = {}
    for factory in (oc.paper, oc.current):
        env = factory(random=0)
        speeds[factory] = []
        for _ in range(30):
            env.reset()
            speeds[factory].append(np.linalg.norm(env.physics.hydro.current.mean))
        env.physics.free()
    assert 0.1 < np.mean(speeds[oc.paper]) < 0.3 and 0.4 < np.mean(speeds[oc.current]) < 0.6


def test_same_seed_gives_the_same_episode_after_a_long_one():
    """The current of an episode must not depend on how long the previous one ran (gym's reset(seed=...))."""
    env = oc.current(random=0)

    def episode(seed):
        env.task._random = np.random.RandomState(seed)
        env.reset()
        trace = [env.physics.hydro.current.velocity]
        for _ in range(5):
            trace.append(env.step(np.array([18.0, 0.1, 0.0])).observation["velocity"])
        return np.concatenate([np.ravel(v) for v in trace])

    first = episode(11)
    for _ in range(30):
        env.step(np.array([18.0, 0.1, 0.0]))
    assert np.array_equal(episode(11), first)
    env.physics.free()


# -- a hand-written pilot ---------------------------------------------------------------------------------------
def pilot(obs, avoid=True):
    """Line of sight to the target in heading and depth; turns away from the busier sonar half when something is
    within 24 m (R' > 0.4) in the central 6 x 6 pooled cells."""
    e_h, e_v = obs["angle_errors"]
    _, q, r = obs["angular_velocity"]
    img = obs["sonar"]  # row 0 top, column 0 port
    rudder = 0.5 * e_h - 0.5 * r
    elevator = 0.3 * e_v + 0.5 * q  # FLU q > 0 pitches the bow down
    if avoid and img[1:7, 1:7].max() > 0.4:
        rudder = -0.3 if img[:, :4].sum() > img[:, 4:].sum() else 0.3
    return np.array([18.0, np.clip(rudder, -0.3, 0.3), np.clip(elevator, -0.1, 0.1)])


def _fly(env, avoid=True):
    ts, closest = env.reset(), math.inf
    while not ts.last():
        ts = env.step(pilot(ts.observation, avoid))
        closest = min(closest, env.physics.clearance())
    return ts, dict(env.task.terms), closest


def test_pilot_avoids_spheres_on_the_line_and_reaches_a_short_target():
    """100 m course with three 4-6 m spheres centred within 1 m of the line: plain line of sight runs into them."""
    env = oc.paper(random=1, time_limit=150.0, n_obstacles=3, target_distance=100.0, radius=(4.0, 6.0), spread=1.0)
    ts, terms, closest = _fly(env)
    assert terms["target"] == 100.0 and ts.discount == 0.0 and closest > 1.0
    assert env.physics.time() < 150.0
    ts, terms, closest = _fly(env, avoid=False)
    assert terms["target"] == 0.0 and ts.discount == 0.0 and closest < 3.0
    env.physics.free()


@pytest.mark.parametrize("factory", [oc.paper, pytest.param(oc.dense, marks=pytest.mark.slow),
                                     pytest.param(oc.current, marks=pytest.mark.slow)])
def test_pilot_reaches_the_400_m_target(factory):
    """The paper's course: about 2700 control steps, 6 s on one core (the variants run with the slow marker)."""
    env = factory(random=2)
    ts, terms, closest = _fly(env)
    assert terms["target"] == 100.0 and terms["collision"] == 0.0 and closest > 0.0
    env.physics.free()
