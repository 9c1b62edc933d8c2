"""Navigation sensors: depth, altimeter, DVL (bottom lock and water track), IMU, heading; noise; bad input."""

import math

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco.sensors import NavigationReader, NavigationSensors, add_navigation_sensors

YAW = math.radians(30.0)


def quat(yaw, pitch=0.0, roll=0.0):
    """ZYX Euler angles (rad) to a MuJoCo quaternion (w, x, y, z)."""
    cy, sy, cp, sp, cr, sr = (math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2),
                              math.cos(roll / 2), math.sin(roll / 2))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def setup(nav=None, vehicle="eca_a9", pos=None, q=(1, 0, 0, 0), qvel=None):
    spec = auv_mujoco.load_spec(vehicle)
    add_navigation_sensors(spec, nav)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    if pos is not None:
        d.qpos[:3] = pos
    d.qpos[3:7] = q
    if qvel is not None:
        d.qvel[:6] = qvel
    mujoco.mj_forward(m, d)
    return m, d, NavigationReader(m)


def test_named_in_the_mjcf_with_noise_and_range():
    nav = NavigationSensors(depth_noise=0.05, altimeter_range=60.0, dvl_range=40.0, gyro_noise=1e-3)
    spec = add_navigation_sensors(auv_mujoco.load_spec("eca_a9"), nav)
    m = spec.compile()
    for name in ("depth", "altimeter", "dvl", "dvl_range", "gyro", "accelerometer", "orientation"):
        assert m.sensor(f"nav_{name}").id >= 0
    assert m.sensor("nav_depth").noise[0] == 0.05 and m.sensor("nav_gyro").noise[0] == 1e-3
    assert m.sensor("nav_altimeter").cutoff[0] == 60.0 and m.sensor("nav_dvl_range").cutoff[0] == 40.0
    xml = spec.to_xml()
    assert 'name="nav_altimeter"' in xml and 'name="nav_dvl"' in xml and "nav/" not in xml  # PyMJCF-safe names
    r = NavigationReader(m)
    assert r.altimeter_range == 60.0 and r.dvl_range == 40.0 and r.noise["depth"] == 0.05


def test_depth_of_the_pressure_port():
    m, d, r = setup(pos=[4.0, -2.0, -12.3], q=quat(YAW, math.radians(10)))
    R = d.xmat[m.body("hull").id].reshape(3, 3)
    port = d.xpos[m.body("hull").id] + R @ m.site("pressure_port").pos
    assert r.read(d).depth == pytest.approx(-port[2], abs=1e-12)
    assert setup()[2].read(setup()[1]).depth == pytest.approx(50.0 - 0.1, abs=1e-12)  # port 0.1 m above CO


def test_altimeter_over_the_plane_and_out_of_range():
    m, d, r = setup()
    assert r.read(d).altitude == pytest.approx(50.0, abs=1e-9)  # hull at -50 m, seafloor plane at -100 m
    m, d, r = setup(NavigationSensors(altimeter_range=40.0))
    assert math.isnan(r.read(d).altitude)
    m, d, r = setup(vehicle="nps_auv")
    assert r.read(d).altitude == pytest.approx(10.0, abs=1e-9)  # NPS AUV: -30 m over -40 m


def test_dvl_bottom_lock_and_water_track():
    v_world, omega = np.array([1.2, -0.3, 0.1]), np.array([0.02, -0.01, 0.05])
    q = quat(YAW, math.radians(5), math.radians(-3))
    nav = NavigationSensors(dvl_pos=(0.4, 0.0, -0.1))
    m, d, r = setup(nav, q=q, qvel=np.r_[v_world, omega])
    R = d.xmat[m.body("hull").id].reshape(3, 3)
    expected = R.T @ v_world + np.cross(omega, nav.dvl_pos)  # velocity of the DVL point, body frame
    got = r.read(d)
    assert got.bottom_lock and np.allclose(got.dvl_velocity, expected, atol=1e-12)
    # Out of bottom-lock range, the DVL measures against the water; the hydrodynamics write the current.
    m, d, r = setup(NavigationSensors(dvl_pos=(0.4, 0.0, -0.1), dvl_range=30.0), q=q, qvel=np.r_[v_world, omega])
    current = auv_mujoco.hydro.OceanCurrent(mean=(0.3, 0.2, 0.0))
    with auv_mujoco.hydro.attach(m, d, current):
        mujoco.mj_forward(m, d)
        got = r.read(d)
    assert not got.bottom_lock
    np.testing.assert_allclose(got.dvl_velocity, expected - R.T @ np.array([0.3, 0.2, 0.0]), atol=1e-12)


