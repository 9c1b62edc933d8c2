"""Multibeam sonar (paper 002 II.B): geometry against analytic ray casts, processing, noise, schedule, bad input."""

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

import auv_mujoco
from auv_mujoco.sensors import (
    Multibeam,
    MultibeamReader,
    NavigationReader,
    SensorSchedule,
    add_multibeam,
    add_navigation_sensors,
    beam_influence,
    compute_sensors,
    disable_sensors,
    echo,
    max_pool,
    normalise,
    pooled_size,
)
from auv_mujoco.sensors.sonar_scenes import add_heightfield, add_spheres, heightfield_grid

Q_TILTED = np.array([0.9, 0.1, -0.2, 0.35]) / np.linalg.norm([0.9, 0.1, -0.2, 0.35])


def open_water(vehicle="eca_a9", sonar=None, nav=False):
    """Vehicle scene with the sonar and without its seafloor plane."""
    spec = auv_mujoco.load_spec(vehicle)
    spec.delete(spec.geom("seafloor"))
    add_multibeam(spec, sonar)
    if nav:
        add_navigation_sensors(spec)
    return spec


def posed(spec, pos=None, quat=(1, 0, 0, 0)):
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    if pos is not None:
        d.qpos[:3] = pos
    d.qpos[3:7] = quat
    mujoco.mj_forward(m, d)
    return m, d


def analytic_rays(m, d, sonar):
    """World origins and directions from the sonar description and the hull pose (not from the beam sites)."""
    hull = m.body("hull").id
    R = d.xmat[hull].reshape(3, 3)
    origin = d.xpos[hull] + R @ m.site(sonar.mount_name).pos
    return origin, sonar.directions().reshape(-1, 3) @ R.T


def ray_sphere(o, d, c, r):
    """Nearest t >= 0 where o + t d meets the sphere, or inf."""
    oc = o - c
    b = d @ oc
    disc = b * b - (oc @ oc - r * r)
    if disc < 0:
        return math.inf
    for t in (-b - math.sqrt(disc), -b + math.sqrt(disc)):
        if t >= 0:
            return t
    return math.inf


# -- description and model -----------------------------------------------------------------------------------
def test_default_is_paper_002():
    s = Multibeam()
    assert s.shape == (15, 15) and s.max_range == 40.0
    np.testing.assert_allclose(s.azimuths, np.arange(70, -71, -10))
    np.testing.assert_allclose(s.elevations, np.arange(70, -71, -10))
    d = s.directions()
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    np.testing.assert_allclose(d[7, 7], [1, 0, 0], atol=1e-15)
    c = math.cos(math.radians(70))
    np.testing.assert_allclose(d[0, 0], [c * c, c * math.sin(math.radians(70)), math.sin(math.radians(70))])
    assert d[7, 0, 1] > 0 and d[7, 14, 1] < 0 and d[0, 7, 2] > 0  # column 0 = port, row 0 = up


def _names(m):
    objs = [(mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor), (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
            (mujoco.mjtObj.mjOBJ_NUMERIC, m.nnumeric), (mujoco.mjtObj.mjOBJ_TEXT, m.ntext)]
    return [mujoco.mj_id2name(m, t, i) for t, n in objs for i in range(n)]


def test_adds_nothing_unless_asked():
    add_navigation_sensors(add_multibeam(auv_mujoco.load_spec("eca_a9")))  # nothing global is left behind
    for vehicle in ("eca_a9", "nps_auv"):
        m = auv_mujoco.load_model(vehicle)
        assert not [n for n in _names(m) if n and n.startswith(("sonar_", "nav_"))]
        assert not [s for s in range(m.nsensor) if m.sensor_type[s] == mujoco.mjtSensor.mjSENS_RANGEFINDER]


def test_named_sites_and_rangefinders_in_the_mjcf():
    spec = auv_mujoco.load_spec("eca_a9")
    n0 = spec.compile().nsensor
    add_multibeam(spec)
    m = spec.compile()
    assert m.nsensor - n0 == 225
    s = m.sensor("sonar_beam_07_07")
    assert s.type[0] == mujoco.mjtSensor.mjSENS_RANGEFINDER and s.cutoff[0] == 40.0
    assert m.site_bodyid[m.site("sonar_beam_03_11").id] == m.body("hull").id
    np.testing.assert_allclose(m.site("sonar_mount").pos, [0.99, 0, 0], atol=1e-6)  # the ECA A9 nose
    xml = spec.to_xml()
    assert '<rangefinder name="sonar_beam_14_14" site="sonar_beam_14_14" cutoff="40"' in xml or \
           ('name="sonar_beam_14_14"' in xml and 'cutoff="40"' in xml)
    assert "sonar/" not in xml  # PyMJCF reserves '/' for attachment prefixes (issue #17)
    # A vehicle written to MJCF and read back keeps its sonar.
    toy = mujoco.MjSpec()
    toy.worldbody.add_body(name="hull").add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.3, 0, 0])
    sonar = Multibeam(5, 3, 60, 30, 12.5, range_noise=0.01, dropout=0.02)
    add_multibeam(toy, sonar)
    again = mujoco.MjModel.from_xml_string(toy.to_xml())
    assert Multibeam.from_model(again) == Multibeam(5, 3, 60, 30, 12.5, site="sonar_mount", range_noise=0.01,
                                                    dropout=0.02)
    MultibeamReader(again)


