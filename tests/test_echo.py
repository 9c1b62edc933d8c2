"""The multibeam's echo model against its own definition, on scenes of known geometry (issue #30).

Each statistic is taken over more than 1e5 beams and held within 3 standard errors of the configured model: the range
noise's sigma(r), the detection probability against incidence and range (a tilted plane: every beam meets it at its
own angle and range, computed here from the geometry, not from MuJoCo), and the clutter rate (open water: every echo
is a false one). Seeds fix scans; the model round-trips through the compiled model; off by default, and with only
the legacy noise fields set, the readings are the sonar's before the model, bit for bit.
"""

import math

import mujoco
import numpy as np
import pytest

from auv_mujoco.sensors import Multibeam, MultibeamReader, echo
from tests.test_sonar import analytic_rays, open_water, posed

SCANS = 500  # x 225 beams: 112,500 beams a statistic


def _plane_scene(sonar, distance, tilt_deg):
    """The ECA A9 at the keyframe facing a plane ``distance`` m ahead of its sonar, the plane's normal turned by
    ``tilt_deg`` about the world z axis; returns the reader, the data and each beam's ideal range and incidence
    cosine, from the geometry."""
    spec = open_water(sonar=sonar)
    m0, d0 = posed(spec.copy())
    origin, dirs = analytic_rays(m0, d0, sonar)
    t = math.radians(tilt_deg)
    n = np.array([-math.cos(t), -math.sin(t), 0.0])  # towards the vehicle
    point = origin + distance * np.array([1.0, 0.0, 0.0])
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, n)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], pos=point, quat=quat)
    m, d = posed(spec)
    facing = dirs @ n
    ideal = np.where(facing < 0, ((point - origin) @ n) / np.where(facing < 0, facing, -1.0), np.inf)
    return MultibeamReader(m), d, np.minimum(ideal, sonar.max_range).reshape(sonar.shape), \
        np.abs(facing).reshape(sonar.shape)


def _scans(reader, d, seed=0, n=SCANS):
    rng = np.random.default_rng(seed)
    return np.array([reader.ranges(d, rng) for _ in range(n)])


def test_range_noise_has_the_configured_sigma_at_every_range():
    sonar = Multibeam(max_range=80.0, range_sigma=0.05, range_noise=0.01)
    reader, d, ideal, _ = _plane_scene(sonar, 12.0, 0.0)
    hit = ideal < sonar.max_range
    scans = _scans(reader, d)
    z = ((scans - ideal) / (sonar.range_sigma + sonar.range_noise * ideal))[:, hit]
    r = np.broadcast_to(ideal, scans.shape)[:, hit]
    assert z.size > 1e5 and r.max() > 2.5 * r.min()  # ranges from 12 m to over 30 m
    edges = np.quantile(r, np.linspace(0, 1, 6))
    for lo, hi in zip(edges[:-1], edges[1:]):
        zb = z[(r >= lo) & (r <= hi)]
        assert abs(zb.mean()) <= 3 / math.sqrt(zb.size)
        assert abs(zb.std() - 1.0) <= 3 / math.sqrt(2 * zb.size), (lo, hi, zb.std())


def test_detection_falls_with_incidence_and_range_as_configured():
    sonar = Multibeam(max_range=80.0, incidence_exponent=2.0, attenuation=0.02, dropout=0.1)
    reader, d, ideal, cosines = _plane_scene(sonar, 15.0, 35.0)
    hit = ideal < sonar.max_range
    measured = reader.echoes(d.sensordata[None]).cosines[0]
    np.testing.assert_allclose(measured[hit], cosines[hit], atol=1e-9)  # MuJoCo's normals give the geometry's angle
    p = (1 - sonar.dropout) * cosines ** 2 * np.exp(-sonar.attenuation * ideal)
    heard = (_scans(reader, d, n=700) < sonar.max_range)[:, hit]
    p, c, r = (np.broadcast_to(x[hit], heard.shape).ravel() for x in (p, cosines, ideal))
    heard = heard.ravel()
    assert heard.size > 1e5 and c.min() < 0.5 < 0.9 < c.max()
    for key in (c, r):
        edges = np.quantile(key, np.linspace(0, 1, 6))
        for lo, hi in zip(edges[:-1], edges[1:]):
            inside = (key >= lo) & (key <= hi)
            expected, se = p[inside].sum(), math.sqrt((p[inside] * (1 - p[inside])).sum())
            assert abs(heard[inside].sum() - expected) <= 3 * se, (lo, hi, heard[inside].mean(), p[inside].mean())


