"""Implicit damping (``Plant.damping_diagonal`` in the mass matrix) and the NPS AUV's MSS rigid-body form."""

import math

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import hydro, vehicles
from auv_mujoco.hydro.callback import damping as callback_damping
from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.params import ParameterError
from auv_mujoco.hydro.plugin import damping as damping_kernels
from auv_mujoco.hydro.plugin import tau as kernels
from benchmarks.stability_sweep import TOP_SPEED, stress_run
from tests.test_kernels import PLANTS, RANGES, SEEDS, _states


def _mss_plant():
    model = vehicles.load_model("nps_auv", rigid_body_form="mss")
    return hydro.build_plant(model, 1)[0]


@pytest.mark.parametrize("vehicle", sorted(PLANTS))
def test_damping_kernel_matches_plant(vehicle):
    plant = PLANTS[vehicle]
    params = packed.pack(plant)
    nu, _, act, _ = _states(np.random.default_rng(SEEDS[vehicle]), 1200, len(plant.controls), *RANGES[vehicle])
    out = np.empty(6)
    for k in range(len(nu)):
        damping_kernels.damping(params, nu[k], act[k], out)
        want = plant.damping_diagonal(nu[k].tolist(), act[k].tolist())
        assert min(want) >= 0.0
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12)


def test_the_damping_bound_is_above_the_diagonal_everywhere():
    """The callback skips the ECA A9's costly diagonal where its cheap bound says no axis is near stiff: exact only if
    the bound is above every entry, in every state (stalled and folded fins, turns, reverse, rest)."""
    plant = PLANTS["eca_a9"]
    nu, _, act, _ = _states(np.random.default_rng(7), 20000, len(plant.controls), *RANGES["eca_a9"])
    nu[-2000:, :3] *= 5.0  # beyond the top speed
    bound = np.array([plant.damping_bound(n.tolist()) for n in nu])
    diag = np.array([plant.damping_diagonal(n.tolist(), a.tolist()) for n, a in zip(nu, act)])
    assert np.all(bound >= diag), np.argwhere(bound < diag)[:5]
    rng = np.random.default_rng(8)  # straight running, small deflections: the roll (the stiff axis) bound is close
    for _ in range(200):
        cruise = [rng.uniform(0.5, 3.7), *rng.normal(0, 0.02, 5)]
        fins = [*rng.uniform(-0.1, 0.1, 4), 800.0]
        assert plant.damping_bound(cruise)[3] <= 1.2 * plant.damping_diagonal(cruise, fins)[3]
    assert not hasattr(PLANTS["nps_auv"], "damping_bound")  # the Healey diagonal is cheap itself


# Largest |estimate / finite difference - 1| per axis measured over 200 such states, then the tolerance used:
# NPS 0.08 0.15 0.07 0.11 0.07 0.12 (crossflow and epsilon terms stay explicit); ECA 0.70 in surge (the deflected
# fins' lift tilts forward, a slight negative surge damping the estimate leaves out), else <= 0.04.
JACOBIAN_RTOL = {"nps_auv": [0.25] * 6, "eca_a9": [1.0, 0.08, 0.08, 0.08, 0.08, 0.08]}


@pytest.mark.parametrize("vehicle", sorted(PLANTS))
def test_damping_diagonal_estimates_the_jacobian(vehicle):
    """Against central differences of ``tau_hydro`` at cruise-like states (0.5-9 m/s, small angles and
    deflections): a wrong sign, a missing factor 2 or a dropped fin term fails."""
    plant = PLANTS[vehicle]
    rng = np.random.default_rng(7)
    for _ in range(40):
        nu = np.array([rng.uniform(0.5, 9.0), *rng.normal(0.0, 0.05, 5)])
        act = [*rng.normal(0.0, 0.05, 4), 1000.0]
        est = np.array(plant.damping_diagonal(nu, act))
        fd = np.empty(6)
        for i in range(6):
            e = np.zeros(6)
            e[i] = 1e-6 * max(1.0, abs(nu[i]))
            fd[i] = -(plant.tau_hydro(nu + e, act)[i] - plant.tau_hydro(nu - e, act)[i]) / (2 * e[i])
        assert np.all(fd > 0)
        assert np.all(np.abs(est / fd - 1.0) <= JACOBIAN_RTOL[vehicle]), (est, fd)