def test_second_sonar_needs_its_own_name():
    spec = auv_mujoco.load_spec("eca_a9")
    add_multibeam(spec)
    with pytest.raises(ValueError, match="'sonar'"):
        add_multibeam(spec)
    add_multibeam(spec, Multibeam(3, 3, name="aft"))
    assert MultibeamReader(spec.compile(), name="aft").shape == (3, 3)
    with pytest.raises(ValueError, match="without '/'"):
        Multibeam(name="auv1/sonar")


def obstacle_course_spec():
    """The obstacle-course scene as ``tasks/obstacle_course/scene.make_physics`` builds it (no plane seafloor, bow
    sonar, spheres, target site, engine plugin where numba runs), plus the navigation sensors and a second sonar."""
    spec = open_water(nav=True)
    add_multibeam(spec, Multibeam(3, 3, name="aft"))
    add_spheres(spec, [[12, 1, -50], [20, -4, -47], [30, 6, -55]], [3.0, 4.0, 5.0])
    spec.worldbody.add_site(name="target", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.0, 0, 0])
    auv_mujoco.hydro.add_plugin(spec)
    return spec


def _readings(m):
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    return MultibeamReader(m).ranges(d), MultibeamReader(m, name="aft").ranges(d), NavigationReader(m).read(d)


def test_saved_scene_with_sensors_loads_in_pymjcf(tmp_path):
    from dm_control import mjcf

    spec = obstacle_course_spec()
    (tmp_path / "scene.xml").write_text(spec.to_xml())  # load_spec made the mesh paths absolute
    root = mjcf.from_path(str(tmp_path / "scene.xml"))  # refuses any identifier with '/'
    m = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    m0 = spec.compile()
    assert _names(m) == _names(m0) and mjcf.Physics.from_mjcf_model(root).model.nsensor == m0.nsensor
    added = [n for n in _names(m) if n and n.startswith(("sonar_beam_", "aft_beam_", "nav_"))]
    assert len(added) == 2 * (225 + 9) + 7 + 3  # a site and a rangefinder per beam; 7 navigation sensors, 3 sites
    (sonar, aft, nav), (sonar0, aft0, nav0) = _readings(m), _readings(m0)
    assert 5 < (sonar < 40.0).sum() < 225  # echoes and misses: the comparison has teeth
    # MJCF keeps 6 significant digits of each beam quaternion: the ranges moved by 1.8e-5 m at most (measured).
    np.testing.assert_allclose(sonar, sonar0, atol=1e-4)
    np.testing.assert_allclose(aft, aft0, atol=1e-4)
    assert nav.depth == pytest.approx(nav0.depth, abs=1e-9) and math.isnan(nav.altitude) == math.isnan(nav0.altitude)


def old_named(xml: str, name: str) -> str:
    """``xml`` as saved before the rename: every ``<name>_...`` element called ``<name>/...``."""
    assert f'"{name}_' in xml
    return xml.replace(f'"{name}_', f'"{name}/')


def test_scene_saved_with_the_old_names_is_refused_naming_the_rename(tmp_path):
    from dm_control import mjcf

    spec = open_water(nav=True)
    old = old_named(old_named(spec.to_xml(), "sonar"), "nav")
    m = mujoco.MjModel.from_xml_string(old)
    assert m.sensor("sonar/beam_07_07").id >= 0 and m.sensor("nav/dvl").id >= 0
    for read in (Multibeam.from_model, MultibeamReader):
        with pytest.raises(auv_mujoco.hydro.ParameterError, match=r"'sonar/beams' -> 'sonar_beams'.*PyMJCF"):
            read(m)
    with pytest.raises(auv_mujoco.hydro.ParameterError, match=r"'nav/depth' -> 'nav_depth'.*PyMJCF"):
        NavigationReader(m)
    (tmp_path / "old.xml").write_text(old)
    with pytest.raises(ValueError, match="cannot contain a '/'"):  # what the rename is for
        mjcf.from_path(str(tmp_path / "old.xml"))


