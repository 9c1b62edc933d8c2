"""The imaging sonar on analytic cases (issue #30): a tilted plane at a known distance puts each beam's intensity in
the range bins its rays' geometry gives, with the intensity the model defines; seeded noise; refusals."""

import math

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco.sensors.imaging import ImagingSonar, ImagingSonarReader, add_imaging_sonar


def _scene(sonar, distance=15.0, tilt_deg=25.0, plane_name="wall"):
    """The ECA A9 at its keyframe facing a vertical plane ``distance`` m ahead of the mount, its normal turned by
    ``tilt_deg`` about z; returns the reader, the data and, per ray (ray-major), the analytic range and cosine."""
    spec = auv_mujoco.load_spec("eca_a9")
    spec.delete(spec.geom("seafloor"))
    probe = spec.copy()  # where the mount lands, before the plane exists (reflectivity names it)
    add_imaging_sonar(probe, ImagingSonar(**{**sonar.__dict__, "reflectivity": ()}))
    m0 = probe.compile()
    d0 = mujoco.MjData(m0)
    mujoco.mj_resetDataKeyframe(m0, d0, 0)
    mujoco.mj_forward(m0, d0)
    site = m0.site(f"{sonar.name}_mount").id
    origin, R = d0.site_xpos[site].copy(), d0.site_xmat[site].reshape(3, 3).copy()
    t = math.radians(tilt_deg)
    n = np.array([-math.cos(t), -math.sin(t), 0.0])
    point = origin + distance * R[:, 0]
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, n)
    spec.worldbody.add_geom(name=plane_name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], pos=point, quat=quat)
    add_imaging_sonar(spec, sonar)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    dirs = sonar.directions().reshape(-1, 3) @ R.T
    facing = dirs @ n
    r = np.where(facing < 0, ((point - origin) @ n) / np.where(facing < 0, facing, -1.0), np.inf)
    return ImagingSonarReader(m, sonar.name), d, r, np.abs(facing)


def test_a_tilted_plane_puts_each_beams_ridge_in_the_bins_its_geometry_gives():
    sonar = ImagingSonar(n_beams=64, rays_per_beam=16, max_range=40.0, n_bins=200)
    reader, d, r, cos = _scene(sonar)
    img = reader.image(d)
    assert img.shape == (200, 64)
    r, cos = r.reshape(16, 64), cos.reshape(16, 64)
    seen = (r < sonar.max_range).all(0)
    assert seen.sum() > 30  # the plane fills most of the fan
    for b in np.flatnonzero(seen):
        bins = np.unique((r[:, b] / sonar.bin_size).astype(int))
        assert set(np.flatnonzero(img[:, b])) == set(bins), b  # intensity exactly where the rays land
        assert int(np.argmax(img[:, b])) in bins
        expected = (cos[:, b] * np.exp(-sonar.attenuation * r[:, b])).sum() / 16
        assert img[:, b].sum() == pytest.approx(expected, rel=1e-9)
    nearest = np.argmin(np.where(seen, r.min(0), np.inf))  # the beam closest to the plane's normal
    assert abs(sonar.bearings[nearest] - 25.0) <= 130.0 / 63  # the plane's normal points at bearing +25 deg (port)
    assert not img[:, ~seen & ~(r < sonar.max_range).any(0)].any()  # beams whose rays all miss stay dark


def test_reflectivity_is_read_per_geom_from_the_model():
    plain = _scene(ImagingSonar(n_beams=32, rays_per_beam=4))
    bright = _scene(ImagingSonar(n_beams=32, rays_per_beam=4, reflectivity={"wall": 2.5}))
    assert bright[0].sonar.reflectivity == (("wall", 2.5),)
    np.testing.assert_allclose(bright[0].image(bright[1]), 2.5 * plain[0].image(plain[1]), rtol=1e-12)


def test_noise_is_seeded_and_speckle_keeps_the_mean():
    sonar = ImagingSonar(n_beams=32, rays_per_beam=8, speckle=1.0, multiplicative_sigma=0.1, additive_sigma=0.0)
    reader, d, _, _ = _scene(sonar)
    a = reader.image(d, np.random.default_rng(1))
    assert np.array_equal(a, reader.image(d, np.random.default_rng(1)))
    assert not np.array_equal(a, reader.image(d, np.random.default_rng(2)))
    frames = np.array([reader.image(d, np.random.default_rng(s)) for s in range(300)])
    clean = ImagingSonarReader(reader.model, "fls")
    clean.sonar = ImagingSonar(n_beams=32, rays_per_beam=8)
    ideal = clean.image(d)
    lit = ideal > 0
    ratio = frames[:, lit] / ideal[lit]
    assert abs(ratio.mean() - 1.0) <= 3 * ratio.std() / math.sqrt(ratio.size)
    with pytest.raises(ValueError, match="Generator"):
        reader.image(d)


