"""The MuJoCo hook: integrators, dm_control, several models, detach, leaks and bad input."""

import gc
import math
import tracemalloc
import warnings

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import hydro
from auv_mujoco.hydro import hook


def _make(vehicle="eca_a9"):
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0] = 1.5 if vehicle == "eca_a9" else 1.2
    d.ctrl[:] = [0.02, -0.01, 0.015, 0.0, 808.0] if vehicle == "eca_a9" else [0.05, 0.03, 0.0, 0.0, 1000.0]
    return m, d


def _steps(m, d, n):
    for _ in range(n):
        mujoco.mj_step(m, d)
    return d.qpos.copy()


@pytest.fixture(autouse=True)
def _no_handles_left():
    yield
    assert not hook._HANDLES and not hook._MODELS
    assert mujoco.get_mjcb_passive() is None


def test_attach_changes_dynamics_and_detach_restores_plain_mujoco():
    m, d = _make()
    plain = _steps(*_make(), 200)
    saved = (m.opt.density, m.opt.viscosity, m.body_gravcomp.copy(), m.actuator_gainprm.copy())
    h = hydro.attach(m, d)
    assert m.opt.density == 0 and m.body_gravcomp.max() == 0 and m.actuator_gainprm[4, 0] == 0
    with_plugin = _steps(m, d, 200)
    h.detach()
    assert not np.allclose(plain, with_plugin, atol=1e-3)
    assert (m.opt.density, m.opt.viscosity) == saved[:2]
    assert np.array_equal(m.body_gravcomp, saved[2]) and np.array_equal(m.actuator_gainprm, saved[3])
    m2, d2 = _make()
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0], d.ctrl[:] = d2.qvel[0], d2.ctrl
    assert np.allclose(_steps(m, d, 200), plain, atol=1e-12)


def test_context_manager_and_double_attach():
    m, d = _make()
    with hydro.attach(m, d) as h:
        assert h.attached
        with pytest.raises(RuntimeError, match="already attached"):
            hydro.attach(m, d)
    assert not h.attached
    h.detach()  # idempotent


def test_several_models_in_one_process_get_their_own_forces():
    alone = {}
    for v in auv_mujoco.VEHICLES:
        m, d, h = _attached(v)
        alone[v] = _steps(m, d, 300)
        h.detach()
    pairs = {v: _attached(v) for v in auv_mujoco.VEHICLES}
    for _ in range(300):
        for m, d, _h in pairs.values():
            mujoco.mj_step(m, d)
    for v, (_m, d, h) in pairs.items():
        assert np.allclose(d.qpos, alone[v], atol=1e-12)
        h.detach()


def test_two_datas_share_one_model():
    m = auv_mujoco.load_model("nps_auv")
    d1, d2 = mujoco.MjData(m), mujoco.MjData(m)
    h1, h2 = hydro.attach(m, d1), hydro.attach(m, d2)
    h1.detach()
    assert m.opt.density == 0  # still used by d2
    h2.detach()
    assert m.opt.density == 1025


def _attached(v):
    m, d = _make(v)
    return m, d, hydro.attach(m, d)


def test_dm_control_physics_matches_mj_step():
    from dm_control import mujoco as dm_mujoco

    physics = dm_mujoco.Physics.from_xml_path(str(auv_mujoco.model_path("nps_auv")))
    m, d = physics.model.ptr, physics.data.ptr
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0], d.ctrl[:] = 1.2, [0.05, 0.03, 0.0, 0.0, 1000.0]
    with hydro.attach(m, d):
        physics.forward()  # dm_control's step runs mj_step2 first: it needs an up-to-date (augmented) M
        for _ in range(300):
            physics.step()
        dm_qpos = physics.data.qpos.copy()
    m2, d2, h2 = _attached("nps_auv")
    ref = _steps(m2, d2, 300)
    h2.detach()
    assert np.allclose(dm_qpos, ref, atol=1e-9)