# -- geometry ------------------------------------------------------------------------------------------------
def test_spheres_match_analytic_ray_sphere_intersection():
    rng = np.random.default_rng(3)
    spec = open_water()
    sonar = Multibeam()
    start = np.array([0.0, 0.0, -50.0])
    centres = start + rng.uniform([-10, -35, -35], [45, 35, 35], (60, 3))
    radii = rng.uniform(1.0, 6.0, 60)
    keep = np.linalg.norm(centres - start, axis=1) > radii + 2.0  # not around the vehicle
    centres, radii = centres[keep], radii[keep]
    add_spheres(spec, centres, radii)
    m, d = posed(spec, start, Q_TILTED)
    reader = MultibeamReader(m)
    origin, dirs = analytic_rays(m, d, sonar)
    expected = np.array([min([ray_sphere(origin, u, c, r) for c, r in zip(centres, radii)] + [math.inf])
                         for u in dirs])
    expected = np.minimum(expected, sonar.max_range).reshape(sonar.shape)
    got = reader.ranges(d)
    assert np.abs(got - expected).max() < 1e-6
    assert 40 < (expected < sonar.max_range).sum() < 200  # many hits, many misses: the comparison has teeth
    o, u = reader.rays(d)
    np.testing.assert_allclose(o, np.broadcast_to(origin, o.shape), atol=1e-12)
    np.testing.assert_allclose(u, dirs, atol=1e-12)


def test_hit_beyond_range_and_no_hit_read_max_range():
    spec = open_water()
    # One sphere 30 m dead ahead of the nose, one whose near side is 44 m away along beam (row 6, col 7) (+10 deg).
    up = np.array([math.cos(math.radians(10)), 0.0, math.sin(math.radians(10))])
    add_spheres(spec, [[0.99 + 32.0, 0, -50], np.array([0.99, 0, -50]) + 46.0 * up], [2.0, 2.0])
    m, d = posed(spec)
    reader = MultibeamReader(m)
    r = reader.ranges(d)
    assert abs(r[7, 7] - 30.0) < 1e-6
    assert r[6, 7] == 40.0                                    # a hit beyond range reads the range
    assert (np.delete(r.ravel(), 7 * 15 + 7) == 40.0).all()
    raw = d.sensordata[reader.sensor_adr].reshape(15, 15)
    assert raw[6, 7] == 40.0 and (raw == -1).sum() == 223     # MuJoCo: cutoff clamps the hit; misses read -1


def test_own_geoms_never_hit_at_any_fin_angle():
    for vehicle in ("eca_a9", "nps_auv"):
        spec = open_water(vehicle, nav=True)
        m, d = posed(spec)
        reader = MultibeamReader(m)
        nav = NavigationReader(m)
        for angle in (-1.3963, 0.0, 1.3963):
            for j in range(m.njnt):
                if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                    d.qpos[m.jnt_qposadr[j]] = angle * (1 if j % 2 else -1)
            mujoco.mj_forward(m, d)
            assert (reader.ranges(d) == reader.max_range).all(), vehicle
            assert math.isnan(nav.read(d).altitude)


def test_mount_whose_rays_cross_the_fins_is_refused():
    spec = open_water(sonar=Multibeam(site="thruster"))
    m, d = posed(spec)
    raw = d.sensordata[[m.sensor(f"sonar_beam_{r:02d}_{c:02d}").adr[0] for r in range(15) for c in range(15)]]
    assert ((raw > 0) & (raw < 1.0)).any()  # the stern mount really sees its own fins
    with pytest.raises(ValueError, match="own geom 'fin"):
        MultibeamReader(m)


def _surface(x, y):
    """Sinusoidal seafloor (m, world z) and its gradient."""
    kx, ky, a = 2 * np.pi / 30, 2 * np.pi / 40, 3.0
    px, py = kx * x + 0.3, ky * y + 0.7  # phases: no mirror symmetry, so a flipped grid shows
    z = -60.0 + a * np.sin(px) * np.cos(py)
    return z, np.array([a * kx * np.cos(px) * np.cos(py), -a * ky * np.sin(px) * np.sin(py)])