def test_bad_descriptions_name_the_problem():
    for kw, words in (({"n_beams": 0}, "n_beams"), ({"fov_horizontal": 200.0}, "fov_horizontal"),
                      ({"n_beams": 2048, "rays_per_beam": 16}, "at most 16384 rays"),
                      ({"attenuation": -1.0}, "attenuation"), ({"reflectivity": {"wall": -1.0}}, "wall")):
        with pytest.raises(ValueError, match=words):
            ImagingSonar(**kw)
    spec = auv_mujoco.load_spec("eca_a9")
    with pytest.raises(ValueError, match=r"geoms the model does not have: \['rock'\]"):
        add_imaging_sonar(spec, ImagingSonar(reflectivity={"rock": 0.5}))
    with pytest.raises(ValueError, match="no imaging sonar named 'fls'"):
        ImagingSonarReader(auv_mujoco.load_model("eca_a9"))


def test_the_obstacle_course_observes_the_imaging_sonar_on_request_and_the_batched_envs_refuse_it():
    from auv_mujoco import tasks
    from auv_mujoco.tasks.batch_env import BatchVectorEnv

    plain = tasks.load("obstacle_course", "paper", {"random": 0})
    assert "imaging" not in plain.observation_spec() and plain.physics.imaging is None
    env = tasks.load("obstacle_course", "paper", {"random": 0, "imaging": {"n_beams": 32, "n_bins": 50}})
    assert env.observation_spec()["imaging"].shape == (50, 32)
    ts = env.reset()
    assert ts.observation["imaging"].shape == (50, 32) and np.all(ts.observation["imaging"] >= 0)
    with pytest.raises(ValueError, match="batched env has no imaging sonar yet"):
        BatchVectorEnv(2, "obstacle_course", "paper", {"random": 0, "imaging": True})


def test_the_video_overlay_draws_the_fan_inset_where_its_cells_are():
    from auv_mujoco.render.overlay import draw_imaging

    frame = np.full((360, 640, 3), 40, np.uint8)
    image = np.zeros((50, 32))
    image[45, 0] = 1.0  # far, at the port edge: the inset's upper left
    out = draw_imaging(frame.copy(), image, 130.0)
    x0, width = int(0.985 * 640) - int(0.3 * 640), int(0.3 * 640)
    changed = np.argwhere((out != 40).any(-1))
    assert len(changed) and changed[:, 1].min() >= x0 and changed[:, 0].min() >= 360 // 2  # the bottom-right inset
    bright = np.argwhere(out[..., 0] > 150)
    assert len(bright) and (bright[:, 1] - x0).mean() < 0.3 * width  # the port side: the inset's left
    assert np.array_equal(draw_imaging(frame.copy(), np.zeros((50, 32)), 130.0)[:200], frame[:200])


@pytest.mark.parametrize("edit, words", [
    (lambda m: m.numeric("fls_reflectivity").data.__setitem__(0, -1.0), r"\[geom id, value\] pairs with ids"),
    (lambda m: m.numeric("fls_reflectivity").data.__setitem__(0, 1e6), r"ids in \[0, "),
    (lambda m: m.numeric("fls_reflectivity").data.__setitem__(1, -2.0), "reflectivity of geom"),
    (lambda m: m.numeric("fls_fan").data.__setitem__(0, 2.5), "entry 0 of 'fls_fan' must be an integer"),
    (lambda m: m.numeric("fls_fan").data.__setitem__(4, 0.0), "max_range"),
])
def test_a_model_files_bad_description_is_refused_naming_it(edit, words):
    """The reader takes its description from the model, which any file can hold: a bad entry is named, never
    indexed with."""
    spec = auv_mujoco.load_spec("eca_a9")
    add_imaging_sonar(spec, ImagingSonar(reflectivity={"seafloor": 0.3}))
    m = spec.compile()
    ImagingSonarReader(m)  # as written: valid
    edit(m)
    with pytest.raises(ValueError, match=words):
        ImagingSonarReader(m)