def test_clutter_has_the_configured_rate_and_uniform_ranges():
    sonar = Multibeam(max_range=40.0, clutter_rate=3.0)
    reader, d = MultibeamReader(*posed(open_water(sonar=sonar))[:1]), posed(open_water(sonar=sonar))[1]
    assert np.all(reader.echo_ranges(d) == sonar.max_range)  # open water: every echo a false one
    scans = _scans(reader, d)
    false = scans < sonar.max_range
    n_beams, p = false[0].size, sonar.clutter_rate / false[0].size
    assert scans.size > 1e5
    per_scan = false.reshape(SCANS, -1).sum(1)
    assert abs(per_scan.mean() - sonar.clutter_rate) <= 3 * math.sqrt(n_beams * p * (1 - p) / SCANS)
    assert abs(scans[false].mean() - 20.0) <= 3 * 40.0 / math.sqrt(12 * false.sum())


def test_a_lost_echo_comes_back_off_the_multipath_plane_at_the_two_leg_range():
    """Half the direct echoes lost; 40 % of those return as the ghost off a plane 5 m above the sonar, at the
    two-leg range ``(r + |P - O'|) / 2`` computed here from the geometry."""
    probe, d0, _, _ = _plane_scene(Multibeam(max_range=80.0), 15.0, 20.0)
    origins, dirs = probe.rays(d0)
    plane = float(origins[0, 2]) + 5.0
    sonar = Multibeam(max_range=80.0, dropout=0.5, multipath=0.4, multipath_plane=plane)
    reader, d, ideal, _ = _plane_scene(sonar, 15.0, 20.0)
    points = origins + np.minimum(ideal, 1e3).reshape(-1, 1) * dirs
    hit = (ideal < sonar.max_range).ravel() & (points[:, 2] < plane)  # the plane bounds the water: below it
    mirror = origins * [1, 1, -1] + [0, 0, 2 * plane]
    ghost = 0.5 * (ideal.ravel() + np.linalg.norm(points - mirror, axis=1))
    assert (ghost[hit] >= ideal.ravel()[hit]).all()  # the long way round
    hit &= ghost > ideal.ravel() + 0.01  # a ghost told apart from the direct echo
    ghost = ghost[hit]
    assert hit.sum() > 100 and (ghost < sonar.max_range).all()
    np.testing.assert_allclose(reader.echoes(d.sensordata[None]).ghosts[0].ravel()[hit], ghost, rtol=1e-12)
    scans = _scans(reader, d, n=1000).reshape(1000, -1)[:, hit]
    direct, ghosted = (np.isclose(scans, x, rtol=0, atol=1e-9) for x in (ideal.ravel()[hit], ghost))
    n = scans.size
    assert n > 1e5 and not (direct & ghosted).any()
    for got, p in ((direct.mean(), 0.5), (ghosted.mean(), 0.2), ((scans == sonar.max_range).mean(), 0.3)):
        assert abs(got - p) <= 3 * math.sqrt(p * (1 - p) / n), (got, p)


def test_quantised_readings_sit_on_the_resolution_grid():
    sonar = Multibeam(max_range=40.0, range_sigma=0.3, range_resolution=0.25)
    reader, d, _, _ = _plane_scene(sonar, 10.0, 20.0)
    scans = _scans(reader, d, n=20)
    steps = scans / sonar.range_resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert len(np.unique(scans)) > 10


def test_the_same_seed_gives_the_same_scan_and_others_differ():
    sonar = Multibeam.of("harsh")
    reader, d, _, _ = _plane_scene(sonar, 10.0, 20.0)
    a, b, c = _scans(reader, d, 7, 3), _scans(reader, d, 7, 3), _scans(reader, d, 8, 3)
    assert np.array_equal(a, b) and not np.array_equal(a, c) and not np.array_equal(a[0], a[1])


