"""The engine plugin refuses, by name, every model file and state that would make it read or write out of bounds,
apply garbage forces or none without a word (issue #27's fuzzing pass, ``tests/plugin_cases.py``), and a campaign of
mutated models and states never crashes it (``tests/plugin_fuzz.py``). Each case runs in a subprocess: a segfault
fails its test instead of the suite."""

import copy
import json
import os
import pickle
import subprocess
import sys

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import hydro
from auv_mujoco.hydro.model import packed

sys.path.insert(0, os.path.dirname(__file__))
import plugin_cases  # noqa: E402
import plugin_fuzz  # noqa: E402

pytestmark = pytest.mark.skipif(not hydro.available(), reason="the compiled plugin is unavailable here")


@pytest.fixture(scope="module")
def case_results(build_once):
    """Every case of plugin_cases, run once for the session (two subprocess chains)."""
    def run_cases(folder):
        from concurrent.futures import ThreadPoolExecutor
        names = list(plugin_cases.CASES)
        with ThreadPoolExecutor(2) as pool:
            halves = pool.map(plugin_cases.run, (names[0::2], names[1::2]))
        (folder / "results.json").write_text(json.dumps({k: v for half in halves for k, v in half.items()}))
    return json.loads((build_once("plugin-cases", run_cases) / "results.json").read_text())


@pytest.mark.parametrize("name", [n for n, says in plugin_cases.REFUSAL.items() if says])
def test_a_crafted_model_fails_to_compile_with_the_plugins_reason(case_results, name):
    result = case_results[name]
    assert result["returncode"] == 0, result.get("stderr")
    assert result["load"].startswith("ValueError") and "plugin->init failed" in result["load"]
    assert plugin_cases.REFUSAL[name] in result["load"], result["load"]


@pytest.mark.parametrize("name", [n for n, says in plugin_cases.REFUSAL.items() if not says])
def test_a_tampered_plugin_state_addresses_nothing(case_results, name):
    """The entries that held addresses in 521faa9's layout (and the noise cursor) overwritten through mj_setState:
    the state now holds only the current, so the hull keeps its forces and its depth."""
    result = case_results[name]
    assert result["returncode"] == 0, result.get("stderr")
    assert result["load"] == "ok" and result["finite"] and result["outside_M"] == 0.0
    assert result["force_z"] != 0.0
    assert abs(result["sink"]) < 0.05 or result["mujoco_warnings"] > 0  # in place, or MuJoCo said why not


@pytest.mark.heavy
def test_mutated_models_and_states_never_crash_it_nor_go_forceless_in_silence():
    summary = plugin_fuzz.campaign(300, seed=20261223, workers=2)
    assert summary["run"] == 300 and not summary["crashes"], summary["crashes"][:3]
    assert not summary["silent"], summary["silent"][:3]
    assert summary["outcomes"].get("refused", 0) > 50 and summary["outcomes"].get("forces", 0) > 50  # not vacuous


def _vector(vehicle):
    spec = auv_mujoco.load_spec(vehicle)
    hydro.add_plugin(spec)
    m = spec.compile()
    return m, m.numeric("hydro_kernel_params").data.copy()


@pytest.mark.parametrize("vehicle", sorted(auv_mujoco.VEHICLES))
def test_the_python_side_refuses_with_the_plugins_own_sentence(vehicle):
    """One definition: the same check and words for ParameterError and for MuJoCo's compile error."""
    from auv_mujoco.hydro.model import param_check
    m, p = _vector(vehicle)
    assert param_check.check(p) == (0, 0)
    p[packed.B] = 1e300
    code, entry = param_check.check(p)
    sentence = param_check.message(code, entry, p, "hydro_kernel_params", "hydrodynamics")
    assert "the buoyancy B (N) must be a number > 0 and <= 1e+12" in sentence and "1e+300" in sentence
    spec = auv_mujoco.load_spec(vehicle)
    hydro.add_plugin(spec)
    spec.numeric("hydro_kernel_params").data = p.tolist()
    with pytest.raises(ValueError) as refused:
        spec.compile()
    assert sentence in str(refused.value)


def test_buoyancy_out_of_range_is_refused_on_the_python_path_too():
    spec = auv_mujoco.load_spec("nps_auv")
    spec.numeric("hydro_buoyancy").data = [1e300]
    m = spec.compile()
    with pytest.raises(hydro.ParameterError, match=r"'hydro_buoyancy' must hold a number <= 1e\+12"):
        hydro.attach(m, mujoco.MjData(m))


def _warnings():
    captured = []
    mujoco.set_mju_user_warning(captured.append)
    return captured


def _hull_force(m, d):
    mujoco.mj_forward(m, d)
    return float(np.abs(d.qfrc_passive[:6]).max())


def test_mujocos_fluid_model_switched_on_makes_the_plugin_stand_aside_with_a_warning():
    m, _ = _vector("nps_auv")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    captured = _warnings()
    try:
        m.opt.density = 1025.0
        for _ in range(3):
            mujoco.mj_step(m, d)
    finally:
        mujoco.set_mju_user_warning(None)
    said = [w for w in captured if "fluid model is on" in w]
    assert len(said) == 1, captured  # once per data, not every step
    captured = _warnings()
    try:
        m.opt.density = 0.0
        assert _hull_force(m, d) > 0  # forces back
        m.opt.density = 1025.0
        mujoco.mj_step(m, d, 3)
    finally:
        mujoco.set_mju_user_warning(None)
    assert sum("fluid model is on" in w for w in captured) == 1, captured  # said again: it is a new switch-off