def _flat(x, y):
    return np.full(np.shape(x), -61.5), np.zeros((2,) + np.shape(x))


def _first_crossing(surface, origin, u, length):
    """Distance along the ray ``origin + t u`` (t <= length) to its first crossing of ``surface``, or None."""
    def gap(t):
        p = origin + t * u
        return p[2] - surface(p[0], p[1])[0]
    ts = np.linspace(0.0, length, 801)
    p = origin + ts[:, None] * u
    below = np.flatnonzero(p[:, 2] - surface(p[:, 0], p[:, 1])[0] < 0)
    return brentq(gap, ts[below[0] - 1], ts[below[0]], xtol=1e-12) if below.size else None


@pytest.mark.parametrize("kind", ["flat", "sinusoidal"])
def test_heightfield_seafloor_altimeter_and_downward_beams(kind):
    spec = auv_mujoco.load_spec("eca_a9")
    spec.delete(spec.geom("seafloor"))
    add_multibeam(spec)
    add_navigation_sensors(spec)
    half, step = (50.0, 50.0), 0.25
    shape = (int(2 * half[1] / step) + 1, int(2 * half[0] / step) + 1)
    X, Y = np.meshgrid(*heightfield_grid(half, shape))
    if kind == "flat":
        surface, tol_z = _flat, 1e-9
    else:
        # Linear interpolation over a triangle of legs dx, dy errs by at most |Hessian| (dx^2 + dy^2) / 2.
        a, kx, ky = 3.0, 2 * np.pi / 30, 2 * np.pi / 40
        surface, tol_z = _surface, a * (kx ** 2 + ky ** 2) * (2 * step ** 2) / 2
        assert tol_z < 0.05  # far below the 3 m relief: a mirrored or shifted grid fails
    add_heightfield(spec, surface(X, Y)[0], half)
    m, d = posed(spec, [3.13, -2.71, -50.0], Q_TILTED)
    sonar, ranges = Multibeam(), MultibeamReader(m).ranges(d)
    origin, dirs = analytic_rays(m, d, sonar)
    checked = 0
    for u, r in zip(dirs, ranges.ravel()):
        t = _first_crossing(surface, origin, u, sonar.max_range)
        if t is None:
            assert r == sonar.max_range
            continue
        slope = abs(u[2] - surface(*(origin[:2] + t * u[:2]))[1] @ u[:2])  # vertical gap closed per metre of ray
        if slope < 0.3 or t > sonar.max_range - 1.0:
            continue  # grazing or at the range limit: a tiny height error moves the hit a long way
        assert abs(r - t) <= tol_z / slope + 1e-9, (r, t)
        checked += 1
    assert checked >= 40
    site = m.site("nav_altimeter").id
    down = d.site_xmat[site].reshape(3, 3)[:, 2]
    expected = _first_crossing(surface, d.site_xpos[site], down, 40.0)
    assert abs(NavigationReader(m).read(d).altitude - expected) <= tol_z / abs(down[2]) + 1e-9


# -- beam cone (issue #18) -------------------------------------------------------------------------------------
def _gap_sphere_scene(sonar, distance):
    """A 2 m radius sphere (the smallest of paper 002's course) midway between beams (7, 7) and (7, 8), i.e. at
    -5 deg azimuth, ``distance`` m ahead of the nose, 5 deg from both beam axes."""
    spec = open_water(sonar=sonar)
    az = math.radians(-5.0)
    nose = np.array([0.99, 0.0, -50.0])
    add_spheres(spec, [nose + distance * np.array([math.cos(az), math.sin(az), 0.0])], [2.0])
    m, d = posed(spec)
    return MultibeamReader(m), d


@pytest.mark.parametrize("distance", [35.0, 37.5])
def test_sphere_between_two_beams_is_missed_by_single_rays_and_seen_by_the_cone(distance):
    # 5 deg off both axes is 3.1-3.3 m from either ray at 35-37.5 m: a 2 m sphere lies between them.
    single, d1 = _gap_sphere_scene(Multibeam(), distance)
    assert (single.ranges(d1) == 40.0).all()
    cone, d7 = _gap_sphere_scene(Multibeam(cone_rays=7), distance)
    r = cone.ranges(d7)
    seen = np.argwhere(r < 40.0)
    assert {tuple(x) for x in seen} == {(7, 7), (7, 8)}  # the two beams whose cones overlap the sphere
    assert (r[7, 7:9] > distance - 2.0).all() and (r[7, 7:9] < distance).all()  # its near side, not its centre


