"""The MJCF models on their own: mass properties, plain-MuJoCo behaviour (thrust calibration included), meshes.
Menagerie conventions, the MJX and MuJoCo Warp variants and dm_control's suite checks: ``tests/models/``."""

import hashlib
import math

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import hydro, meshes
from auv_mujoco.vehicles import MODELS_DIR

VEHICLES = list(auv_mujoco.VEHICLES)


def test_ctrlranges_are_physical():
    eca, nps = (auv_mujoco.load_model(v) for v in VEHICLES)
    assert np.allclose(eca.actuator_ctrlrange[:4], [-1.3963, 1.3963])  # rad
    assert np.allclose(eca.actuator_ctrlrange[4], [-1500, 1500])  # rad/s
    assert np.allclose(nps.actuator_ctrlrange[:4], np.radians([-20, 20]), atol=1e-6)  # rad
    assert np.allclose(nps.actuator_ctrlrange[4], [-1500, 1500])  # rpm


def _composite(m, d):
    """Mass, CoG (body frame) and inertia about the CoG of the hull's subtree."""
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    bodies = [b for b in range(1, m.nbody) if m.body_rootid[b] == 1]
    mass = sum(m.body_mass[b] for b in bodies)
    com = sum(m.body_mass[b] * d.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - com
        inertia += R @ np.diag(m.body_inertia[b]) @ R.T + m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, com - d.xpos[1], inertia


def test_mass_properties_match_the_data():
    m = auv_mujoco.load_model("eca_a9")
    mass, cog, inertia = _composite(m, mujoco.MjData(m))
    assert mass == pytest.approx(69.7)
    assert np.allclose(cog, 0, atol=1e-6)
    assert np.allclose(inertia, np.diag([0.6, 30.0, 30.5]), atol=2e-4)  # Izz: README, "Mass properties"
    m = auv_mujoco.load_model("nps_auv")
    mass, cog, inertia = _composite(m, mujoco.MjData(m))
    W = 53400.0
    assert mass == pytest.approx(W / 9.81)
    assert np.allclose(cog, [0, 0, -0.061], atol=1e-6)
    I_o = np.array([[2038, -13.58, -13.58], [-13.58, 13587, 13.58], [-13.58, 13.58, 13587.0]])  # FLU, about CO
    r = cog
    assert np.allclose(inertia + mass * (r @ r * np.eye(3) - np.outer(r, r)), I_o, atol=1e-2)


def _plain_run(vehicle, seconds, ctrl_fn=None):
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    z = []
    for k in range(int(seconds / m.opt.timestep)):
        if ctrl_fn is not None:
            ctrl_fn(m, d, k)
        mujoco.mj_step(m, d)
        z.append(d.qpos[2])
    return m, d, np.array(z)


def test_plain_mujoco_neutral_nps_holds_depth():
    m, d, z = _plain_run("nps_auv", 60.0)
    assert np.abs(z - z[0]).max() < 1.0


def test_plain_mujoco_eca_rises_no_faster_than_its_net_buoyancy():
    """Net buoyancy 1.33 N: the rise is positive and below the drag-free, added-mass-free bound a t^2 / 2."""
    m, d, z = _plain_run("eca_a9", 60.0)
    B, W = 1027 * 9.81 * 0.06799987704121499, 69.7 * 9.81
    rise = z[-1] - z[0]
    assert 0 < rise <= 0.5 * (B - W) / 69.7 * 60.0**2


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_mujoco_random_controls_are_finite_and_warning_free(vehicle):
    rng = np.random.default_rng(1)

    def ctrl(m, d, k):
        if k % int(1.0 / m.opt.timestep) == 0:
            d.ctrl[:] = rng.uniform(*m.actuator_ctrlrange.T)

    m, d, _ = _plain_run(vehicle, 60.0, ctrl)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_mujoco_weathervanes_into_the_flow(vehicle):
    """Under way with a 17 deg sideslip, the fins turn the nose into the relative flow (directional stability)."""
    cruise = {"eca_a9": (808.0, 2.0), "nps_auv": (1000.0, 1.2566)}[vehicle]

    def ctrl(m, d, k):
        if k == 0:
            d.ctrl[4] = d.act[4] = cruise[0]
            d.qvel[0], d.qvel[1] = cruise[1], 0.3 * cruise[1]

    m, d, _ = _plain_run(vehicle, 60.0, ctrl)
    R = d.xmat[1].reshape(3, 3)
    u, v, _ = R.T @ d.qvel[:3]
    assert abs(math.degrees(math.atan2(v, u))) < 1.0
    assert u == pytest.approx(cruise[1], rel=0.1)  # README, "Plain MuJoCo": drag calibrated at the cruise point


def _surge_force(m, d, u, w):
    """Net surge force (N) at surge speed ``u`` (m/s), level, with the thrust lag state at command ``w``."""
    d.qvel[:] = 0.0
    d.qvel[0] = u
    d.act[:] = 0.0
    d.ctrl[:] = 0.0
    d.ctrl[-1] = d.act[m.actuator_actadr[m.nu - 1]] = w
    mujoco.mj_forward(m, d)
    return d.qfrc_passive[0] + d.qfrc_actuator[0]


def _steady_speed(m, d, w):
    """The straight, level steady speed (m/s): the root of the surge force balance."""
    from scipy.optimize import brentq

    return brentq(lambda u: _surge_force(m, d, u, w), 1e-6, 10.0, xtol=1e-10)


#: Plain / plugin steady speed at 25, 50, 75, 100 % command, measured (README, "Plain MuJoCo").
PLAIN_OVER_PLUGIN = [1.0447, 0.9866, 0.9657, 0.9549]


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_thrust_cruises_within_5_percent_of_the_plugin_from_25_to_100_percent_command(vehicle):
    """The plain thrust ``(g0 + g2 u) w`` against MuJoCo's fluid drag, and the plugin's thrust against its damping
    (Python path), balance at speeds within 5 % of each other; the ratios are the README table's."""
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    commands = np.array([0.25, 0.5, 0.75, 1.0]) * m.actuator_ctrlrange[-1, 1]
    with hydro.attach(m, d):
        plugin = np.array([_steady_speed(m, d, w) for w in commands])
    plain = np.array([_steady_speed(m, d, w) for w in commands])
    assert np.all(np.abs(plain / plugin - 1.0) < 0.05), plain / plugin
    assert np.allclose(plain / plugin, PLAIN_OVER_PLUGIN, atol=2e-4)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_mujoco_settles_at_the_force_balance_speed(vehicle):
    """Stepped from the balance speed at half command, plain MuJoCo stays there: the root is the steady state."""
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    w = 0.5 * m.actuator_ctrlrange[-1, 1]
    u = _steady_speed(m, d, w)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0], d.ctrl[-1], d.act[-1] = u, w, w
    mujoco.mj_step(m, d, int(60.0 / m.opt.timestep))
    assert d.qvel[0] == pytest.approx(u, rel=2e-3)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_plain_thrust_is_never_astern_and_at_most_the_plugins_full_thrust(vehicle):
    """forcerange [0, T(100 %)]: astern commands, and ahead commands while moving astern, give no thrust (the
    velocity term would otherwise turn astern motion into a runaway); the plugin path leaves the actuator at 0."""
    m = auv_mujoco.load_model(vehicle)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    W = m.actuator_ctrlrange[-1, 1]
    for u, w in ((1.0, -W), (-1.0, W), (10.0, W)):
        _surge_force(m, d, u, w)
        assert 0.0 <= d.actuator_force[-1] <= m.actuator_forcerange[-1, 1]
    _surge_force(m, d, 0.0, -W)
    assert d.actuator_force[-1] == 0.0
    with hydro.attach(m, d):
        full = _surge_force(m, d, 0.0, W) - _surge_force(m, d, 0.0, 0.0)  # the plugin's thrust at rest, 100 %
        assert d.actuator_force[-1] == 0.0
    assert m.actuator_forcerange[-1, 1] == pytest.approx(full, rel=1e-4)


def test_meshes_are_committed_and_reproducible():
    report = meshes.generate_all(MODELS_DIR, write=False)
    for entry in report.values():
        for mesh in entry["meshes"].values():
            path = MODELS_DIR / mesh["file"]
            assert hashlib.sha256(path.read_bytes()).hexdigest() == mesh["sha256"], f"regenerate {path}"
            assert mesh["watertight"] and mesh["volume"] > 0
    assert report["eca_a9"]["volume_ratio"] == pytest.approx(1.0, abs=0.02)
    assert report["nps_auv"]["volume_ratio"] == pytest.approx(1.0, abs=1e-3)
