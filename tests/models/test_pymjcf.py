"""The vehicles in PyMJCF (``dm_control.mjcf``): every shipped file loads, and two vehicles attached to one arena
are each exactly as wet as a lone vehicle, on the Python path and on the plugin path; bad set-ups name the problem.

"As wet as a lone vehicle": from the same start (surge speed, fins, thrust, current) an arena vehicle's joint
positions and velocities follow those of the shipped scene stepped alone (``auv_mujoco.load_model`` with the Python
plant), within :data:`RTOL` of their largest value. One vehicle runs with thrust, fins and a current, the other
with none: they end 0.86 m (NPS AUV) and 3.8 m (ECA A9) apart, so a force on the wrong vehicle, or on both,
shows.
"""

import re

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

import auv_mujoco
from auv_mujoco import hydro
from auv_mujoco.hydro.callback import handle as hook
from auv_mujoco.hydro.model import params
from auv_mujoco.hydro.plugin import handle as plugin_handle
from auv_mujoco.hydro.plugin import spec as compiled
from auv_mujoco.vehicles import MODELS_DIR, mjcf_model

VEHICLES = sorted(auv_mujoco.VEHICLES)
PREFIXES = ("auv1/", "auv2/")
SPEED = {"eca_a9": 1.5, "nps_auv": 1.2}  # m/s, initial surge
CTRL = {"eca_a9": [0.02, -0.01, 0.015, 0.0, 808.0], "nps_auv": [0.05, 0.03, 0.0, 0.0, 1000.0]}  # rad, rpm or rad/s
CURRENT = (0.2, 0.1, 0.0)  # m/s, world; the first vehicle's only
OFFSET = {"auv1/": (0.0, 15.0, 0.0), "auv2/": (0.0, -15.0, 0.0)}  # m from the lone start: 30 m apart, no contact
STEPS = 500  # 5 s (ECA A9, 10 ms) and 10 s (NPS AUV, 20 ms)
#: Arena against lone vehicle. Measured on the 2-core x86 VM: at most 2.2e-15 on both paths (same sums, another
#: tree order); a vehicle held to the other set-up's lone run is off by 0.028 (NPS AUV) and 0.076 (ECA A9).
RTOL = 1e-12
PLUGIN = pytest.mark.skipif(not hydro.available(), reason="the compiled plugin is unavailable here")


@pytest.fixture(autouse=True)
def _no_handles_left():
    yield
    assert not hook._HANDLES and not hook._MODELS and not plugin_handle.ATTACHED


def _arena(vehicle, hull_offset=None):
    """Two ``vehicle`` s attached under ``auv1/`` and ``auv2/``, a free joint on each attachment frame."""
    arena = mjcf.RootElement(model="arena")
    for prefix in PREFIXES:
        v = mjcf_model(vehicle, prefix.rstrip("/"))
        if hull_offset is not None:
            v.find("body", "hull").pos = hull_offset
        arena.attach(v).add("freejoint")
    return arena


def _compile(arena, plugin):
    if not plugin:
        return mujoco.MjModel.from_xml_string(arena.to_xml_string(), arena.get_assets())
    spec = mujoco.MjSpec.from_string(arena.to_xml_string(), assets=arena.get_assets())
    assert hydro.add_plugin(spec)  # one instance per vehicle
    return spec.compile()


def _slices(m, prefix, lone):
    """The qpos and qvel ranges of the vehicle under ``prefix``: its frame's free joint, then its fin joints."""
    j = m.body_jntadr[params.hull(m, prefix).free_id]
    names = [m.joint(i).name for i in range(j, j + lone.njnt)]
    assert names == [prefix] + [prefix + lone.joint(i).name for i in range(1, lone.njnt)]
    q, v = m.jnt_qposadr[j], m.jnt_dofadr[j]
    return slice(q, q + lone.nq), slice(v, v + lone.nv)


def _lone(vehicle, ctrl, current, timestep=None):
    m = auv_mujoco.load_model(vehicle)
    m.opt.timestep = timestep or m.opt.timestep
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0] = SPEED[vehicle]
    d.ctrl[:] = ctrl
    with hydro.attach(m, d, hydro.OceanCurrent(mean=current)) as h:
        h.step(STEPS)
    return m, d.qpos.copy(), d.qvel.copy()


def _rel(a, b):
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def _start(m, d, prefix, lone_m, speed, ctrl, offset):
    """The vehicle under ``prefix`` where the lone one starts (its keyframe) moved by ``offset``."""
    q, v = _slices(m, prefix, lone_m)
    d.qpos[q] = lone_m.key_qpos[0]
    d.qpos[q.start:q.start + 3] += offset
    d.qvel[v.start] = speed
    for a in range(lone_m.nu):
        d.actuator(prefix + lone_m.actuator(a).name).ctrl = ctrl[a]