def test_cone_rays_lie_on_the_ring_and_read_the_nearest_echo():
    rng = np.random.default_rng(5)
    sonar = Multibeam(cone_rays=7, beam_opening=10.0)
    spec = open_water(sonar=sonar)
    start = np.array([0.0, 0.0, -50.0])
    centres = start + rng.uniform([5, -30, -30], [40, 30, 30], (40, 3))
    radii = rng.uniform(1.0, 3.0, 40)
    add_spheres(spec, centres, radii)
    m, d = posed(spec, start, Q_TILTED)
    reader = MultibeamReader(m)
    assert reader.ray_adr.shape == (225, 7) and (m.sensor_type == mujoco.mjtSensor.mjSENS_RANGEFINDER).sum() == 1575
    _, axes = analytic_rays(m, d, sonar)
    ids = np.array([[m.site(sonar.beam_name(r, c, k)).id for k in range(7)] for r in range(15) for c in range(15)])
    origins, dirs = d.site_xpos[ids], d.site_xmat[ids].reshape(225, 7, 3, 3)[..., 2]
    np.testing.assert_allclose(dirs[:, 0], axes, atol=1e-12)                         # ray 0 is the beam axis
    off = np.degrees(np.arccos(np.clip(np.einsum("bk,brk->br", axes, dirs[:, 1:]), -1, 1)))
    np.testing.assert_allclose(off, 5.0, atol=1e-6)                                   # the ring at half the opening
    ring = dirs[:, 1:] - np.einsum("br,bk->brk", np.einsum("bk,brk->br", axes, dirs[:, 1:]), axes)
    ring /= np.linalg.norm(ring, axis=-1, keepdims=True)
    cos_next = np.einsum("brk,brk->br", ring, np.roll(ring, -1, axis=1))
    np.testing.assert_allclose(cos_next, 0.5, atol=1e-6)                             # 6 rays, 60 deg apart
    expected = np.array([[min([ray_sphere(o, u, c, r) for c, r in zip(centres, radii)] + [math.inf])
                          for o, u in zip(ob, db)] for ob, db in zip(origins, dirs)])
    expected = np.minimum(expected.min(axis=1), 40.0).reshape(15, 15)
    got = reader.ranges(d)
    assert np.abs(got - expected).max() < 1e-6
    axis_only = np.minimum(np.where(d.sensordata[reader.sensor_adr] < 0, 40.0, d.sensordata[reader.sensor_adr]), 40)
    assert (got.ravel() <= axis_only + 1e-12).all() and (got.ravel() < axis_only - 0.1).sum() >= 5  # cone sees more


def test_default_sonar_is_the_single_ray_model_as_released():
    base, cone1 = open_water(), open_water(sonar=Multibeam(cone_rays=1))
    assert base.to_xml() == cone1.to_xml() and "sonar_cone" not in base.to_xml()
    rangefinders = (base.compile().sensor_type == mujoco.mjtSensor.mjSENS_RANGEFINDER).sum()
    assert "sonar_beam_07_07_1" not in base.to_xml() and rangefinders == 225


def test_cone_round_trips_through_mjcf():
    toy = mujoco.MjSpec()
    toy.worldbody.add_body(name="hull").add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.3, 0, 0])
    sonar = Multibeam(5, 3, 60, 30, 12.5, cone_rays=9, beam_opening=12.5, name="fwd")
    add_multibeam(toy, sonar)
    again = mujoco.MjModel.from_xml_string(toy.to_xml())
    assert Multibeam.from_model(again, "fwd") == Multibeam(5, 3, 60, 30, 12.5, site="fwd_mount", cone_rays=9,
                                                           beam_opening=12.5, name="fwd")
    assert MultibeamReader(again, name="fwd").ray_adr.shape == (15, 9)
    wide = mujoco.MjSpec()
    wide.worldbody.add_body(name="hull").add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.3, 0, 0])
    add_multibeam(wide, Multibeam(3, 3, beam_opening=20.0))  # a single ray with another opening is stored too
    assert Multibeam.from_model(wide.compile()).beam_opening == 20.0


# -- processing ----------------------------------------------------------------------------------------------
def test_normalise_by_hand():
    np.testing.assert_allclose(normalise([[0.0, 10.0], [40.0, 20.0]], 40.0), [[1.0, 0.75], [0.0, 0.5]])
    for bad in ([-1.0], [40.5], [math.nan]):
        with pytest.raises(ValueError, match="ranges"):
            normalise(bad, 40.0)
    with pytest.raises(ValueError, match="max_range.*0"):
        normalise([1.0], 0)


