"""MuJoCo + plugin against the independent solve_ivp reference and the literal transcriptions
(``auv_mujoco.references``), the ITTC metrics on trajectories with known answers, ``auv-mujoco validate``."""

import ast
import importlib
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.linalg import eig

import auv_mujoco
from auv_mujoco import cli, hydro, validation
from auv_mujoco.hydro.model import fossen
from auv_mujoco.references import mss_npsauv
from auv_mujoco.validation import ittc, table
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
            M += fossen.T6 @ h.plant.M_A @ fossen.T6
            tau = np.zeros(6)
            tau[2] = net
            # xfrc_applied acts at the hull body's own centre of mass (identity attitude: world = body axes)
            tau[3:] = np.cross(d.xipos[h.body_id] - d.xpos[h.body_id], [0, 0, F])
            # rtol: the MJCF inertials are rounded to 8 digits
            assert np.allclose(d.qacc[:6], np.linalg.solve(M, tau), rtol=1e-4, atol=1e-12)


@pytest.mark.parametrize("vehicle, n, ref_cmd, u_ref, seconds", [
    ("nps_auv", 1000.0, [0, 0, 0, 0, 1000.0], 0.012 * 1000 * 2 * math.pi / 60, 300.0),  # MSS: u = 0.012 n (rad/s)
    ("eca_a9", 808.0, [0, 0, 0, 0, -808.0], math.sqrt(0.000049 * 808.0**2 / 8.0), 30.0),  # k_T w^2 = 8 u^2
])
def test_steady_speed_matches_the_reference(vehicle, n, ref_cmd, u_ref, seconds):
    """From 1 m/s (not the answer): our speed at the end (7 surge time constants) is the transcription's at the same
    time, and both are the published steady speed (MSS's 0.012 n; UUV Simulator's thrust against 8 u|u|)."""
    ours = validation.trajectory(vehicle, lambda t, eta, nu: [0, 0, 0, 0, n], seconds=seconds, nu0=[1, 0, 0, 0, 0, 0])
    ref_mod = importlib.import_module(f"auv_mujoco.references.{table.SETUPS[vehicle].reference}")
    ref = ref_mod.simulate(lambda t, eta, nu: ref_cmd, seconds=seconds, dt=0.05, nu0=[1, 0, 0, 0, 0, 0],
                           options=table.SETUPS[vehicle].forms["standard"].options)
    assert ours["nu"][-1, 0] == pytest.approx(ref["nu"][-1, 0], rel=1e-5)
    assert ref["nu"][-1, 0] == pytest.approx(u_ref, rel=1e-3)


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


# ---- the literal references -------------------------------------------------------------------------------------
REFERENCE_FILES = sorted((Path(auv_mujoco.__file__).parent / "references").glob("*.py"))


@pytest.mark.parametrize("path", REFERENCE_FILES, ids=lambda p: p.name)
def test_references_import_nothing_from_the_plant(path):
    """A reference shares no code with what it checks: no ``auv_mujoco`` import outside ``auv_mujoco.references``."""
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = ["auv_mujoco.references"] if node.level == 1 else [node.module or ""]
            if node.level > 1:
                names = ["auv_mujoco (relative, above references)"]
        else:
            continue
        bad += [n for n in names if n.split(".")[0] == "auv_mujoco" and not n.startswith("auv_mujoco.references")]
    assert len(REFERENCE_FILES) >= 3 and not bad, bad


def test_mss_steady_speed_is_0_012_n():
    """MSS's propulsion balances drag at u = 0.012 n (n rad/s): the transcription's straight run at 1500 rpm."""
    res = mss_npsauv.simulate(lambda t, eta, nu: [0, 0, 0, 0, 1500.0], seconds=400.0, dt=0.05, nu0=[0.5, 0, 0, 0, 0, 0])
    assert res["nu"][-1, 0] == pytest.approx(0.012 * 1500 * 2 * math.pi / 60, rel=1e-4)
    assert np.abs(res["nu"][-1, 1:]).max() < 1e-6  # straight and level


def test_mss_added_mass_is_the_published_one():
    """``M_A = r3 Tinv MA' Tinv``: the diagonal the model README lists (kg, kg m^2, kg m^2/rad)."""
    assert np.diag(mss_npsauv.MA) == pytest.approx([579.9, 4196.5, 18311.9, 2143.3, 36435.3, 7287.1], abs=0.1)


