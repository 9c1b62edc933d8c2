"""The literal UUV Simulator ECA A9 (``auv_mujoco.references.uuvsim_eca_a9``): independent of the plant, true to
facts of its parameter files, and our MuJoCo ECA A9 held to it with the plant's documented differences switched on.

Every tolerance sits between the agreement measured here and the error of a wrong model, both in the comments."""

import ast
import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from auv_mujoco import validation
from auv_mujoco.hydro.model.fossen import T3, T6
from auv_mujoco.references import uuvsim_eca_a9 as uuvsim
from auv_mujoco.vehicles import eca_fins

CRUISE = 808.0                    # rad/s, 4.9e-5 * 808^2 = 32 N
HOME = (0.0, 0.0, 50.0, 0.0, 0.0, 0.0)  # NED: the MJCF keyframe "home" (50 m deep)
DT = 0.02                         # s, reference RK4 step: 60 s of the yaw turn move by < 3e-6 m against 5 ms
U0 = [1.5, 0.0, 0.0, 0.0, 0.0, 0.0]


def _reference(fins, rotor, seconds, nu0, options=None, eta0=HOME):
    ui = [*fins, rotor]
    return uuvsim.simulate(lambda t, eta, nu: ui, seconds=seconds, dt=DT, nu0=nu0, eta0=eta0, options=options)


def _R_ned(phi, theta, psi):
    cr, sr, cp, sp, cy, sy = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], [-sp, cp * sr, cp * cr]])


def _ours(fins, rotor, seconds, nu0, timestep=None, current=(0.0, 0.0, 0.0)):
    """Our model (plain scene, Python path) sampled every second: NED positions, FRD->NED rotations, FRD nu;
    ``current`` NED (m/s)."""
    man = validation.Manoeuvre("reference", [*fins, rotor], seconds=seconds, nu0=list(T6 @ nu0),
                               current=tuple(T3 @ current))
    t, qpos, nu = validation.run("eca_a9", man, timestep=timestep)
    R = np.empty(9)
    rot = []
    for q in qpos[:, 3:7]:
        mujoco.mju_quat2Mat(R, q)
        rot.append(T3 @ R.reshape(3, 3) @ T3)
    return t, qpos[:, :3] @ T3, np.array(rot), nu @ T6


def _errors(ours, ref):
    """Worst position error / distance run, worst attitude error (deg), over our samples."""
    t, pos, rot, _ = ours
    k = np.rint(t / DT).astype(int)
    dist = np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1))
    pos_err = np.linalg.norm(pos - ref["eta"][k, :3], axis=1).max()
    cos = [(np.trace(_R_ned(*e[3:]).T @ R) - 1) / 2 for e, R in zip(ref["eta"][k], rot, strict=True)]
    return pos_err / dist, math.degrees(math.acos(min(1.0, min(cos))))


# -- (a) independence -------------------------------------------------------------------------------------------
def test_imports_nothing_from_the_plant():
    """Only numpy and the standard library, by its syntax tree; loaded alone from its file it runs and brings in no
    ``auv_mujoco`` module."""
    path = Path(uuvsim.__file__)
    tree = ast.parse(path.read_text())
    roots = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    roots |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and not n.level}
    assert roots == {"__future__", "math", "operator", "numpy"}
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level]
    code = ("import importlib.util, sys; s = importlib.util.spec_from_file_location('u', sys.argv[1]); "
            "m = importlib.util.module_from_spec(s); s.loader.exec_module(m); "
            "r = m.simulate(lambda t, e, n: [0, 0, 0, 0, -808.0], seconds=0.2, dt=0.02, nu0=[0] * 6, "
            "eta0=(0, 0, 50, 0, 0, 0)); "
            "print([k for k in sys.modules if k.startswith('auv_mujoco')], r['nu'][-1, 0] > 0)")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[]", "True"]
    assert all(len(c) == 40 and int(c, 16) >= 0 for _, _, c in uuvsim.SOURCES.values())