def test_max_pool_by_hand():
    x = np.array([[1, 2, 3, 4, 5],
                  [6, 7, 8, 9, 0],
                  [0, 0, 9, 1, 1],
                  [4, 0, 0, 2, 8],
                  [3, 1, 7, 6, 2]], float)
    np.testing.assert_array_equal(max_pool(x), [[7, 9, 5], [4, 9, 8], [3, 7, 2]])
    y = np.array([[1, 0, 0, 0],
                  [0, 0, 0, 0],
                  [0, 0, 0, 5],
                  [0, 7, 0, 0]], float)
    np.testing.assert_array_equal(max_pool(y, size=3, stride=2), [[1, 5], [7, 5]])  # windows 0:3 and 2:5
    np.testing.assert_array_equal(max_pool(x[:3, :3], size=2, stride=1), [[7, 8], [7, 9]])
    neg = -np.ones((3, 3))
    np.testing.assert_array_equal(max_pool(neg), -np.ones((2, 2)))  # padding never wins
    assert max_pool(np.zeros((15, 15))).shape == (8, 8) and pooled_size(15) == 8 and pooled_size(16) == 8
    img = np.arange(225.0).reshape(15, 15)
    assert max_pool(img)[7, 7] == 224.0 and max_pool(img)[0, 0] == 16.0 and max_pool(img)[7, 0] == 211.0
    for kw in ({"size": 0}, {"stride": -1}, {"size": 1.5}):
        with pytest.raises(ValueError, match=list(kw)[0]):
            max_pool(x, **kw)
    with pytest.raises(ValueError, match="skipped"):
        max_pool(x, size=1, stride=2)


@pytest.mark.parametrize("size, stride", [(2, 2), (3, 2), (2, 1), (3, 3)])
def test_pooling_over_worlds_is_each_images_in_numpy_and_torch(size, stride):
    """The tasks' terms pool N worlds at once (numpy on the CPU, torch on Warp): each world's is its image's."""
    import torch

    from auv_mujoco.sensors.processing import pooled

    images = np.random.default_rng(3).uniform(-1.0, 1.0, (4, 15, 13))
    want = np.stack([max_pool(im, size, stride) for im in images])
    np.testing.assert_array_equal(pooled(images, np, size, stride), want)
    np.testing.assert_array_equal(pooled(torch.as_tensor(images), torch, size, stride).numpy(), want)


def test_beam_influence_is_eq7():
    s = Multibeam()
    w = beam_influence(s.azimuths, s.elevations)
    for i, el in enumerate(s.elevations):
        for j, az in enumerate(s.azimuths):
            assert w[i, j] == pytest.approx((1 - abs(az) / 70) * (1 - abs(el) / 70) + 0.05, abs=1e-15)
    assert w[7, 7] == pytest.approx(1.05) and w[0, 0] == pytest.approx(0.05) and w[7, 0] == pytest.approx(0.05)
    assert w[7, 6] == pytest.approx(6 / 7 + 0.05) and w[6, 8] == pytest.approx(36 / 49 + 0.05)
    np.testing.assert_allclose(beam_influence([0, 35], [0], 70, 70, xi=0.0), [[1.0, 0.5]])
    with pytest.raises(ValueError, match="80"):
        beam_influence([80], [0])


# -- noise ---------------------------------------------------------------------------------------------------
def enclosed(sonar):
    """The vehicle inside a 20 m sphere centred on the sonar: every beam's echo is at 20 m exactly."""
    spec = open_water(sonar=sonar)
    add_spheres(spec, [[0.99, 0, -50]], [20.0])
    m, d = posed(spec)
    return MultibeamReader(m), d