def test_a_parameter_vector_edited_in_place_after_the_check_is_not_read():
    """``model.numeric_data`` is writable from Python: a strip count of 1e9 written after compiling is caught by
    the per-step check (before: a read far past the vector)."""
    m, _ = _vector("nps_auv")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    assert _hull_force(m, d) > 0
    adr = m.numeric_adr[m.numeric("hydro_kernel_params").id]
    captured = _warnings()
    try:
        m.numeric_data[adr + packed.HEALEY_N_STRIPS] = 1e9
        assert _hull_force(m, d) == 0.0
        mujoco.mj_step(m, d, 5)
    finally:
        mujoco.set_mju_user_warning(None)
    assert sum("the crossflow strip count must be an integer >= 2 and <= 1000" in w for w in captured) == 1, captured
    assert sum("was written after the model was checked and fails the check" in w for w in captured) == 1, captured


def test_values_written_after_the_check_are_checked_again_and_a_valid_edit_is_used():
    """Domain randomisation writes ``numeric_data``: a valid value is used at the next step, an invalid one
    (NaN, 1e300) is refused with the sentence a model file gets, and the forces come back once it is undone."""
    m, _ = _vector("nps_auv")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    at = m.numeric_adr[m.numeric("hydro_kernel_params").id] + packed.B
    buoyancy = float(m.numeric_data[at])
    assert _hull_force(m, d) == buoyancy
    captured = _warnings()
    try:
        for bad in (float("nan"), 1e300):
            m.numeric_data[at] = bad
            assert _hull_force(m, d) == 0.0
            mujoco.mj_step(m, d, 3)
        m.numeric_data[at] = 1.01 * buoyancy
        mujoco.mj_resetDataKeyframe(m, d, 0)  # at rest again: the buoyancy is the only force
        assert _hull_force(m, d) == 1.01 * buoyancy
    finally:
        mujoco.set_mju_user_warning(None)
    refusals = [w for w in captured if "the buoyancy B (N) must be a number > 0 and <= 1e+12" in w]
    assert len(refusals) == 2 and "entry 40 = nan" in refusals[0] and "= 1e+300" in refusals[1], captured
    assert all("<numeric> 'hydro_kernel_params'" in w for w in refusals), refusals


_STATE_ADDRESS_CHILD = """
import mujoco, numpy as np, auv_mujoco
from auv_mujoco import hydro
spec = auv_mujoco.load_spec("nps_auv"); hydro.add_plugin(spec); m = spec.compile(); d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, 0)
m.plugin_stateadr[0] = 10**9  # the array is writable: the plugin uses the address it checked at init
mujoco.mj_step(m, d, 5)
print(float(np.abs(d.qfrc_passive[:6]).max()))
mujoco.mj_resetData(m, d)  # MuJoCo points the reset at the edited address: bounded before the write
print("reset")
"""


def test_a_state_address_written_after_init_is_never_used():
    run = subprocess.run([sys.executable, "-c", _STATE_ADDRESS_CHILD], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    force, said = run.stdout.split()
    assert float(force) > 0 and said == "reset"


def test_a_data_stepped_with_another_model_that_fails_the_check_is_refused_with_a_warning():
    m, _ = _vector("nps_auv")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    other = copy.copy(m)
    adr = other.numeric_adr[other.numeric("hydro_kernel_params").id]
    other.numeric_data[adr + packed.B] = float("nan")  # same sizes: only the values fail
    captured = _warnings()
    try:
        assert _hull_force(other, d) == 0.0
    finally:
        mujoco.set_mju_user_warning(None)
    assert any("the buoyancy B (N) must be" in w for w in captured), captured
    assert any("stepped with a model that fails the check" in w for w in captured), captured
    assert _hull_force(m, d) > 0  # its own model again: checked again, forces back


_PICKLE_CHILD = """
import pickle, sys, mujoco, numpy as np
import auv_mujoco  # registers the plugin
d = pickle.loads(sys.stdin.buffer.read())
mujoco.mj_step(d.model, d, 50)
print(float(d.qpos[2]), float(np.abs(d.qfrc_passive[:6]).max()))
"""


def test_pickled_datas_get_their_own_block_here_and_in_another_process():
    """MuJoCo's bindings pickle plugin_data's words with the data: the plugin keeps only table indices there and
    checks them, so an unpickled data finds its own block (before the table: a double free at exit here)."""
    m, _ = _vector("nps_auv")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_step(m, d, 10)
    blob = pickle.dumps(d)
    twin = pickle.loads(blob)
    mujoco.mj_step(m, twin, 50)
    mujoco.mj_step(m, d, 50)
    assert np.array_equal(twin.qpos, d.qpos)
    h = hydro.attach(m, d)
    h.detach()  # d's own switch, not twin's (they shared one block before it was mended)
    assert _hull_force(m, d) == 0.0 and _hull_force(m, twin) > 0
    del twin
    out = subprocess.run([sys.executable, "-c", _PICKLE_CHILD], input=blob, capture_output=True, timeout=300)
    assert out.returncode == 0, out.stderr.decode()[-500:]
    z, force = map(float, out.stdout.split())
    assert abs(z - d.qpos[2]) < 1e-9 and force > 0