def test_mss_form_kernel_matches_plant():
    plant = _mss_plant()
    params = packed.pack(plant)
    nu, down, act, dVc = _states(np.random.default_rng(5), 600, 5, *RANGES["nps_auv"])
    out = np.empty(6)
    for k in range(len(nu)):
        kernels.tau(params, nu[k], down[k], act[k], dVc[k], out)
        want = plant.tau(nu[k].tolist(), down[k].tolist(), act[k].tolist(), dVc[k].tolist())
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-9)


def test_mss_form_adds_twice_the_heave_coriolis_term():
    """MSS's heave term, m (v p - u q + x_G p r + y_G q r - z_G (p^2 + q^2)), replaces the standard one (its
    negative): the difference is twice it, with m = 5443 kg and z_G = 0.061 m from the model's mass properties."""
    std, mss = PLANTS["nps_auv"], _mss_plant()
    nu = [1.5, 0.1, 0.05, 0.02, -0.03, 0.01]
    act = [0.0, 0.0, 0.0, 0.0, 1000.0]
    u, v, w, p, q, r = nu
    m, zg = 53400 / 9.81, 0.061
    diff = np.subtract(mss.tau_hydro(nu, act), std.tau_hydro(nu, act))
    np.testing.assert_allclose(diff[2], 2 * m * (v * p - u * q - zg * (p * p + q * q)), rtol=1e-5)
    assert np.all(diff[[0, 1, 3, 4, 5]] == 0.0)


def test_rigid_body_form_errors():
    with pytest.raises(ValueError, match="Healey-Lienard"):
        vehicles.load_model("eca_a9", rigid_body_form="mss")
    with pytest.raises(ValueError, match="unknown rigid_body_form 'msss'"):
        vehicles.load_spec("nps_auv", rigid_body_form="msss")
    spec = vehicles.load_spec("nps_auv")
    spec.add_text(name="hydro_rigid_body_form", data="newton")
    model = spec.compile()
    with pytest.raises(ParameterError, match="hydro_rigid_body_form' is 'newton'; valid: standard, mss"):
        hydro.attach(model, mujoco.MjData(model))


@pytest.mark.parametrize("vehicle", sorted(TOP_SPEED))
@pytest.mark.parametrize("compiled", [True, False], ids=["plugin", "python"])
def test_stable_at_three_times_top_speed_in_a_two_metre_current(vehicle, compiled):
    if compiled and not hydro.available():
        pytest.skip("the compiled plugin is unavailable here")
    stable, t = stress_run(vehicle, 3.0, compiled=compiled)
    assert stable, f"{vehicle} diverged at t = {t:.2f} s"


def test_explicit_damping_diverges_where_the_implicit_term_holds(monkeypatch):
    """The same ECA A9 run with the damping explicit on the Python path (as before) diverges within a second;
    measured: BADQACC at 0.06-0.11 s from 2.5x top speed on (benchmarks/stability.json)."""
    monkeypatch.setattr(callback_damping, "IMPLICIT_DAMPING", False)
    stable, t = stress_run("eca_a9", 3.0, seconds=2.0, compiled=False)
    assert not stable and t < 1.0


