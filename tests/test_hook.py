"""The MuJoCo hook: integrators, dm_control, several models, detach, leaks and bad input."""

import gc
import math
import re
import tracemalloc
import warnings
import weakref

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import hydro
from auv_mujoco.hydro.callback import handle as hook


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
    """Python memory after 1000 attach / step / detach cycles, measured after 1000 more: caches that earlier tests
    (rendering, above all) leave to fill give a one-off ~50 kB in the first window, a leak grows with the cycles."""
    m, d = _make()
    for _ in range(50):
        hydro.attach(m, d).detach()
    gc.collect()
    tracemalloc.start()

    def cycles(n):
        for _ in range(n):
            h = hydro.attach(m, d)
            mujoco.mj_step(m, d)
            h.detach()
        gc.collect()
        return tracemalloc.take_snapshot()

    first = cycles(1000)
    after = cycles(1000)
    tracemalloc.stop()
    growth = sum(s.size_diff for s in after.compare_to(first, "filename"))
    assert growth < 16 * 1024, growth  # 16 bytes a cycle
    assert m.opt.density == 1027


def test_a_dropped_handle_detaches_and_frees_its_data():
    """The registry holds handles weakly: dropping the last reference detaches (no gc pass needed)."""
    m = auv_mujoco.load_model("nps_auv")
    d1, d2 = mujoco.MjData(m), mujoco.MjData(m)
    h1, h2 = hydro.attach(m, d1), hydro.attach(m, d2)
    ref = weakref.ref(d1)
    gc.disable()
    try:
        del h1, d1
        assert ref() is None and len(hook._HANDLES) == 1
        assert m.opt.density == 0  # still used by d2
        del h2
        assert m.opt.density == 1025 and m.body_gravcomp.max() > 0
        assert mujoco.get_mjcb_passive() is None
    finally:
        gc.enable()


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


def test_data_of_another_model_is_refused():
    nps, eca = auv_mujoco.load_model("nps_auv"), auv_mujoco.load_model("eca_a9")
    with pytest.raises(ValueError, match=r"MjData was not made for this MjModel \(signature \d+ != \d+"):
        hydro.attach(nps, mujoco.MjData(eca))
    assert nps.opt.density == 1025  # untouched
    with hydro.attach(nps, mujoco.MjData(auv_mujoco.load_model("nps_auv"))) as h:  # same model compiled twice
        h.step()


_PASSIVE_NOOP = hook._PASSIVE(lambda m, d: None)


@pytest.mark.parametrize("other", [lambda m, d: None, _PASSIVE_NOOP], ids=["python", "ctypes"])
def test_a_replaced_passive_callback_makes_step_raise(other):
    m, d = _make()
    h = hydro.attach(m, d)
    h.step()
    t = d.time
    mujoco.set_mjcb_passive(other)
    try:
        with pytest.raises(RuntimeError, match="mjcb_passive callback of auv_mujoco.hydro was replaced"):
            h.step()
        assert d.time == t
        with pytest.raises(RuntimeError, match="another mjcb_passive"):
            hydro.attach(m, mujoco.MjData(m))
        h.detach()
        assert mujoco.get_mjcb_passive() is other  # not ours to clear
    finally:
        mujoco.set_mjcb_passive(None)
    with pytest.raises(RuntimeError, match="detached"):
        h.step()


def test_a_replaced_passive_callback_cannot_touch_the_task_physics():
    """Task scenes carry the compiled plugin: a foreign ``mjcb_passive`` neither removes their forces nor stops them.
    (On the Python path the replaced callback makes ``step`` raise, above.)"""
    from auv_mujoco import tasks

    if not hydro.available():
        pytest.skip("the compiled plugin is unavailable: task physics run the Python path")
    runs = []
    for foreign in (False, True):
        env = tasks.load("eca_a9", "posture", {"random": 0})
        env.reset()
        action = np.zeros(env.action_spec().shape)
        if foreign:
            mujoco.set_mjcb_passive(_PASSIVE_NOOP)
        try:
            for _ in range(20):
                env.step(action)
        finally:
            mujoco.set_mjcb_passive(None)
        runs.append(env.physics.data.qpos.copy())
        env.physics.free()
    assert np.array_equal(runs[0], runs[1])


