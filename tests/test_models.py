"""The MJCF models on their own: layout, mass properties, plain-MuJoCo behaviour, meshes."""

import hashlib
import math

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import meshes
from auv_mujoco.vehicles import MODELS_DIR

VEHICLES = list(auv_mujoco.VEHICLES)
ACTUATORS = {"eca_a9": ["fin0", "fin1", "fin2", "fin3", "thruster"],
             "nps_auv": ["rudder", "stern_planes", "bow_plane_port", "bow_plane_starboard", "propeller"]}


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_menagerie_layout_and_named_elements(vehicle):
    folder = MODELS_DIR / vehicle
    for f in ("README.md", "LICENSE", "CHANGELOG.md", f"{vehicle}.xml", "scene.xml", "assets"):
        assert (folder / f).exists(), f
    m = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))  # plain MuJoCo, no Python plugin
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    assert names == ACTUATORS[vehicle]
    cams = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(m.ncam)}
    assert {"chase", "side"} <= cams
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0
    sensors = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i) for i in range(m.nsensor)}
    assert {"position", "orientation", "velocity", "gyro", "accelerometer", "depth"} <= sensors
    assert m.opt.density > 1000 and m.opt.viscosity > 0
    assert np.all(m.actuator_ctrllimited)


def test_ctrlranges_are_physical():
    eca, nps = (auv_mujoco.load_model(v) for v in VEHICLES)
    assert np.allclose(eca.actuator_ctrlrange[:4], [-1.3963, 1.3963])  # rad
    assert np.allclose(eca.actuator_ctrlrange[4], [-1500, 1500])  # rad/s
    assert np.allclose(nps.actuator_ctrlrange[:4], np.radians([-20, 20]), atol=1e-6)  # rad
    assert np.allclose(nps.actuator_ctrlrange[4], [-1500, 1500])  # rpm


