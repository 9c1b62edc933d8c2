"""MuJoCo Menagerie's conventions, checked on our model folders: layout and files, the vehicle at the origin with the
depth in the scene's keyframe, no ``<statistic center>``, ``visual`` / ``collision`` default classes, every scene
compiling and stepping warning-free (Menagerie's ``model_test.py``), self-contained folders and a saved spec that
reloads from elsewhere. Menagerie's own tests also check its catalogue registration, which has no equivalent here.
"""

import re
import shutil
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco.vehicles import MODELS_DIR

VEHICLES = sorted(auv_mujoco.VEHICLES)
ACTUATORS = {"eca_a9": ["fin0", "fin1", "fin2", "fin3", "thruster"],
             "nps_auv": ["rudder", "stern_planes", "bow_plane_port", "bow_plane_starboard", "propeller"]}
DEPTH = {"eca_a9": 50.0, "nps_auv": 30.0}  # m, the scenes' "home" (papers 000 and 001)
SCENES = [(v, p.name) for v in VEHICLES for p in sorted((MODELS_DIR / v).glob("scene*.xml"))]
VEHICLE_FILES = [(v, p.name) for v in VEHICLES for p in sorted((MODELS_DIR / v).glob(f"{v}*.xml"))]
#: the vehicle files that define the vehicle (the others include one of them and add ``<custom>`` settings)
DEFINING = [(v, f) for v, f in VEHICLE_FILES if ET.parse(MODELS_DIR / v / f).getroot().find("worldbody") is not None]


def _ids(pairs):
    return [f"{v}-{f}" for v, f in pairs]


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_layout_and_named_elements(vehicle):
    folder = MODELS_DIR / vehicle
    for f in ("README.md", "LICENSE", "CHANGELOG.md", f"{vehicle}.xml", "scene.xml", "scene_mjx.xml", "assets"):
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


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_readme_license_changelog_and_picture(vehicle):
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


def _include_chain(path):
    """The file and, recursively, the files it includes (each includes at most one: a scene, its vehicle)."""
    chain = [path]
    while True:
        includes = [e.get("file") for e in ET.parse(chain[-1]).getroot().iter("include")]
        assert len(includes) <= 1, (chain[-1].name, includes)
        if not includes:
            return chain
        chain.append(chain[-1].parent / includes[0])


@pytest.mark.parametrize("vehicle, scene", SCENES, ids=_ids(SCENES))
def test_each_scene_includes_one_vehicle_and_sets_no_statistic_center(vehicle, scene):
    chain = _include_chain(MODELS_DIR / vehicle / scene)
    assert chain[-1].name.startswith(vehicle) and chain[-1].parent == MODELS_DIR / vehicle, chain
    for path in chain:
        for stat in ET.parse(path).getroot().iter("statistic"):  # the viewer centres on the model (Menagerie)
            assert "center" not in stat.attrib, (path.name, stat.attrib)


@pytest.mark.parametrize("vehicle, xml", VEHICLE_FILES, ids=_ids(VEHICLE_FILES))
def test_the_vehicle_file_has_the_hull_at_the_origin_and_no_keyframe(vehicle, xml):
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / xml))
    assert m.nkey == 0, "the depth belongs to the scene's keyframe"
    assert np.array_equal(m.qpos0[:7], [0, 0, 0, 1, 0, 0, 0])
    root = ET.parse(_include_chain(MODELS_DIR / vehicle / xml)[-1]).getroot()
    hull = next(b for b in root.find("worldbody").findall("body") if b.find("freejoint") is not None)
    assert hull.get("name") == "hull"
    for attribute in ("pos", "quat", "euler", "axisangle", "xyaxes", "zaxis"):
        assert attribute not in hull.attrib, f"hull {attribute}={hull.get(attribute)}"


@pytest.mark.parametrize("vehicle, scene", SCENES, ids=_ids(SCENES))
def test_the_scene_keyframe_puts_the_hull_at_its_depth_level_and_at_rest(vehicle, scene):
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / scene))
    assert m.nkey == 1 and m.key(0).name == "home"
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    hull = m.body("hull").id
    assert np.allclose(d.xpos[hull], [0.0, 0.0, -DEPTH[vehicle]]) and np.allclose(d.xquat[hull], [1, 0, 0, 0])
    assert not d.qvel.any() and not d.ctrl.any() and np.array_equal(d.qpos[7:], m.qpos0[7:])


@pytest.mark.parametrize("vehicle, xml", DEFINING, ids=_ids(DEFINING))
def test_geoms_are_in_the_visual_or_the_collision_class(vehicle, xml):
    """Menagerie's default classes: ``visual`` (group 2, no contacts, no mass) and ``collision`` (group 3)."""
    root = ET.parse(MODELS_DIR / vehicle / xml).getroot()
    classes = {d.get("class") for d in root.iter("default")}
    assert {"visual", "collision"} <= classes, classes
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / xml))
    for geom in root.find("worldbody").iter("geom"):
        cls, g = geom.get("class"), m.geom(geom.get("name"))
        assert cls in ("visual", "collision"), (geom.get("name"), cls)
        if cls == "visual":
            assert g.group == 2 and g.contype == g.conaffinity == 0, geom.get("name")
        else:
            assert g.group == 3 and g.contype and g.conaffinity, geom.get("name")


def _halton_controls(m, d, i):
    """Menagerie's pseudorandom control noise: each actuator over its whole range, Halton sequence of base j + 2."""
    lo, hi = m.actuator_ctrlrange.T
    for j in range(m.nu):
        d.ctrl[j] = 0.5 * (lo[j] + hi[j]) + 0.5 * (hi[j] - lo[j]) * (2 * mujoco.mju_Halton(i, j + 2) - 1)


@pytest.mark.parametrize("vehicle, scene", SCENES, ids=_ids(SCENES))
def test_scene_compiles_and_steps_one_second_without_warnings(vehicle, scene):
    """Menagerie's ``model_test.py``: from ``mj_resetData`` (the hull at the origin), noisy controls, 1 s."""
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / scene))
    d = mujoco.MjData(m)
    i = 0
    while d.time < 1.0:
        _halton_controls(m, d, i)
        mujoco.mj_step(m, d)
        i += 1
    warned = {mujoco.mjtWarning(k).name: w.number for k, w in enumerate(d.warning) if w.number}
    assert not warned, warned
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


@pytest.mark.parametrize("name", VEHICLES)
def test_a_model_folder_copied_alone_loads_and_a_saved_spec_reloads_from_elsewhere(name, tmp_path):
    """Menagerie folders are self-contained; ``load_spec(...).to_xml()`` reloads from any directory."""
    folder = shutil.copytree(auv_mujoco.model_path(name).parent, tmp_path / name)
    for xml in sorted(folder.glob("*.xml")):
        assert mujoco.MjModel.from_xml_path(str(xml)).nbody > 1, xml.name
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "saved.xml").write_text(auv_mujoco.load_spec(name).to_xml())
    reloaded = mujoco.MjModel.from_xml_path(str(elsewhere / "saved.xml"))
    original = auv_mujoco.load_model(name)
    assert reloaded.nmesh == original.nmesh > 0
    assert np.array_equal(reloaded.key_qpos, original.key_qpos)  # the keyframe (the depth) travels with it
