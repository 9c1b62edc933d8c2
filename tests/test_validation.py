"""MuJoCo + plugin against the independent solve_ivp reference, and the analytic checks."""

import math

import mujoco
import numpy as np
import pytest
from scipy.linalg import eig

import auv_mujoco
from auv_mujoco import hydro, validation
from tests.reference.fossen_reference import energy, simulate

MANOEUVRES = [(v, m) for v in auv_mujoco.VEHICLES for m in validation.manoeuvres(v)]


def _compare(vehicle, man, **run_kwargs):
    t, qpos, _ = validation.run(vehicle, man, **run_kwargs)
    ref = simulate(vehicle, man.seconds, lambda s: np.asarray(man.ctrl, dtype=float), pos0=qpos[0, :3],
                   quat0=qpos[0, 3:7], nu0=man.nu0, current_world=man.current, t_eval=t)
    distance = np.sum(np.linalg.norm(np.diff(ref["pos"], axis=0), axis=1))
    pos_err = np.linalg.norm(qpos[:, :3] - ref["pos"], axis=1).max()
    dots = np.clip(np.abs(np.sum(qpos[:, 3:7] * ref["quat"], axis=1)), 0, 1)
    att_err = np.degrees(2 * np.arccos(dots)).max()
    return distance, pos_err, att_err


@pytest.mark.parametrize("vehicle, man", MANOEUVRES, ids=[f"{v}-{m.name}" for v, m in MANOEUVRES])
def test_matches_reference_for_60_s(vehicle, man):
    """Default timestep and integrator: position error < 0.1 % of the distance run, attitude < 0.5 deg."""
    distance, pos_err, att_err = _compare(vehicle, man)
    assert distance > 20.0
    assert pos_err < 1e-3 * distance, (pos_err, distance)
    assert att_err < 0.5


@pytest.mark.parametrize("integrator", ["Euler", "RK4"])
def test_other_integrators_match_reference(integrator):
    man = validation.manoeuvres("nps_auv")[3]
    distance, pos_err, att_err = _compare("nps_auv", man,
                                          integrator=getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}"))
    assert pos_err < 1e-3 * distance and att_err < 0.5


@pytest.mark.parametrize("vehicle", list(auv_mujoco.VEHICLES))
def test_heave_acceleration_is_force_over_total_mass(vehicle):
    """mj_forward with an external vertical force F: acceleration from (M_RB + M_A) of the published data."""
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    with hydro.attach(m, d) as h:
        F = 500.0
        d.xfrc_applied[h.body_id, 2] = F
        mujoco.mj_forward(m, d)
        mass = m.body_subtreemass[h.body_id]
        net = F + h.plant.B - mass * 9.81
        if vehicle == "eca_a9":  # diagonal: F / (m + M_A33)
            assert d.qacc[2] == pytest.approx(net / (mass + 75.0), rel=1e-9)
        else:  # heave couples with pitch through Zqdot and the CoG offset; solve the 6x6 of the published data
            r_g = np.array([0, 0, -0.061])  # FLU
            M = np.zeros((6, 6))
            M[:3, :3] = mass * np.eye(3)
            I_o = np.array([[2038, -13.58, -13.58], [-13.58, 13587, 13.58], [-13.58, 13.58, 13587.0]])
            M[3:, 3:] = I_o
            S = np.array([[0, -r_g[2], r_g[1]], [r_g[2], 0, -r_g[0]], [-r_g[1], r_g[0], 0]])
            M[:3, 3:], M[3:, :3] = -mass * S, mass * S
            M += hydro.fossen.T6 @ h.plant.M_A @ hydro.fossen.T6
            tau = np.zeros(6)
            tau[2] = net
            # xfrc_applied acts at the hull body's own centre of mass (identity attitude: world = body axes)
            tau[3:] = np.cross(d.xipos[h.body_id] - d.xpos[h.body_id], [0, 0, F])
            # rtol: the MJCF inertials are rounded to 8 digits
            assert np.allclose(d.qacc[:6], np.linalg.solve(M, tau), rtol=1e-4, atol=1e-12)


@pytest.mark.parametrize("vehicle, tol", [("nps_auv", 0.005), ("eca_a9", 0.01)])
def test_steady_speed(vehicle, tol):
    rows = validation.steady_speed_rows(vehicle, commands=[validation.CRUISE[vehicle]])
    assert abs(rows[0]["rel_error"]) < tol