def test_imu_and_heading():
    omega = np.array([0.1, -0.2, 0.3])
    m, d, r = setup(q=quat(YAW, math.radians(8), math.radians(-12)), qvel=np.r_[0.5, 0, 0, omega])
    got = r.read(d)
    np.testing.assert_allclose(got.gyro, omega, atol=1e-12)  # free-joint angular velocity is in the body frame
    R = d.xmat[m.body("hull").id].reshape(3, 3)
    # The imu sits at the body origin, whose world acceleration is the free joint's qacc[:3].
    specific = R.T @ (d.qacc[:3] - m.opt.gravity)
    np.testing.assert_allclose(got.accelerometer, specific, atol=1e-9)
    assert np.linalg.norm(d.qacc[:3]) > 0.1  # moving and turning: not just gravity
    assert got.heading == pytest.approx(YAW, abs=1e-12)
    m, d, r = setup(q=quat(math.radians(-179.0)))
    assert r.read(d).heading == pytest.approx(math.radians(-179.0), abs=1e-12)
    m, d, r = setup()  # level and at rest: gravity's reaction plus the small buoyancy surplus, along body z
    np.testing.assert_allclose(r.read(d).accelerometer, d.qacc[:3] + [0, 0, 9.81], atol=1e-9)
    assert r.read(d).accelerometer[2] == pytest.approx(9.81, abs=0.05)


def test_noise_statistics_reproducible_and_off_by_default():
    sig = dict(depth_noise=0.05, altimeter_noise=0.1, dvl_noise=0.01, gyro_noise=0.002, accelerometer_noise=0.03,
               heading_noise=0.01)
    m, d, r = setup(NavigationSensors(**sig))
    _, _, clean = setup()
    truth = clean.read(d)
    rng = np.random.default_rng(11)
    reads = [r.read(d, rng) for _ in range(4000)]
    n = len(reads)
    for field, key in (("depth", "depth_noise"), ("altitude", "altimeter_noise"), ("heading", "heading_noise")):
        err = np.array([getattr(x, field) for x in reads]) - getattr(truth, field)
        assert abs(err.mean()) < 4 * sig[key] / math.sqrt(n) and err.std() == pytest.approx(sig[key], rel=0.05)
    for field, key in (("dvl_velocity", "dvl_noise"), ("gyro", "gyro_noise"), ("accelerometer", "accelerometer_noise")):
        err = np.array([getattr(x, field) for x in reads]) - getattr(truth, field)
        assert (np.abs(err.mean(axis=0)) < 4 * sig[key] / math.sqrt(n)).all()
        np.testing.assert_allclose(err.std(axis=0), sig[key], rtol=0.05)
    a, b = r.read(d, np.random.default_rng(5)), r.read(d, np.random.default_rng(5))
    assert a.depth == b.depth and np.array_equal(a.gyro, b.gyro) and a.depth != truth.depth
    with pytest.raises(ValueError, match="Generator"):
        r.read(d)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert clean.read(d, rng).depth == clean.read(d).depth and rng.bit_generator.state == state


@pytest.mark.parametrize("kw, match", [
    ({"depth_noise": -0.1}, "depth_noise.*-0.1"), ({"altimeter_range": 0.0}, "altimeter_range.*0"),
    ({"dvl_range": -1}, "dvl_range.*-1"), ({"gyro_noise": math.nan}, "gyro_noise.*nan"),
    ({"dvl_pos": (0, 0)}, "dvl_pos")])
def test_bad_description(kw, match):
    with pytest.raises(ValueError, match=match):
        NavigationSensors(**kw)


def test_unknown_sites_and_missing_sensors():
    with pytest.raises(ValueError, match="'dvl_port'"):
        add_navigation_sensors(auv_mujoco.load_spec("eca_a9"), NavigationSensors(depth_site="dvl_port"))
    with pytest.raises(ValueError, match="'gimbal'"):
        add_navigation_sensors(auv_mujoco.load_spec("eca_a9"), NavigationSensors(imu_site="gimbal"))
    with pytest.raises(ValueError, match="no navigation sensors named 'nav'"):
        NavigationReader(auv_mujoco.load_model("eca_a9"))
    with pytest.raises(ValueError, match="own geom"):  # an altimeter under the fins would see them
        setup(NavigationSensors(altimeter_pos=(-0.70777, 0.07876, -0.2)))


def test_two_sets_by_name_and_the_old_names_refused():
    spec = add_navigation_sensors(auv_mujoco.load_spec("eca_a9"))
    add_navigation_sensors(spec, NavigationSensors(name="backup", altimeter_range=30.0, dvl_pos=(0.3, 0.0, 0.0)))
    with pytest.raises(ValueError, match="already has navigation sensors named 'nav'"):
        add_navigation_sensors(spec)
    with pytest.raises(ValueError, match="without '/'"):
        NavigationSensors(name="auv1/nav")
    m = spec.compile()
    assert NavigationReader(m).altimeter_range == 100.0 and NavigationReader(m, name="backup").altimeter_range == 30.0
    old = mujoco.MjModel.from_xml_string(spec.to_xml().replace('"nav_', '"nav/'))  # a scene saved before the rename
    assert old.sensor("nav/depth").id >= 0
    with pytest.raises(auv_mujoco.hydro.ParameterError, match=r"'nav/depth' -> 'nav_depth'.*PyMJCF"):
        NavigationReader(old)
    assert NavigationReader(old, name="backup").altimeter_range == 30.0  # the other set kept its new names