def test_bad_input_is_named():
    zero = [0.0] * 6
    with pytest.raises(ValueError, match="unknown option"):
        uuvsim.simulate(lambda *a: [0] * 5, seconds=1, dt=0.1, nu0=zero, eta0=HOME, options={"abs_u": True})
    with pytest.raises(ValueError, match="dt"):
        uuvsim.simulate(lambda *a: [0] * 5, seconds=1, dt=0.3, nu0=zero, eta0=HOME)
    with pytest.raises(ValueError, match="5 finite numbers"):
        uuvsim.simulate(lambda *a: [0] * 4, seconds=1, dt=0.1, nu0=zero, eta0=HOME)
    with pytest.raises(ValueError, match="bbox_height"):  # near the surface the literal model needs the box
        uuvsim.simulate(lambda *a: [0] * 5, seconds=1, dt=0.1, nu0=zero, eta0=(0, 0, 0.5, 0, 0, 0))


def test_near_surface_volume_is_buoyant_objects():
    """[BO]: the full volume deeper than half the box, none above the surface, linear in between."""
    V, h = uuvsim.VOLUME, 0.5
    assert uuvsim.buoyant_volume(-0.3, bbox_height=h) == V
    assert uuvsim.buoyant_volume(-0.1, bbox_height=h) == pytest.approx(V * 0.35 / 0.5, rel=1e-15)
    assert uuvsim.buoyant_volume(0.01, bbox_height=h) == 0.0
    assert uuvsim.buoyant_volume(0.01, no_surface=True) == V


# -- (b) facts of UUV Simulator's parameter files -----------------------------------------------------------------
def test_steady_surge_speed_is_thrust_over_forward_speed_damping():
    """T = 4.9e-5 w|w| ([TC], rotor_constant of [B]) against X = -8 u^2 (D_fwd[0, 0] of [B]): u = sqrt(T / 8); a
    negative rotor command pushes forward (thruster turned by pi). Measured +3.1e-4: the 1.33 N net buoyancy trims
    the hull 0.82 deg bow up, and its along-track part adds thrust."""
    r = _reference([0.0] * 4, -CRUISE, 60.0, [0.0] * 6)
    u = math.sqrt(4.9e-5 * CRUISE ** 2 / 8.0)
    assert r["nu"][-1, 0] == pytest.approx(u, rel=1e-3)
    assert r["nu"][-1, 0] / u - 1 > 0


def test_heave_from_rest_is_net_buoyancy_over_heave_mass():
    """(rho V - m) g / (m + M_A33) with [B]'s rho = 1027, V = 0.06799987704121499, m = 69.7, M_A33 = 75 and
    Gazebo's g = 9.8: w = -a t (FRD, upwards). The only other force, the fins' flat-plate force at 90 deg of attack,
    grows with w^2: measured 7e-11 at 0.2 s (4e-8 at 1 s)."""
    r = _reference([0.0] * 4, 0.0, 0.2, [0.0] * 6)
    a = (1027.0 * 0.06799987704121499 - 69.7) * 9.8 / (69.7 + 75.0)
    assert r["nu"][-1, 2] == pytest.approx(-a * 0.2, rel=1e-9)


def test_roll_period_is_buoyancy_righting_over_roll_inertia():
    """T = 2 pi sqrt((Ixx + M_A44) / (B z_B)) with [B]'s Ixx = 0.6, M_A44 = 0.4, CoB 0.06 m above the CoG; no roll
    damping at rest. Measured +1.1e-4 at 0.01 rad (amplitude and heave couplings); M_A44 left out gives -23 %."""
    r = uuvsim.simulate(lambda *a: [0.0] * 5, seconds=4.0, dt=0.01, nu0=[0.0] * 6, eta0=(0, 0, 50, 0.01, 0, 0))
    t, phi = r["t"], r["eta"][:, 3]
    i = np.nonzero(np.diff(np.sign(phi)))[0]
    crossings = t[i] - phi[i] * (t[i + 1] - t[i]) / (phi[i + 1] - phi[i])
    period = 2 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    B = 1027.0 * 0.06799987704121499 * 9.8
    assert period == pytest.approx(2 * math.pi * math.sqrt((0.6 + 0.4) / (B * 0.06)), rel=1e-3)