def _assert_as_lone(m, d, prefix, lone, offset):
    lone_m, lone_qpos, lone_qvel = lone
    q, v = _slices(m, prefix, lone_m)
    qpos = d.qpos[q].copy()
    qpos[:3] -= offset
    assert _rel(qpos, lone_qpos) <= RTOL and _rel(d.qvel[v], lone_qvel) <= RTOL, prefix


@pytest.mark.parametrize("path", ["python", pytest.param("plugin", marks=PLUGIN)])
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_two_vehicles_in_one_arena_each_move_as_a_lone_vehicle(vehicle, path):
    setups = {"auv1/": (CTRL[vehicle], CURRENT), "auv2/": ([0.0] * len(CTRL[vehicle]), (0.0, 0.0, 0.0))}
    lone = {p: _lone(vehicle, *s) for p, s in setups.items()}
    m = _compile(_arena(vehicle), path == "plugin")
    d = mujoco.MjData(m)
    handles = []
    for p, (ctrl, current) in setups.items():
        _start(m, d, p, lone[p][0], SPEED[vehicle], ctrl, OFFSET[p])
        handles.append(hydro.attach(m, d, hydro.OceanCurrent(mean=current), prefix=p))
    expected = hydro.Hydrodynamics if path == "python" else plugin_handle.PluginHydrodynamics
    assert [type(h) for h in handles] == [expected] * 2 and [h.prefix for h in handles] == list(PREFIXES)
    if path == "plugin":
        assert sorted(h.instance for h in handles) == [0, 1]  # each bound to its own instance and state
    for _ in range(STEPS // 100):  # both handles supply their step blocks (the plugin path's current draws)
        with handles[0].stepping(100), handles[1].stepping(100):
            mujoco.mj_step(m, d, 100)
    for h in handles:
        h.detach()
    for p in PREFIXES:
        _assert_as_lone(m, d, p, lone[p], OFFSET[p])
    # not vacuous: the two set-ups end apart (module docstring), and each vehicle moved
    assert np.abs(lone["auv1/"][1][:3] - lone["auv2/"][1][:3]).max() > 0.5
    for p in PREFIXES:
        assert np.abs(lone[p][1][:3] - lone[p][0].key_qpos[0][:3]).max() > 1.0


@pytest.mark.parametrize("path", sorted(p.relative_to(MODELS_DIR).as_posix() for p in MODELS_DIR.glob("*/*.xml")))
def test_every_shipped_file_loads_with_pymjcf_and_compiles_as_mujoco_loads_it(path):
    root = mjcf.from_path(str(MODELS_DIR / path))
    m = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    ref = mujoco.MjModel.from_xml_path(str(MODELS_DIR / path))
    assert (m.nbody, m.nq, m.nu, m.nnumeric, m.ntext) == (ref.nbody, ref.nq, ref.nu, ref.nnumeric, ref.ntext)
    assert params.vehicle_prefixes(m) == params.vehicle_prefixes(ref)
    vehicle, file = path.split("/")
    if file in (f"{vehicle}.xml", "scene.xml"):  # the hydrodynamic vehicles (an MJX variant has no <custom>)
        assert params.vehicle_prefixes(m) == [""]


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_attachable_vehicle_has_no_free_joint_and_its_hull_at_the_frame(vehicle):
    v = mjcf_model(vehicle, "auv1")
    joints = v.find_all("joint")  # <freejoint> included
    assert joints and not [j for j in joints if j.tag == "freejoint" or j.type == "free"]
    assert not v.keyframe.key
    arena = mjcf.RootElement(model="arena")
    frame = arena.attach(v)
    frame.pos = (3.0, -2.0, -12.0)
    frame.add("freejoint")
    m = mujoco.MjModel.from_xml_string(arena.to_xml_string(), arena.get_assets())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    body_id, free_id, _ = params.hull(m, "auv1/")
    assert m.body(body_id).name == "auv1/hull" and m.body(free_id).name == "auv1/"
    assert np.allclose(d.xpos[body_id], frame.pos, atol=1e-12)
    with pytest.raises(ValueError, match="unknown vehicle 'remus'; valid vehicles: eca_a9, nps_auv"):
        mjcf_model("remus")


def test_different_vehicles_share_an_arena_that_sets_the_options():
    """Their ``<option>`` s differ (PyMJCF refuses to merge them): the arena's 10 ms applies to both."""
    arena = mjcf.RootElement(model="arena")
    arena.option.timestep = 0.01
    arena.option.integrator = "implicitfast"
    arena.option.gravity = (0.0, 0.0, -9.81)
    for vehicle in VEHICLES:
        arena.attach(mjcf_model(vehicle, options=False)).add("freejoint")
    m = mujoco.MjModel.from_xml_string(arena.to_xml_string(), arena.get_assets())
    d = mujoco.MjData(m)
    prefixes = [f"{v}/" for v in VEHICLES]
    assert params.vehicle_prefixes(m) == prefixes
    lone = {p: _lone(v, CTRL[v], (0.0, 0.0, 0.0), timestep=0.01) for p, v in zip(prefixes, VEHICLES, strict=True)}
    offsets = dict(zip(prefixes, OFFSET.values(), strict=True))
    for p, v in zip(prefixes, VEHICLES, strict=True):
        _start(m, d, p, lone[p][0], SPEED[v], CTRL[v], offsets[p])
    handles = [hydro.attach(m, d, prefix=p) for p in prefixes]
    for h in handles:
        h.step(STEPS // 2)  # each handle steps the whole data: both vehicles
    for h in handles:
        h.detach()
    for p in prefixes:
        _assert_as_lone(m, d, p, lone[p], offsets[p])


# -- unhappy paths --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", ["python", pytest.param("plugin", marks=PLUGIN)])
def test_a_prefix_that_matches_nothing_is_refused_naming_the_vehicles_found(path):
    m = _compile(_arena("eca_a9"), path == "plugin")
    d = mujoco.MjData(m)
    with pytest.raises(hydro.ParameterError, match=re.escape("no vehicle with prefix 'auv3/'") + ".*auv1/.*auv2/"):
        hydro.attach(m, d, prefix="auv3/")
    with pytest.raises(hydro.ParameterError, match="no single vehicle.*pass one as prefix="):
        hydro.attach(m, d)


@PLUGIN
def test_add_plugin_takes_a_prefix_and_refuses_a_wrong_one_or_a_second_declaration():
    arena = _arena("nps_auv")
    spec = mujoco.MjSpec.from_string(arena.to_xml_string(), assets=arena.get_assets())
    with pytest.raises(hydro.ParameterError, match="no vehicle with prefix 'auv3/'"):
        hydro.add_plugin(spec, prefix="auv3/")
    assert hydro.add_plugin(spec, prefix="auv2/")
    with pytest.raises(ValueError, match="already declares the plugin 'auv_mujoco.fossen' for vehicle 'auv2/'"):
        hydro.add_plugin(spec, prefix="auv2/")
    assert hydro.add_plugin(spec)  # the vehicles left: auv1/
    with pytest.raises(ValueError, match="already declares the plugin 'auv_mujoco.fossen' for every vehicle"):
        hydro.add_plugin(spec)
    m = spec.compile()
    assert [compiled.config(m, i)["body"] for i in range(m.nplugin)] == ["auv2/", "auv1/"]
    assert [compiled.instance(m, p) for p in PREFIXES] == [1, 0]


@pytest.mark.parametrize("path", ["python", pytest.param("plugin", marks=PLUGIN)])
def test_two_handles_on_the_same_vehicle_are_refused(path):
    m = _compile(_arena("eca_a9"), path == "plugin")
    d = mujoco.MjData(m)
    with hydro.attach(m, d, prefix="auv1/"):
        with pytest.raises(RuntimeError, match="already attached to vehicle 'auv1/'"):
            hydro.attach(m, d, prefix="auv1/")
        with hydro.attach(m, d, prefix="auv2/"):  # the other vehicle, and the same vehicle of another data
            hydro.attach(m, mujoco.MjData(m), prefix="auv1/").detach()


@pytest.mark.parametrize("path", ["python", pytest.param("plugin", marks=PLUGIN)])
def test_a_hull_offset_from_its_free_body_is_refused_naming_the_offset(path):
    arena = _arena("eca_a9", hull_offset=(0.5, 0.0, 0.0))
    message = r"hull body 'auv1/hull' has no joint .* offset from its parent 'auv1/' by pos \[0.5, 0.0, 0.0\] m"
    with pytest.raises(hydro.ParameterError, match=message):
        m = _compile(arena, path == "plugin")  # add_plugin refuses it
        hydro.attach(m, mujoco.MjData(m), prefix="auv1/")


@pytest.mark.parametrize("path", ["python", pytest.param("plugin", marks=PLUGIN)])
def test_a_model_with_the_old_slash_names_is_refused_naming_the_rename(path):
    xml = (MODELS_DIR / "nps_auv" / "nps_auv.xml").read_text()
    old = re.sub(r'name="hydro_coef_', 'name="hydro/coef/', xml).replace('name="hydro_', 'name="hydro/')
    assert old.count('name="hydro/') == len(re.findall(r'name="hydro_', xml)) > 90
    spec = mujoco.MjSpec.from_string(old)
    spec.meshdir = str(MODELS_DIR / "nps_auv" / "assets")
    with pytest.raises(hydro.ParameterError, match="old form .*'hydro/model'.*renamed 'hydro/KEY' -> 'hydro_KEY'"):
        if path == "plugin":
            hydro.add_plugin(spec)
        m = spec.compile()
        hydro.attach(m, mujoco.MjData(m))