def test_mss_bad_input_is_named():
    with pytest.raises(ValueError, match="unknown option 'heave'"):
        mss_npsauv.simulate(lambda t, eta, nu: [0] * 5, seconds=1, dt=0.05, nu0=[1, 0, 0, 0, 0, 0],
                            options={"heave": "mss"})
    with pytest.raises(ValueError, match="heave_rigid_body = 'up'"):
        mss_npsauv.check_options({"heave_rigid_body": "up"})
    with pytest.raises(ValueError, match="5 finite numbers"):
        mss_npsauv.simulate(lambda t, eta, nu: [0] * 4, seconds=1, dt=0.05, nu0=[1, 0, 0, 0, 0, 0])


def test_mss_heave_option_is_the_only_rigid_body_change_in_the_vertical_plane():
    """In a dive (p, r ~ 0: only the products of inertia couple roll and yaw in) the heave rigid-body term moves the
    answer by centidegrees and metres, the pitch one by less than a micrometre."""
    cmd = lambda t, eta, nu: [0, 0.05 if t >= 5 else 0, 0, 0, 1000.0]  # noqa: E731
    runs = {k: mss_npsauv.simulate(cmd, seconds=25.0, dt=0.05, nu0=[1.2566, 0, 0, 0, 0, 0], options=o)["eta"][-1]
            for k, o in {"mss": {}, "pitch": {"pitch_rigid_body": "standard"},
                         "heave": {"heave_rigid_body": "standard"}}.items()}
    assert np.abs(runs["pitch"] - runs["mss"]).max() < 1e-6
    assert abs(runs["heave"][4] - runs["mss"][4]) > 0.01  # rad of pitch after 20 s


# ---- ITTC metrics on trajectories with known answers ------------------------------------------------------------
def _traj(t, x, y, psi, z=None, theta=None, r=None):
    n = len(t)
    eta = np.column_stack([x, y, np.zeros(n) if z is None else z, np.zeros(n),
                           np.zeros(n) if theta is None else theta, psi])
    nu = np.zeros((n, 6))
    if r is not None:
        nu[:, 5] = r
    return dict(t=t, eta=eta, nu=nu)


