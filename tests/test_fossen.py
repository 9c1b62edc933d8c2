"""Pure hydrodynamic functions: Fossen identities, dissipation, fin lift, propulsion, current."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import auv_mujoco
from auv_mujoco.hydro import OceanCurrent, build_plant
from auv_mujoco.hydro.model import fossen
from auv_mujoco.hydro.model.healey import HealeyPlant

vec6 = st.lists(st.floats(-3, 3, allow_nan=False), min_size=6, max_size=6)
PLANTS = {v: build_plant(auv_mujoco.load_model(v), 1)[0] for v in auv_mujoco.VEHICLES}


@pytest.fixture(scope="module")
def plants():
    return PLANTS


def test_skew_is_cross_product():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.7, -1.1])
    assert np.allclose(fossen.skew(a) @ b, np.cross(a, b))


@settings(max_examples=50, deadline=None)
@given(vec6)
def test_added_mass_coriolis_does_no_work(nu):
    M_A = np.diag([4, 95, 75, 0.4, 27, 32.0])
    assert abs(np.asarray(nu) @ fossen.coriolis_added_mass(M_A, nu) @ np.asarray(nu)) < 1e-9


def test_uuvsim_coriolis_matches_matrix_form(plants):
    """With fins at rest, no rotor and damping removed, tau_hydro is -C_A(nu_r) nu_r."""
    p = plants["eca_a9"]
    nu = np.array([0.0, 0.4, -0.3, 0.2, -0.1, 0.3])  # u = 0: forward-speed damping vanishes
    tau = np.array(p.tau_hydro(tuple(nu), [0, 0, 0, 0, 0]))
    fins = sum(np.r_[f, np.cross(fin[0], f)] for fin in p.fins
               for f in [np.array(p.fin_force(fin, 0.0, nu[:3], nu[3:]))])
    assert np.allclose(tau - fins, -fossen.coriolis_added_mass(p.M_A, nu) @ nu, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(vec6)
def test_eca_damping_is_dissipative_in_both_directions(nu):
    p = PLANTS["eca_a9"]
    nu = np.asarray(nu)
    assert nu @ (abs(nu[0]) * p.D_fwd @ nu) <= 1e-12


def test_fin_lift_sign_stall_and_no_work(plants):
    p = plants["eca_a9"]
    fin = p.fins[0]
    pos, chord, normal = (np.array(x) for x in fin)
    v = 2.0 * chord  # moving along the chord at 2 m/s
    f = np.array(p.fin_force(fin, 0.05, v, (0, 0, 0)))
    c2 = math.cos(0.05) * chord + math.sin(0.05) * normal
    n2 = -math.sin(0.05) * chord + math.cos(0.05) * normal
    assert f @ n2 > 0  # positive deflection lifts toward the deflected normal
    # magnitude: cla * alpha * rho/2 U^2 A with alpha = 0.05
    assert np.linalg.norm(f) == pytest.approx(13.98 * 0.05 * 0.5 * 1027 * 4 * 0.04155, rel=1e-9)
    assert abs(f @ (v @ c2 * c2 + v @ n2 * n2)) < 1e-9  # lift is normal to the in-plane velocity
    beyond = [np.linalg.norm(p.fin_force(fin, d, v, (0, 0, 0))) for d in (0.2, 0.3)]
    assert beyond[0] == pytest.approx(beyond[1], rel=1e-9)  # constant lift past the 10 deg stall
    assert p.fin_force(fin, 0.1, (0, 0, 0), (0, 0, 0)) == (0.0, 0.0, 0.0)


def test_thruster(plants):
    p = plants["eca_a9"]
    tau = p.tau_hydro((0, 0, 0, 0, 0, 0), [0, 0, 0, 0, 808.0])
    assert tau[0] == pytest.approx(4.9e-5 * 808**2)
    assert np.allclose(tau[1:], 0)
    assert p.thrust(-100.0) == pytest.approx(-4.9e-5 * 100**2)


def test_restoring_matches_g_eta(plants):
    """Plant buoyancy + MuJoCo's weight = -g(eta) of Fossen for tilted attitudes."""
    p = plants["eca_a9"]
    W = 69.7 * 9.81
    for phi, theta in [(0.3, 0.0), (0.0, -0.4), (0.2, 0.25)]:
        R = _rot_zyx(phi, theta, 0.7)  # FRD body -> NED
        down = R.T @ np.array([0, 0, 1.0])
        weight = np.r_[W * down, 0, 0, 0]  # at CG = CO
        tau = np.array(p.buoyancy_force(down)) + weight
        assert np.allclose(tau, -fossen.g_eta(R, W, p.B, np.zeros(3), p.r_bb), atol=1e-9)