def test_mujoco_warnings_are_surfaced():
    m, d = _make()
    with hydro.attach(m, d) as h:
        mujoco.mj_step(m, d)
        d.qvel[3] = 1e12  # MuJoCo flags the huge velocity, resets the state and warns
        with pytest.warns(hydro.MujocoWarning, match="BADQVEL"):
            for _ in range(h.WARNING_CHECK_INTERVAL + 1):
                mujoco.mj_step(m, d)


@pytest.mark.parametrize("kick", ["qvel", "force"])
def test_divergence_warning_gives_the_time_before_mujocos_reset(kick):
    m, d = _make()
    with hydro.attach(m, d) as h:
        h.step(37)
        t = d.time  # 0.37 s
        if kick == "qvel":  # checked at the start of the next step: the last time the hook saw is one step earlier
            d.qvel[3], name, t_seen = 1e12, "BADQVEL", t - m.opt.timestep
        else:  # a huge acceleration, checked after this step's forward pass at t
            d.xfrc_applied[h.body_id, 2], name, t_seen = 1e15, "BADQACC", t
        with pytest.warns(hydro.MujocoWarning, match=rf"{name} x1 by t={t_seen:.4f} s"):
            h.step()
        assert d.time < t  # MuJoCo did reset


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


def _spec_with(edit, vehicle="eca_a9"):
    spec = auv_mujoco.load_spec(vehicle)
    edit(spec)
    m = spec.compile()
    return m, mujoco.MjData(m)


@pytest.mark.parametrize("edit, message", [
    (lambda s: (setattr(s.numeric("hydro_added_mass"), "data", [1.0] * 35),
                setattr(s.numeric("hydro_added_mass"), "size", 35)), "'hydro_added_mass' has 35 values"),
    (lambda s: setattr(s.numeric("hydro_added_mass"), "data", list(range(36))), "hydro_added_mass' must be a sym"),
    (lambda s: setattr(s.numeric("hydro_rho"), "data", [math.nan]), "hydro_rho"),
    (lambda s: setattr(s.numeric("hydro_volume"), "data", [-1.0]), "hydro_volume"),
    (lambda s: s.delete(s.numeric("hydro_fin_area")), "hydro_fin_area"),
    (lambda s: setattr(s.text("hydro_model"), "data", "nope"), "unknown hydro_model 'nope'"),
    (lambda s: setattr(s.text("hydro_controls"), "data", "fin0 fin1 fin2 finX thruster"), "finX"),
])
def test_malformed_parameters_name_the_problem(edit, message):
    m, d = _spec_with(edit)
    with pytest.raises(hydro.ParameterError, match=message):
        hydro.attach(m, d)


def _set_numeric(name, value, index=None):
    """Spec edit: ``<numeric name>`` = ``[value]``, or its entry ``index`` = ``value``."""
    def edit(spec):
        n = spec.numeric(name)
        data = [value] if index is None else [value if i == index else x for i, x in enumerate(n.data)]
        n.data = data
    return edit