# -- (c) our MuJoCo ECA A9 against it -------------------------------------------------------------------------------
# name: fins (UUV Simulator's order and signs, through our X-tail mix), nu0 FRD, current NED (m/s), tolerances on
# the worst position error / distance and the worst attitude error (deg). Measured (default 10 ms implicitfast,
# 60 s): straight from rest 8e-6 / 0.004 deg, yaw turn 3.1e-4 / 0.11 deg, pitch step 7.4e-5 / 0.022 deg, turn in a
# current 6.2e-4 / 0.068 deg. Wrong models: flipped fin signs 0.54-0.58 / 37-175 deg; the current's y mirrored
# 0.25 / 8.2 deg; Gazebo's g = 9.8 instead of our 9.81 fails the pitch step (2.1e-4).
CASES = {"straight": ([0.0] * 4, [0.0] * 6, (0.0, 0.0, 0.0), 1e-4, 0.05),
         "yaw_turn": (eca_fins(yaw=0.03), U0, (0.0, 0.0, 0.0), 5e-4, 0.2),
         "pitch_step": (eca_fins(pitch=0.015), U0, (0.0, 0.0, 0.0), 1.5e-4, 0.05),
         "turn_in_current": (eca_fins(yaw=0.02), U0, (0.3, 0.2, 0.0), 1e-3, 0.2)}


@pytest.mark.parametrize("name", list(CASES))
def test_our_model_matches_the_literal_one_with_the_documented_differences(name):
    fins, nu0, current, pos_tol, att_tol = CASES[name]
    ours = _ours(fins, CRUISE, 60.0, np.array(nu0), current=current)    # our thruster is flipped: + forward
    opts = {**uuvsim.PLANT_OPTIONS, "current": current}
    ref = _reference(fins, -CRUISE, 60.0, nu0, opts)
    pos_err, att_err = _errors(ours, ref)
    assert pos_err < pos_tol and att_err < att_tol, (pos_err, att_err)
    if name in ("yaw_turn", "pitch_step"):  # a flipped fin sign fails by orders of magnitude
        assert min(_errors(ours, _reference([-f for f in fins], -CRUISE, 60.0, nu0, opts))) > 0.5
    if name == "turn_in_current":
        mirrored = {**opts, "current": (current[0], -current[1], 0.0)}
        assert _errors(ours, _reference(fins, -CRUISE, 60.0, nu0, mirrored))[0] > 0.1
    if name == "yaw_turn":  # [Teleop mix] +yaw turns counter-clockwise seen from above: r < 0 in NED
        assert ref["nu"][-1, 5] < -0.1
    if name == "pitch_step":  # +pitch pitches the bow down and dives; literal g = 9.8 fails the position tolerance
        assert ref["eta"][-1, 4] < math.radians(-15) and ref["eta"][-1, 2] > HOME[2] + 20
        assert _errors(ours, _reference(fins, -CRUISE, 60.0, nu0, {**uuvsim.PLANT_OPTIONS, "gravity_9_81": False}))[0] \
            > pos_tol


def test_yaw_inertia_is_ours_not_the_published_35():
    """At 2 ms (MuJoCo's first-order timestep error is otherwise as large as the effect), 20 s of the yaw turn:
    measured 1.7e-4 of the distance and 0.021 deg in heading with Izz = 30.5; the published 35 is off by 1.7e-3 and
    0.12 deg."""
    fins = eca_fins(yaw=0.03)
    ours = _ours(fins, CRUISE, 20.0, np.array(U0), timestep=0.002)
    ref = _reference(fins, -CRUISE, 20.0, U0, uuvsim.PLANT_OPTIONS)
    assert max(e / tol for e, tol in zip(_errors(ours, ref), (5e-4, 0.05), strict=True)) < 1
    literal = _reference(fins, -CRUISE, 20.0, U0, {**uuvsim.PLANT_OPTIONS, "izz_30_5": False})
    assert min(e / tol for e, tol in zip(_errors(ours, literal), (5e-4, 0.05), strict=True)) > 1


def test_astern_damping_is_ours_not_the_literal_anti_damping():
    """Full astern from rest for 5 s: with |u_r| the reference follows our model within 2.1e-3 m/s in surge and
    2e-3 m/s in heave; literal u_r turns every forward-speed term into anti-damping astern (surge -2.16 m/s at 4 s
    against -1.36, then heave diverges)."""
    t, _, _, nu = _ours([0.0] * 4, -CRUISE, 5.0, np.zeros(6))
    k = np.rint(t / DT).astype(int)
    ref = _reference([0.0] * 4, CRUISE, 5.0, [0.0] * 6, uuvsim.PLANT_OPTIONS)
    assert np.abs(ref["nu"][k, :3] - nu[:, :3]).max() < 5e-3
    literal = _reference([0.0] * 4, CRUISE, 5.0, [0.0] * 6, {**uuvsim.PLANT_OPTIONS, "abs_u_damping": False})
    assert np.abs(literal["nu"][k, :3] - nu[:, :3]).max() > 0.5