def test_turning_metrics_of_a_circle():
    """Straight north for t0, then a circle of radius R to starboard: advance = transfer = R, tactical diameter 2R,
    steady radius R; sinking at c m/s, the depth change at 180 deg is c t_180."""
    R, U, t0, c = 25.0, 1.5, 10.0, 0.01
    t = np.arange(0, t0 + 2.2 * 2 * math.pi * R / U, 0.05)
    s = np.clip(t - t0, 0, None)
    psi = U * s / R
    x = np.where(t < t0, U * (t - t0), R * np.sin(psi))
    y = R * (1 - np.cos(psi))
    got = ittc.turning_metrics(_traj(t, x, y, psi, z=c * s), t0)
    assert got["advance"] == pytest.approx(R, rel=1e-4)
    assert got["transfer"] == pytest.approx(R, rel=1e-4)
    assert got["tactical_diameter"] == pytest.approx(2 * R, rel=1e-4)
    assert got["steady_radius"] == pytest.approx(R, rel=1e-9)
    assert got["depth_change_180"] == pytest.approx(c * math.pi * R / U, rel=1e-3)
    with pytest.raises(ValueError, match="720 deg"):
        ittc.turning_metrics(_traj(t[: len(t) // 2], x[: len(t) // 2], y[: len(t) // 2], psi[: len(t) // 2]), t0)


def test_zigzag_metrics_of_a_sine_heading():
    """psi = -A sin(w (t - t0)): the heading passes psi_s at asin(psi_s / A) / w, overshoots by A - psi_s twice."""
    A, w, t0, psi_s = math.radians(14.0), 0.2, 20.0, math.radians(10.0)
    t = np.arange(0, 80, 0.01)
    psi = np.where(t < t0, 0.0, -A * np.sin(w * (t - t0)))
    got = ittc.zigzag_metrics(_traj(t, 0 * t, 0 * t, psi), t0, psi_s)
    assert got["initial_turning_time"] == pytest.approx(math.asin(psi_s / A) / w, abs=1e-4)
    assert got["overshoot_1"] == pytest.approx(4.0, abs=1e-4)
    assert got["overshoot_2"] == pytest.approx(4.0, abs=1e-4)


def test_zigzag_command_reverses_at_the_switch_angle():
    """On psi_dot = -k rudder (no lag) the closed loop is a triangle wave between +-psi_s: no overshoot, and the
    first reversal after psi_s / (k delta)."""
    spec, k, dt = ittc.ZigZag(math.radians(10), math.radians(5), seconds=40.0, approach=2.0), 0.5, 0.001
    cmd, psi, t, out = ittc.surfaces(spec), 0.0, 0.0, []
    while t < spec.seconds:
        rudder, plane = cmd(t, np.array([0, 0, 0, 0, 0, psi]), None)
        out.append((t, psi))
        psi, t = psi - k * rudder * dt, t + dt
    tt, pp = np.array(out).T
    got = ittc.zigzag_metrics(_traj(tt, 0 * tt, 0 * tt, pp), spec.approach, spec.switch)
    assert got["initial_turning_time"] == pytest.approx(spec.switch / (k * spec.rudder), abs=2 * dt)
    assert abs(got["overshoot_1"]) < 0.01 and abs(got["overshoot_2"]) < 0.01


def test_pullout_and_plane_step_metrics():
    t = np.arange(0, 100, 0.01)
    t0, turn, tau, r0 = 10.0, 40.0, 4.0, math.radians(-2.0)
    r = np.where(t < t0, 0.0, np.where(t < t0 + turn, r0, r0 * np.exp(-(t - t0 - turn) / tau)))
    got = ittc.pullout_metrics(_traj(t, 0 * t, 0 * t, 0 * t, r=r), t0, turn)
    assert got["steady_yaw_rate"] == pytest.approx(-2.0, rel=1e-9)
    assert got["half_life"] == pytest.approx(tau * math.log(2), abs=1e-3)
    assert got["residual_yaw_rate"] == pytest.approx(-2.0 * math.exp(-45 / tau), rel=0.5)
    theta, z = np.radians(-0.5) * np.clip(t - t0, 0, None), 30.0 + 0.1 * np.clip(t - t0, 0, None)
    got = ittc.plane_step_metrics(_traj(t, 0 * t, 0 * t, 0 * t, z=z, theta=theta), t0, (10.0, 20.0))
    assert got == pytest.approx({"pitch_10s": -5.0, "depth_10s": 1.0, "pitch_20s": -10.0, "depth_20s": 2.0})


# ---- the table and the command -----------------------------------------------------------------------------------
def test_mss_form_stern_plane_step_is_within_1_percent_of_mss():
    rows = table.form_rows("nps_auv", "mss")
    assert rows and all(r["quantity"].startswith(("pitch", "depth")) for r in rows)
    assert all(abs(r["error"]) < 0.01 and r["passed"] for r in rows), rows


def test_the_mss_heave_sign_fails_the_standard_plane_step():
    """The tolerance is one a wrong model fails: literal MSS's heave term against our standard-form plant."""
    rows = table.form_rows("nps_auv", "standard", kinds=("plane_step",))
    wrong = table.form_rows("nps_auv", "standard", kinds=("plane_step",), reference_options={"heave_rigid_body": "mss"})
    assert all(r["passed"] for r in rows)
    assert not any(r["passed"] for r in wrong)
    assert min(abs(r["error"]) for r in wrong if r["quantity"].startswith("pitch")) > 0.1


def test_validate_exit_status(monkeypatch, capsys):
    assert cli.main(["validate", "nps_auv", "--only", "plane_step"]) == 0
    assert cli.main(["validate", "nps_auv", "--only", "plane_step", "--form", "standard",
                     "--reference-option", "heave_rigid_body=mss"]) == 1
    assert "FAIL" in capsys.readouterr().out
    monkeypatch.setitem(table.TOLERANCES, "pitch", (0.0, "rel", "forced failure"))
    assert cli.main(["validate", "nps_auv", "--only", "plane_step", "--form", "mss"]) == 1
    assert cli.main(["validate", "nps_auv", "--only", "plane_step", "--reference-option", "heave=mss"]) == 2
    assert "unknown option 'heave'" in capsys.readouterr().err


def test_manoeuvre_specs_reject_bad_values():
    with pytest.raises(ValueError, match="ZigZag.switch = -0.1"):
        ittc.ZigZag(0.1, -0.1, seconds=60.0)
    with pytest.raises(ValueError, match="PlaneStep.times"):
        ittc.PlaneStep(0.05, times=())
    with pytest.raises(ValueError, match="no form 'mss'"):
        table.form_rows("eca_a9", "mss")