@pytest.mark.parametrize("vehicle, name, value, allowed", [
    ("eca_a9", "hydro_fin_lift_slope", -13.98, "a number > 0 and <= 1e+12"),
    ("eca_a9", "hydro_fin_lift_slope", 0.0, "a number > 0 and <= 1e+12"),
    ("eca_a9", "hydro_rotor_constant", -4.9e-5, "a number > 0 and <= 1e+12"),
    ("eca_a9", "hydro_fin_stall_angle", 2.0, "a number > 0 and <= 1.5708"),
    ("nps_auv", "hydro_crossflow_strips", 1e8, "an integer >= 2 and <= 1000"),  # hung building 1e8 strips
    ("nps_auv", "hydro_crossflow_strips", 1.0, "an integer >= 2 and <= 1000"),
    ("nps_auv", "hydro_crossflow_strips", 10.5, "an integer >= 2 and <= 1000"),
    ("nps_auv", "hydro_Cd0", -0.00385, "a number > 0 and <= 1e+12"),
    ("nps_auv", "hydro_prop_speed_ratio", -0.012, "a number > 0 and <= 1e+12"),
    ("nps_auv", "hydro_Ct_coeff", 0.0, "a number > 0 and <= 1e+12"),  # divides by sqrt(1 + Ct) - 1
    ("nps_auv", "hydro_Cdy", -0.5, "a number >= 0 and <= 1e+12"),
    ("nps_auv", "hydro_Cdz", -0.6, "a number >= 0 and <= 1e+12"),
    ("nps_auv", "hydro_crossflow_height", -0.53, "a number > 0 and <= 1e+12"),
    ("nps_auv", "hydro_crossflow_width", 0.0, "a number > 0 and <= 1e+12"),
])
def test_out_of_range_parameters_name_the_value_and_the_range(vehicle, name, value, allowed):
    m, d = _spec_with(_set_numeric(name, value), vehicle)
    with pytest.raises(hydro.ParameterError, match=re.escape(f"'{name}' must be {allowed}, got {value:.10g}")):
        hydro.attach(m, d)


def test_anti_damping_diagonal_is_refused_and_boundary_values_are_accepted():
    m, d = _spec_with(_set_numeric("hydro_damping_forward_speed", 8.0, index=0))
    with pytest.raises(hydro.ParameterError, match=r"'hydro_damping_forward_speed' must have a diagonal <= 0"):
        hydro.attach(m, d)
    for vehicle, name, value in [("eca_a9", "hydro_fin_stall_angle", math.pi / 2), ("nps_auv", "hydro_Cdy", 0.0),
                                 ("nps_auv", "hydro_crossflow_strips", 2.0),
                                 ("nps_auv", "hydro_crossflow_strips", 1000.0)]:
        m, d = _spec_with(_set_numeric(name, value), vehicle)
        hydro.attach(m, d).detach()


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


@pytest.mark.parametrize("reference", [True, False], ids=["plant", "kernels"])
@pytest.mark.parametrize("vehicle", ["eca_a9", "nps_auv"])
def test_the_hot_path_relative_velocity_is_the_reference_one(vehicle, reference):
    """Both evaluators' unrolled ``nu_r`` (FRD) is ``fossen.body_velocity``'s: the plant's as ``tau`` receives it, the
    kernels' as their scratch holds it after the evaluation."""
    from auv_mujoco.hydro.model import fossen

    m, d = _make(vehicle)
    d.qvel[3:6] = [0.05, -0.1, 0.2]
    with hydro.attach(m, d, hydro.OceanCurrent(mean=(0.3, -0.2, 0.05)), reference=reference) as h:
        assert h.evaluator == ("plant" if reference else "kernels")
        mujoco.mj_forward(m, d)
        seen = []
        if reference:
            tau = h.plant.tau
            h.plant.tau = lambda nu_r, *args: seen.append(nu_r) or tau(nu_r, *args)
        expected = fossen.flu_to_frd(h.body_velocity_relative())
        mujoco.mj_forward(m, d)
        if reference:
            del h.plant.tau
        else:
            seen.append(h._evaluate._work[:6].copy())
        assert np.allclose(seen[-1], expected, rtol=0, atol=1e-12)
        R = d.xmat[h.body_id].reshape(3, 3)
        assert np.array_equal(h.body_velocity(), np.r_[R.T @ d.qvel[:3], d.qvel[3:6]])