def _composite(m, d):
    """Mass, CoG (body frame) and inertia about the CoG of the hull's subtree."""
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    bodies = [b for b in range(1, m.nbody) if m.body_rootid[b] == 1]
    mass = sum(m.body_mass[b] for b in bodies)
    com = sum(m.body_mass[b] * d.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - com
        inertia += R @ np.diag(m.body_inertia[b]) @ R.T + m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, com - d.xpos[1], inertia


def test_mass_properties_match_the_data():
    m = auv_mujoco.load_model("eca_a9")
    mass, cog, inertia = _composite(m, mujoco.MjData(m))
    assert mass == pytest.approx(69.7)
    assert np.allclose(cog, 0, atol=1e-6)
    assert np.allclose(inertia, np.diag([0.6, 30.0, 30.5]), atol=2e-4)  # Izz: README, "Mass properties"
    m = auv_mujoco.load_model("nps_auv")
    mass, cog, inertia = _composite(m, mujoco.MjData(m))
    W = 53400.0
    assert mass == pytest.approx(W / 9.81)
    assert np.allclose(cog, [0, 0, -0.061], atol=1e-6)
    I_o = np.array([[2038, -13.58, -13.58], [-13.58, 13587, 13.58], [-13.58, 13.58, 13587.0]])  # FLU, about CO
    r = cog
    assert np.allclose(inertia + mass * (r @ r * np.eye(3) - np.outer(r, r)), I_o, atol=1e-2)


def _plain_run(vehicle, seconds, ctrl_fn=None):
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    z = []
    for k in range(int(seconds / m.opt.timestep)):
        if ctrl_fn is not None:
            ctrl_fn(m, d, k)
        mujoco.mj_step(m, d)
        z.append(d.qpos[2])
    return m, d, np.array(z)


def test_plain_mujoco_neutral_nps_holds_depth():
    m, d, z = _plain_run("nps_auv", 60.0)
    assert np.abs(z - z[0]).max() < 1.0


def test_plain_mujoco_eca_rises_no_faster_than_its_net_buoyancy():
    """Net buoyancy 1.33 N: the rise is positive and below the drag-free, added-mass-free bound a t^2 / 2."""
    m, d, z = _plain_run("eca_a9", 60.0)
    B, W = 1027 * 9.81 * 0.06799987704121499, 69.7 * 9.81
    rise = z[-1] - z[0]
    assert 0 < rise <= 0.5 * (B - W) / 69.7 * 60.0**2


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_mujoco_random_controls_are_finite_and_warning_free(vehicle):
    rng = np.random.default_rng(1)

    def ctrl(m, d, k):
        if k % int(1.0 / m.opt.timestep) == 0:
            d.ctrl[:] = rng.uniform(*m.actuator_ctrlrange.T)

    m, d, _ = _plain_run(vehicle, 60.0, ctrl)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_mujoco_weathervanes_into_the_flow(vehicle):
    """Under way with a 17 deg sideslip, the fins turn the nose into the relative flow (directional stability)."""
    cruise = {"eca_a9": (808.0, 2.0), "nps_auv": (1000.0, 1.2566)}[vehicle]

    def ctrl(m, d, k):
        if k == 0:
            d.ctrl[4] = d.act[4] = cruise[0]
            d.qvel[0], d.qvel[1] = cruise[1], 0.3 * cruise[1]

    m, d, _ = _plain_run(vehicle, 60.0, ctrl)
    R = d.xmat[1].reshape(3, 3)
    u, v, _ = R.T @ d.qvel[:3]
    assert abs(math.degrees(math.atan2(v, u))) < 1.0
    assert u == pytest.approx(cruise[1], rel=0.1)  # README, "Plain MuJoCo": drag calibrated at the cruise point


def test_meshes_are_committed_and_reproducible():
    report = meshes.generate_all(MODELS_DIR, write=False)
    for entry in report.values():
        for mesh in entry["meshes"].values():
            path = MODELS_DIR / mesh["file"]
            assert hashlib.sha256(path.read_bytes()).hexdigest() == mesh["sha256"], f"regenerate {path}"
            assert mesh["watertight"] and mesh["volume"] > 0
    assert report["eca_a9"]["volume_ratio"] == pytest.approx(1.0, abs=0.02)
    assert report["nps_auv"]["volume_ratio"] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("name", sorted(auv_mujoco.VEHICLES))
def test_a_model_folder_copied_alone_loads_and_a_saved_spec_reloads_from_elsewhere(name, tmp_path):
    """Menagerie folders are self-contained; ``load_spec(...).to_xml()`` reloads from any directory."""
    import shutil

    folder = shutil.copytree(auv_mujoco.model_path(name).parent, tmp_path / name)
    for xml in ("scene.xml", f"{name}.xml"):
        assert mujoco.MjModel.from_xml_path(str(folder / xml)).nbody > 1
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "saved.xml").write_text(auv_mujoco.load_spec(name).to_xml())
    reloaded = mujoco.MjModel.from_xml_path(str(elsewhere / "saved.xml"))
    assert reloaded.nmesh == auv_mujoco.load_model(name).nmesh > 0


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_menagerie_conventions(vehicle):
    """MuJoCo Menagerie's folder conventions, checked here (its own tests also check catalogue registration)."""
    import re

    folder = MODELS_DIR / vehicle
    readme = (folder / "README.md").read_text()
    assert re.match(r"# .+ Description \(MJCF\)\n", readme) and "](LICENSE)" in readme
    assert f"]({vehicle}.png)" in readme and (folder / f"{vehicle}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    license_text = (folder / "LICENSE").read_text()
    assert "Apache License" in license_text and "TERMS AND CONDITIONS" in license_text  # the full text
    headings = re.findall(r"^## (.+)$", (folder / "CHANGELOG.md").read_text(), re.M)
    assert headings and all(re.fullmatch(r"\d{4}-\d{2}-\d{2}", h) for h in headings), headings
    for xml in folder.glob("*.xml"):  # nothing outside the folder
        assert not re.search(r'file="\.\./', xml.read_text()), xml.name
