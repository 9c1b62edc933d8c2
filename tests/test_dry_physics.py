"""No silent dry physics: an ``MjData`` of a model whose hydrodynamics are the Python callback, stepped without a
handle of its own (``mujoco.rollout``, ``copy.copy``, a new ``MjData``), warns naming the cause and the remedy; the
plugin model of ``hydro.plugin_model`` gives every one of them the forces."""

import copy
import warnings

import mujoco
import numpy as np
import pytest
from mujoco import rollout

import auv_mujoco
from auv_mujoco import hydro

CTRL = [0.1, 0.05, -0.05, -0.05, 1300.0]  # the NPS AUV's rudder, planes and propeller


def _started(m, d=None):
    d = mujoco.MjData(m) if d is None else d
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0] = 1.2
    d.ctrl[:] = CTRL
    return d


def _dry_warnings(step) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        step()
    return [str(w.message) for w in caught if issubclass(w.category, hydro.MujocoWarning) and "WITHOUT" in
            str(w.message)]


@pytest.fixture
def attached():
    m = auv_mujoco.load_model("nps_auv")
    d = _started(m)
    with hydro.attach(m, d) as h:
        yield m, d, h


def test_the_attached_data_steps_without_a_warning(attached):
    m, d, h = attached
    assert _dry_warnings(lambda: h.step(20)) == []


def test_a_copy_of_the_data_warns_that_it_steps_dry(attached):
    m, d, h = attached
    other = copy.copy(d)
    found = _dry_warnings(lambda: mujoco.mj_step(m, other, 5))
    assert len(found) == 1 and "copy.copy" in found[0] and "hydro.plugin_model" in found[0], found
    assert _dry_warnings(lambda: mujoco.mj_step(m, other, 5)) == []  # once per data, not per step


def test_a_new_data_of_the_model_warns_that_it_steps_dry(attached):
    m, d, h = attached
    fresh = _started(m)
    found = _dry_warnings(lambda: mujoco.mj_step(m, fresh, 5))
    assert len(found) == 1 and "hydro.attach(model, data)" in found[0], found
    assert _dry_warnings(lambda: h.step(5)) == []  # the attached data is still served, silently


def test_rollout_of_the_model_warns_that_it_steps_dry(attached):
    m, d, h = attached
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, _started(m), x0, kind)
    found = _dry_warnings(lambda: rollout.rollout(m, mujoco.MjData(m), x0, np.tile(CTRL, (10, 1))))
    assert found and "mujoco.rollout" in found[0], found


def test_after_detach_other_data_steps_plain_mujoco_silently():
    m = auv_mujoco.load_model("nps_auv")
    d = _started(m)
    hydro.attach(m, d).detach()
    assert _dry_warnings(lambda: mujoco.mj_step(m, _started(m), 5)) == []


def test_load_model_with_the_plugin_gives_rollout_and_copies_the_forces():
    if not hydro.available():
        pytest.skip("the compiled plugin is unavailable here")
    m = hydro.plugin_model("nps_auv")
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, _started(m), x0, kind)
    ref = _started(m)
    with hydro.attach(m, ref) as h:
        assert type(h).__name__ == "PluginHydrodynamics"
        h.step(500)
    other = copy.copy(_started(m))
    assert _dry_warnings(lambda: mujoco.mj_step(m, other, 500)) == []
    np.testing.assert_array_equal(other.qpos, ref.qpos)
    states, _ = rollout.rollout(m, mujoco.MjData(m), x0, np.tile(CTRL, (500, 1)))
    np.testing.assert_array_equal(states[0, -1, 1:1 + m.nq], ref.qpos)
    plain = auv_mujoco.load_model("nps_auv")
    dry = _started(plain)
    mujoco.mj_step(plain, dry, 500)
    assert np.abs(dry.qpos - ref.qpos).max() > 0.4  # plain MuJoCo's 10 s (its fluid model): another motion


def test_attach_says_which_engine_computes_the_forces():
    plain = auv_mujoco.load_model("nps_auv")
    with hydro.attach(plain, mujoco.MjData(plain)) as h:
        assert h.ENGINE == "callback"
    if hydro.available():
        m = hydro.plugin_model("nps_auv")
        with hydro.attach(m, mujoco.MjData(m)) as h:
            assert h.ENGINE == "plugin"