def test_thousand_attach_detach_cycles_leak_nothing():
    m, d = _make()
    for _ in range(50):
        hydro.attach(m, d).detach()
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for _ in range(1000):
        h = hydro.attach(m, d)
        mujoco.mj_step(m, d)
        h.detach()
    gc.collect()
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    growth = sum(s.size_diff for s in after.compare_to(before, "filename"))
    assert growth < 64 * 1024, growth
    assert m.opt.density == 1027


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_control_raises_before_stepping(bad):
    m, d = _make()
    with hydro.attach(m, d) as h:
        h.step()
        t, qpos = d.time, d.qpos.copy()
        d.ctrl[2] = bad
        with pytest.raises(ValueError, match="fin2"):
            h.step()
        assert d.time == t and np.array_equal(d.qpos, qpos)
        # Plain mj_step: MuJoCo zeroes a NaN control and warns (the warning is surfaced) and clamps an infinite
        # one to ctrlrange; either way the state stays finite.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for _ in range(h.WARNING_CHECK_INTERVAL + 1):
                mujoco.mj_step(m, d)
        assert any("BADCTRL" in str(w.message) for w in caught) == math.isnan(bad)
        assert np.all(np.isfinite(d.qpos))


def test_model_compilation_while_attached():
    """MuJoCo runs the callback on the temporary data of every compilation; that must be harmless."""
    m, d, h = _attached("eca_a9")
    other = auv_mujoco.load_model("nps_auv")
    assert other.nbody > 0
    h.detach()


def test_foreign_passive_callback_is_refused_untouched():
    m, d = _make()
    mujoco.set_mjcb_passive(lambda *_: None)
    try:
        with pytest.raises(RuntimeError, match="another mjcb_passive"):
            hydro.attach(m, d)
        assert m.opt.density == 1027
    finally:
        mujoco.set_mjcb_passive(None)


def test_mujoco_warnings_are_surfaced():
    m, d = _make()
    with hydro.attach(m, d) as h:
        mujoco.mj_step(m, d)
        d.qvel[3] = 1e12  # MuJoCo flags the huge velocity, resets the state and warns
        with pytest.warns(hydro.MujocoWarning, match="BADQVEL"):
            for _ in range(h.WARNING_CHECK_INTERVAL + 1):
                mujoco.mj_step(m, d)


def test_random_controls_for_60_s_are_finite_and_warning_free():
    for v in auv_mujoco.VEHICLES:
        m, d, h = _attached(v)
        rng = np.random.default_rng(0)
        lo, hi = m.actuator_ctrlrange.T
        with warnings.catch_warnings():
            warnings.simplefilter("error", hydro.MujocoWarning)
            for k in range(int(60 / m.opt.timestep)):
                if k % int(1 / m.opt.timestep) == 0:
                    d.ctrl[:] = rng.uniform(lo, hi)
                mujoco.mj_step(m, d)
            h.detach()
        assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
        assert all(w.number == 0 for w in d.warning)


def _spec_with(edit):
    spec = auv_mujoco.load_spec("eca_a9")
    edit(spec)
    m = spec.compile()
    return m, mujoco.MjData(m)


@pytest.mark.parametrize("edit, message", [
    (lambda s: (setattr(s.numeric("hydro/added_mass"), "data", [1.0] * 35),
                setattr(s.numeric("hydro/added_mass"), "size", 35)), "'hydro/added_mass' has 35 values"),
    (lambda s: setattr(s.numeric("hydro/added_mass"), "data", list(range(36))), "hydro/added_mass' must be a sym"),
    (lambda s: setattr(s.numeric("hydro/rho"), "data", [math.nan]), "hydro/rho"),
    (lambda s: setattr(s.numeric("hydro/volume"), "data", [-1.0]), "hydro/volume"),
    (lambda s: s.delete(s.numeric("hydro/fin_area")), "hydro/fin_area"),
    (lambda s: setattr(s.text("hydro/model"), "data", "nope"), "unknown hydro/model 'nope'"),
    (lambda s: setattr(s.text("hydro/controls"), "data", "fin0 fin1 fin2 finX thruster"), "finX"),
])
def test_malformed_parameters_name_the_problem(edit, message):
    m, d = _spec_with(edit)
    with pytest.raises(hydro.ParameterError, match=message):
        hydro.attach(m, d)


def test_unknown_vehicle_lists_valid_names():
    with pytest.raises(ValueError, match="eca_a9, nps_auv"):
        auv_mujoco.load_model("remus")


def test_current_is_written_to_wind_and_relative_velocity_uses_it():
    m, d = _make()
    d.qvel[:] = 0
    with hydro.attach(m, d, hydro.OceanCurrent(mean=(0.4, -0.1, 0.0))) as h:
        mujoco.mj_forward(m, d)
        assert np.allclose(m.opt.wind, [0.4, -0.1, 0.0])
        assert np.allclose(h.body_velocity_relative()[:3], [-0.4, 0.1, 0.0])
    assert np.allclose(m.opt.wind, 0)