def _rot_zyx(phi, theta, psi):
    cf, sf, ct, st_, cp, sp = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), \
        math.sin(psi)
    Rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    Ry = np.array([[ct, 0, st_], [0, 1, 0], [-st_, 0, ct]])
    Rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return Rz @ Ry @ Rx


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-2, 2, allow_nan=False), min_size=3, max_size=3),
       st.lists(st.floats(-2, 2, allow_nan=False), min_size=3, max_size=3))
def test_added_mass_bias_matches_numpy(omega, v):
    p = PLANTS["nps_auv"]
    dv = (0.1, -0.2, 0.05)
    assert np.allclose(p.added_mass_bias(omega, v, dv), fossen.added_mass_frame_bias(p.M_A, omega, v, dv))


def test_nps_added_mass_against_published(plants):
    """Diagonal of M_A (rho = 1025) as listed in nps_auv_mss.yaml, and its Zqdot coupling."""
    M_A = plants["nps_auv"].M_A
    assert np.allclose(np.diag(M_A), [579.9, 4196.5, 18311.9, 2143.3, 36435.3, 7287.1], rtol=2e-4)
    assert M_A[2, 4] == pytest.approx(2749.8, rel=2e-4)


def test_nps_propulsion_self_propulsion_point(plants):
    p: HealeyPlant = plants["nps_auv"]
    n_rpm = 1000.0
    u = p.steady_speed(n_rpm)
    assert u == pytest.approx(0.012 * n_rpm * 2 * math.pi / 60)
    X, eps = p.propulsion(u, n_rpm)
    assert abs(X) < 1e-9 and abs(eps) < 1e-12
    assert p.propulsion(u * 0.9, n_rpm)[0] > 0 > p.propulsion(u * 1.1, n_rpm)[0]
    X0, eps0 = p.propulsion(0.0, 0.0)
    assert X0 == 0.0 and eps0 == -1.0
    assert math.isfinite(p.propulsion(0.0, 1000.0)[1])


@settings(max_examples=100, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_nps_crossflow_is_dissipative(v, w, q, r):
    Y, Z, M, N = PLANTS["nps_auv"].crossflow(v, w, q, r)
    assert v * Y + w * Z + q * M + r * N <= 1e-9


def test_current_gauss_markov_statistics_and_seed():
    c = OceanCurrent(mean=(0.5, 0, 0), sigma=0.2, mu=0.1, rng=3)
    xs = []
    for _ in range(20000):
        c.step(1.0)
        xs.append(c.velocity)
    xs = np.array(xs)
    assert np.allclose(xs.mean(0), [0.5, 0, 0], atol=0.03)
    assert np.allclose(xs.std(0), 0.2, rtol=0.1)
    lag1 = np.corrcoef(xs[:-1, 1], xs[1:, 1])[0, 1]
    assert lag1 == pytest.approx(math.exp(-0.1), abs=0.02)
    a, b = OceanCurrent(sigma=0.1, mu=0.5, rng=7), OceanCurrent(sigma=0.1, mu=0.5, rng=7)
    for _ in range(10):
        a.step(0.1)
        b.step(0.1)
    assert a.velocity == b.velocity
    assert OceanCurrent(mean=(1, 2, 3)).velocity == (1, 2, 3)


@pytest.mark.parametrize("kwargs, msg", [(dict(sigma=0.1), "needs mu"), (dict(sigma=-1, mu=1), ">= 0"),
                                         (dict(mean=(math.nan, 0, 0)), "finite")])
def test_current_bad_input(kwargs, msg):
    with pytest.raises(ValueError, match=msg):
        OceanCurrent(**kwargs)


def test_quaternion_rotation_and_attitude_quaternion_are_mujocos():
    """The engines that hold only the quaternion (MuJoCo Warp) build R as ``mju_quat2Mat`` does, in numpy and torch;
    a ZYX attitude (pitch bow-up) gives the quaternion whose R has that attitude."""
    import mujoco
    import torch

    from auv_mujoco.hydro.model.fossen import attitude_quaternion, euler, quaternion_rotation

    rng = np.random.default_rng(5)
    quat = rng.normal(size=(200, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    want = np.empty((200, 9))
    for q, R in zip(quat, want):
        mujoco.mju_quat2Mat(R, q)
    np.testing.assert_allclose(quaternion_rotation(quat).reshape(200, 9), want, atol=1e-15)
    np.testing.assert_allclose(quaternion_rotation(torch.as_tensor(quat), torch).numpy().reshape(200, 9), want,
                               atol=1e-15)
    roll, pitch, yaw = rng.uniform(-1.2, 1.2, (3, 50))
    R = quaternion_rotation(np.stack(attitude_quaternion(roll, pitch, yaw, np), axis=-1))
    np.testing.assert_allclose(np.stack(euler(R), axis=-1), np.stack([roll, pitch, yaw], axis=-1), atol=1e-12)