def test_noise_statistics_and_seed():
    reader, d = enclosed(Multibeam(range_noise=0.02))
    scans = np.array([reader.ranges(d, np.random.default_rng(s)) for s in range(40)])
    assert abs(scans.mean() - 20.0) < 4 * 0.4 / math.sqrt(scans.size)
    assert scans.std() == pytest.approx(0.4, rel=0.05)
    rng1, rng2 = np.random.default_rng(7), np.random.default_rng(7)
    a = [reader.ranges(d, rng1) for _ in range(3)]
    b = [reader.ranges(d, rng2) for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and not np.array_equal(a[0], a[1])
    with pytest.raises(ValueError, match="Generator"):
        reader.ranges(d)


def test_dropout_rate_and_clipping():
    reader, d = enclosed(Multibeam(dropout=0.1))
    scans = np.array([reader.ranges(d, np.random.default_rng(s)) for s in range(40)])
    assert np.all(np.isclose(scans, 20.0, atol=1e-6) | (scans == 40.0))
    assert abs((scans == 40.0).mean() - 0.1) < 4 * math.sqrt(0.09 / scans.size)
    wild_sonar = Multibeam(3, 1, max_range=40.0, range_noise=5.0)
    draws = echo.draw(wild_sonar, np.random.default_rng(0), 3)
    wild = echo.apply(wild_sonar, echo.Echoes(np.array([1.0, 39.0, 40.0])), draws)
    assert ((wild >= 0) & (wild <= 40)).all() and wild[2] == 40.0  # no echo stays no echo


def test_noise_off_by_default_draws_nothing():
    reader, d = enclosed(None)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    np.testing.assert_array_equal(reader.ranges(d, rng), reader.ranges(d))
    assert rng.bit_generator.state == state
    np.testing.assert_allclose(reader.ranges(d), 20.0, atol=1e-9)


# -- sensors at control steps only ---------------------------------------------------------------------------
def _scene_pair():
    out = []
    for _ in range(2):
        spec = auv_mujoco.load_spec("eca_a9")
        add_multibeam(spec)
        add_navigation_sensors(spec)
        add_spheres(spec, [[12, 1, -50], [20, -4, -47]], [3.0, 4.0])
        m, d = posed(spec)
        d.ctrl[:] = [0.1, -0.1, 0.05, 0.0, 900.0]
        out.append((m, d, auv_mujoco.hydro.attach(m, d)))
    return out


def test_control_step_sensors_equal_every_step_sensors():
    (ma, da, ha), (mb, db, hb) = _scene_pair()
    schedule = SensorSchedule(mb, substeps=5)
    try:
        for _ in range(6):
            for _ in range(5):
                mujoco.mj_step(ma, da)            # reference: sensors at every physics step
            schedule.step(db)
            assert np.array_equal(da.qpos, db.qpos) and np.array_equal(da.sensordata, db.sensordata)
        # For the current state: one forward pass with sensors on, whichever way the steps ran.
        disable_sensors(mb)
        mujoco.mj_step(mb, db)
        before = db.sensordata.copy()
        mujoco.mj_step(mb, db)
        assert np.array_equal(before, db.sensordata)  # the flag really stops the sensors
        mujoco.mj_step(ma, da)
        mujoco.mj_step(ma, da)
        mujoco.mj_forward(ma, da)
        sonar = MultibeamReader(mb).sensor_adr
        compute_sensors(mb, db, "pos")
        assert np.array_equal(da.sensordata[sonar], db.sensordata[sonar])
        compute_sensors(mb, db)
        assert np.array_equal(da.sensordata, db.sensordata) and mb.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
        assert not np.array_equal(before, db.sensordata)
    finally:
        ha.detach()
        hb.detach()
    with pytest.raises(ValueError, match="substeps"):
        SensorSchedule(mb, 0)
    with pytest.raises(ValueError, match="stage"):
        compute_sensors(mb, db, "jerk")


# -- bad input -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, match", [
    ({"n_horizontal": 0}, "n_horizontal.*0"), ({"n_vertical": -3}, "n_vertical.*-3"),
    ({"n_horizontal": 2.5}, "n_horizontal.*2.5"), ({"max_range": 0}, "max_range.*0"),
    ({"max_range": -5.0}, "max_range.*-5"), ({"fov_horizontal": 180}, "fov_horizontal.*180"),
    ({"fov_vertical": 200.0}, "fov_vertical.*200"), ({"fov_vertical": 0}, "fov_vertical.*0"),
    ({"range_noise": -0.1}, "range_noise.*-0.1"), ({"dropout": 1.5}, "dropout.*1.5"),
    ({"max_range": math.inf}, "max_range.*inf"), ({"cone_rays": 0}, "cone_rays.*0"),
    ({"cone_rays": 2}, "cone_rays.*at least 4.*2"), ({"cone_rays": 3}, "cone_rays.*3"),
    ({"cone_rays": 7.0}, "cone_rays.*7.0"), ({"beam_opening": 0}, "beam_opening.*0"),
    ({"beam_opening": 90}, "beam_opening.*90"), ({"beam_opening": "wide"}, "beam_opening.*wide")])