def _legacy(ranges, max_range, range_noise, dropout, rng):
    """The sonar's noise before the echo model (add_range_noise, removed with it), frozen here as the reference."""
    gauss = rng.standard_normal(ranges.shape)
    drop = rng.random(ranges.shape) < dropout
    noisy = np.where(ranges < max_range, ranges * (1.0 + range_noise * gauss), max_range)
    return np.where(drop, max_range, np.clip(noisy, 0.0, max_range))


def test_the_legacy_noise_fields_alone_give_the_legacy_readings_bit_for_bit():
    sonar = Multibeam(range_noise=0.02, dropout=0.1)
    reader, d, _, _ = _plane_scene(sonar, 10.0, 20.0)
    ideal = reader.echo_ranges(d)
    got, want = np.random.default_rng(3), np.random.default_rng(3)
    for _ in range(5):
        assert np.array_equal(reader.ranges(d, got), _legacy(ideal, sonar.max_range, 0.02, 0.1, want))


def test_off_by_default_and_stored_only_when_set():
    plain = Multibeam()
    assert not echo.is_noisy(plain) and not echo.needs_incidence(plain)
    m = posed(open_water(sonar=plain))[0]
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "sonar_echo") < 0
    assert set(m.sensor_dim) == {1} or m.sensor_dim[m.sensor("sonar_beam_00_00").id] == 1
    typical = Multibeam.of("typical")
    m = posed(open_water(sonar=typical))[0]
    assert Multibeam.from_model(m) == Multibeam.of({"preset": "typical", "site": "sonar_mount"})
    assert m.sensor_dim[m.sensor("sonar_beam_00_00").id] == 7  # dist, dir, normal


def test_presets_and_bad_values_name_the_problem():
    assert Multibeam.of("ideal") == Multibeam()
    assert Multibeam.of({"preset": "typical", "clutter_rate": 0.0}).clutter_rate == 0.0
    with pytest.raises(ValueError, match="unknown sonar preset 'loud'.*ideal, typical, harsh"):
        Multibeam.of("loud")
    for field, value, words in (("range_sigma", -0.1, "range_sigma"), ("attenuation", math.nan, "attenuation"),
                                ("clutter_rate", 300.0, "clutter_rate"), ("range_resolution", 50.0, "range_resol"),
                                ("incidence_exponent", -1.0, "incidence_exponent")):
        with pytest.raises(ValueError, match=words):
            Multibeam(**{field: value})


def test_evaluate_takes_a_sonar_preset_on_every_obstacle_course_task_and_names_a_bad_one(tmp_path, capsys):
    import json

    from auv_mujoco import cli

    for task in ("paper", "dense", "current"):
        out = tmp_path / f"{task}.json"
        assert cli.main(["evaluate", "--policy", "pid", "--task", f"obstacle_course/{task}", "--episodes", "1",
                         "--task-kwarg", "sonar=harsh", "--task-kwarg", "time_limit=3", "--json", str(out)]) == 0
        assert json.loads(out.read_text())["task_kwargs"]["sonar"] == "harsh"
    assert cli.main(["evaluate", "--policy", "pid", "--task", "obstacle_course/paper", "--episodes", "1",
                     "--task-kwarg", "sonar=loud"]) == 2
    assert "unknown sonar preset 'loud'" in capsys.readouterr().err


def test_a_release_lists_a_preset_evaluation_as_the_command_a_user_types():
    from pathlib import Path

    from auv_mujoco.experiments import release

    result = {"policy": "pid", "task": "obstacle_course/paper", "episodes": 100, "seed_start": 300000,
              "task_kwargs": {"sonar": "typical", "imaging": {"tilt": 5.0}}}
    assert release._command(Path("experiments/policies/paper002-ppo-s0"), result) == (
        "auv-mujoco evaluate --policy pid --task obstacle_course/paper --episodes 100 --seed-start 300000 "
        "--task-kwarg 'sonar=typical' --task-kwarg 'imaging={tilt: 5.0}'")