def test_cruise_keeps_the_explicit_damping():
    """Below the stiffness IMPLICIT_FROM nothing changes: at 3 m/s (ECA roll x = 0.83) the implicit integrators'
    qacc is the explicit plant's, bit for bit, so results validated before stay."""
    model = auv_mujoco.load_model("eca_a9")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    data.qvel[:3] = data.xmat[1].reshape(3, 3) @ [3.0, 0.1, 0.0]
    data.qvel[3:6] = [1.0, 0.1, 0.2]
    with hydro.attach(model, data):
        mujoco.mj_forward(model, data)
        acc = data.qacc.copy()
        callback_damping.IMPLICIT_DAMPING = False
        try:
            mujoco.mj_forward(model, data)
        finally:
            callback_damping.IMPLICIT_DAMPING = True
        np.testing.assert_array_equal(data.qacc, acc)


def test_implicit_weight():
    from auv_mujoco.hydro.model.plant import IMPLICIT_FROM, IMPLICIT_FULL, IMPLICIT_THETA, implicit_weight
    assert implicit_weight(0.0) == implicit_weight(IMPLICIT_FROM) == implicit_weight(math.nan) == 0.0
    assert implicit_weight(IMPLICIT_FULL) == implicit_weight(1e9) == IMPLICIT_THETA
    xs = np.linspace(0.01, 50.0, 5000)
    w = np.array([implicit_weight(x) for x in xs])
    assert np.all(np.diff(w) >= 0)
    assert np.all(np.abs(1.0 - xs / (1.0 + w * xs)) < 1.0)  # a linear decay's step factor: stable at every x


def test_rk4_keeps_the_explicit_plant():
    """RK4's stages must see the true acceleration: with RK4 the mass matrix gets only ``M_A``, so ``qacc`` of
    ``mj_forward`` equals the Python plant's explicit force balance whatever the damping."""
    model = auv_mujoco.load_model("eca_a9")
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    data.qvel[:3] = data.xmat[1].reshape(3, 3) @ [8.0, 0.0, 0.0]  # roll stiffness x = 2.2 at 10 ms: fully implicit
    data.qvel[3] = 1.0  # rolling: the fast, stiff roll damping
    with hydro.attach(model, data):
        mujoco.mj_forward(model, data)
        acc_rk4 = data.qacc.copy()
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        mujoco.mj_forward(model, data)
        acc_implicit = data.qacc.copy()
    # the implicit step's roll acceleration is damped: |a_implicit| < |a_rk4| by the factor 1 / (1 + theta x)
    assert abs(acc_implicit[3]) < 0.9 * abs(acc_rk4[3])
    assert math.copysign(1, acc_implicit[3]) == math.copysign(1, acc_rk4[3])


def _stiff_trajectory(compiled: bool, seconds: float = 3.0):
    spec = vehicles.load_spec("eca_a9")
    model = hydro.compile_spec(spec) if compiled else spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    v_c = np.array([0.3, -0.2, 0.0])
    data.qvel[:3] = data.xmat[1].reshape(3, 3) @ [2.5 * TOP_SPEED["eca_a9"], 0.2, 0.1] + v_c
    data.qvel[3:6] = [0.5, 0.1, -0.1]
    out = []
    with hydro.attach(model, data, hydro.OceanCurrent(mean=tuple(v_c))) as h:
        data.ctrl[:] = vehicles.eca_fins(roll=0.02, yaw=0.1, pitch=0.05) + [1500.0]
        for _ in range(int(round(seconds / model.opt.timestep / 100))):
            with h.stepping(100):
                mujoco.mj_step(model, data, 100)
            out.append(np.concatenate([data.qpos[:7], data.qvel[:6]]))
    return np.array(out)


def test_stiff_regime_plugin_matches_python_path():
    """At 2.5x top speed (roll stiffness 2.6: fully implicit, the blend crossed on the way down) the compiled plugin
    and the Python path agree as they do at cruise (tests/test_plugin.py: 1e-9); measured 1.1e-15."""
    if not hydro.available():
        pytest.skip("the compiled plugin is unavailable here")
    a, b = _stiff_trajectory(True), _stiff_trajectory(False)
    scale = np.maximum(1.0, np.abs(b).max(axis=0))
    rel = (np.abs(a - b) / scale).max()
    assert rel <= 1e-9, rel