def test_bad_description(kw, match):
    with pytest.raises(ValueError, match=match):
        Multibeam(**kw)


def test_unknown_mount():
    with pytest.raises(ValueError, match="'nose_cone'"):
        add_multibeam(auv_mujoco.load_spec("eca_a9"), Multibeam(site="nose_cone"))
    with pytest.raises(ValueError, match="'bow'"):
        add_multibeam(auv_mujoco.load_spec("eca_a9"), Multibeam(body="bow"))
    with pytest.raises(ValueError, match="no multibeam sonar named 'sonar'"):
        MultibeamReader(auv_mujoco.load_model("eca_a9"))


# -- drawing and command line --------------------------------------------------------------------------------
def test_draw_beams_adds_rays_and_echo_spheres():
    from auv_mujoco.sensors.draw import draw_beams

    spec = open_water()
    add_spheres(spec, [[12.0, 0.0, -50.0]], [4.0])
    m, d = posed(spec)
    reader = MultibeamReader(m)
    origins, dirs = reader.rays(d)
    ranges = reader.ranges(d)
    hits = int((ranges < 40).sum())
    scene = mujoco.MjvScene(m, maxgeom=1000)
    assert draw_beams(scene, origins, dirs, ranges, 40.0) == 225 + hits and scene.ngeom == 225 + hits
    spheres = [g for g in scene.geoms[:scene.ngeom] if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    expected = (origins + ranges.reshape(-1, 1) * dirs)[ranges.ravel() < 40]
    np.testing.assert_allclose([g.pos for g in spheres], expected, atol=1e-6)
    assert 0 < hits < 225
    with pytest.raises(ValueError, match="room"):
        draw_beams(mujoco.MjvScene(m, maxgeom=100), origins, dirs, ranges, 40.0)


def test_cli_writes_picture_and_json(tmp_path):
    import argparse
    import json

    import imageio.v3 as iio

    from auv_mujoco.sensors import cli

    parser = argparse.ArgumentParser()
    cli.add_parser(parser.add_subparsers(dest="command"))
    png, js = tmp_path / "scan.png", tmp_path / "scan.json"
    args = parser.parse_args(["sonar", "--vehicle", "eca_a9", "--seed", "0", "--out", str(png), "--json", str(js)])
    assert args.func(args) == 0
    img = iio.imread(png)
    assert img.shape[0] >= 400 and img.shape[1] >= 1200 and img.std() > 10
    out = json.loads(js.read_text())
    ranges = np.array(out["ranges_m"])
    assert ranges.shape == (15, 15) and ((ranges > 0) & (ranges <= 40)).all() and (ranges < 40).sum() > 20
    assert np.array(out["pooled"]).shape == (8, 8) and len(out["obstacles"]) == 10
    model, data, reader, _ = cli.scan("eca_a9", 0)  # same seed, same scene and scan
    np.testing.assert_array_equal(reader.ranges(data), ranges)
    model, data, reader, _ = cli.scan("eca_a9", 1)
    assert not np.array_equal(reader.ranges(data), ranges)
    with pytest.raises(ValueError, match="unknown vehicle 'orca'"):
        cli.scan("orca", 0)


def test_a_sonar_given_as_a_mapping_of_its_fields():
    """Task keyword arguments in JSON or YAML give the sonar as its fields; an unknown one is named."""
    from auv_mujoco import tasks

    assert Multibeam.of({"cone_rays": 7}) == Multibeam(cone_rays=7) and Multibeam.of(None) == Multibeam()
    import dataclasses

    assert Multibeam.of(dataclasses.asdict(Multibeam(cone_rays=7))) == Multibeam(cone_rays=7)
    env = tasks.load("obstacle_course", "paper", task_kwargs={"sonar": {"cone_rays": 7}, "random": 1})
    assert env.physics.sonar.sonar.cone_rays == 7
    with pytest.raises(ValueError, match=r"unknown sonar field\(s\) \['cone'\]; valid: preset, n_horizontal"):
        Multibeam.of({"cone": 7})
    with pytest.raises(ValueError, match="sonar must be a Multibeam, a preset's name or a mapping of its fields, got "
                                         "int"):
        Multibeam.of(7)
    env = tasks.load("obstacle_course", "paper", task_kwargs={"sonar": "typical", "random": 1})
    assert env.physics.sonar.sonar.incidence_exponent == 2.0
    env.reset()
    assert np.isfinite(env.step(np.zeros(env.action_spec().shape)).observation["sonar"]).all()