def test_neutral_vehicle_at_rest_holds_depth():
    man = validation.Manoeuvre("rest", [0, 0, 0, 0, 0], seconds=60.0)
    _, qpos, _ = validation.run("nps_auv", man)
    assert np.abs(qpos[:, 2] - qpos[0, 2]).max() < 0.01


def _period(t, x):
    s = np.sign(x - x.mean())
    idx = np.nonzero(np.diff(s) != 0)[0]
    crossings = t[idx] - (x[idx] - x.mean()) * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    return 2 * np.mean(np.diff(crossings))


def _tilt_run(vehicle, axis, angle, seconds, hold=0.0):
    """Free oscillation from a tilt at rest; ``hold`` (N, down) cancels a net buoyancy so the vehicle stays put."""
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.eye(3)[axis], angle)
    d.qpos[3:7] = q
    t, ang = [], []
    d.xfrc_applied[1, 2] = -hold
    with hydro.attach(m, d):
        for _ in range(int(seconds / m.opt.timestep)):
            mujoco.mj_step(m, d)
            R = d.xmat[1].reshape(3, 3)
            t.append(d.time)
            ang.append(math.atan2(R[2, 1], R[2, 2]) if axis == 0 else -math.asin(R[2, 0]))
    return np.array(t), np.array(ang)


def test_eca_righting_periods():
    """Small-angle roll and pitch at rest: T = 2 pi sqrt((I + M_A) / (B BG)), BG = 0.06 m.

    The 1.33 N net buoyancy is held so that the vehicle does not rise: rising couples pitch to heave through C_A.
    """
    B = 1027 * 9.81 * 0.06799987704121499
    for axis, inertia, secs in [(0, 0.6 + 0.4, 10.0), (1, 30.0 + 27.0, 60.0)]:
        t, ang = _tilt_run("eca_a9", axis, 0.02, secs, hold=B - 69.7 * 9.81)
        assert _period(t, ang) == pytest.approx(2 * math.pi * math.sqrt(inertia / (B * 0.06)), rel=0.01)


def test_nps_righting_periods():
    """Linearised (sway, roll) and (surge, heave, pitch) modes of M = M_RB + M_A with stiffness W zG."""
    h = hydro.build_plant(auv_mujoco.load_model("nps_auv"), 1)[0]
    m, zG = 53400 / 9.81, 0.061
    I_o = np.array([[2038, 13.58, 13.58], [13.58, 13587, 13.58], [13.58, 13.58, 13587.0]])  # FRD
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    S = np.array([[0, -zG, 0], [zG, 0, 0], [0, 0, 0]])
    M[:3, 3:], M[3:, :3], M[3:, 3:] = -m * S, m * S, I_o
    M += h.M_A
    G = np.zeros((6, 6))
    G[3, 3] = G[4, 4] = 53400 * zG
    w2 = eig(G, M, right=False).real
    periods = sorted(2 * math.pi / math.sqrt(x) for x in w2 if x > 1e-9)  # roll, pitch
    t, ang = _tilt_run("nps_auv", 0, 0.01, 40.0)
    assert _period(t, ang) == pytest.approx(periods[0], rel=0.01)
    t, ang = _tilt_run("nps_auv", 1, 0.01, 120.0)
    assert _period(t, ang) == pytest.approx(periods[1], rel=0.01)


@pytest.mark.parametrize("vehicle, seed", [("eca_a9", 0), ("eca_a9", 1), ("nps_auv", 0), ("nps_auv", 1)])
def test_energy_never_grows_without_thrust(vehicle, seed):
    """KE + PE (with added mass) is non-increasing for 300 s from random velocities, zero controls.

    NPS: the Healey derivatives are defined for forward motion (Yv u v etc. add energy when u < 0), so u >= 0.
    """
    rng = np.random.default_rng(seed)
    nu0 = rng.normal(0, 1, 6) * [1.0, 0.3, 0.3, 0.3, 0.1, 0.1]
    nu0[0] = abs(nu0[0]) + 0.5
    man = validation.Manoeuvre("coast", [0, 0, 0, 0, 0], seconds=300.0, nu0=list(nu0))
    _, qpos, nu = validation.run(vehicle, man)
    E = energy(vehicle, qpos[:, :3], qpos[:, 3:7], nu)
    assert np.all(np.diff(E) <= 1e-7 * abs(E[0]) + 1e-9), np.diff(E).max()
    assert E[-1] < E[0]
