"""UUV Simulator's ECA A9, transcribed from its sources: an independent reference for ``auv_mujoco``'s plant.
``SOURCES`` lists them (repository, path, commit of the stored file); a [tag] marks where each line comes from.

Frames. Gazebo integrates the link ``base_link`` in its world frame ENU (z up, sea surface z = 0 [BO]); the link frame
is FLU, origin O at the CoG (inertial origin 0 0 0 [B]). HMFossen flips y and z of link-frame vectors (``ToNED``) and
works in FRD with the matrices as published (the world stays ENU); its wrench flips back and acts in the link frame at
the CoG. Buoyancy is a world force at the CoB; fin and thrust forces act in their links' frames at their origins.

Equations (link frame, about O, CoG at ``R_G``; ``nu = [v; w]``, ``nu_r = nu - [R^T V_c; 0]``, ``M_A' = T6 M_A T6``,
``G`` moves a wrench from the CoG to O; ``tau``: HMFossen damping and added Coriolis, weight, buoyancy, fins, thrust):
  ``(M_RB + G M_A') nu_dot = tau - [m w x v + m w x (w x r_g); w x I_O w + m r_g x (w x v)] - G M_A' [w x R^T V_c; 0]``
``p_dot = R v`` (ENU), ``q_dot = q (0, w) / 2``, fins and rotor first order [DY]. Fixed-step RK4 with the command held
over each step (as Gazebo's plugins read their latest command once per update): explicit, fourth order, no tolerance.
Gazebo artefacts not reproduced: [HM] applies ``-M_A a_f``, ``a_f`` a filtered (alpha 0.3) finite difference of
``nu_r`` over past steps (a lag), where we solve for ``nu_dot`` exactly (its limit); ODE steps semi-implicitly at 2 ms
[W]; [FP] uses the previous update's fin pose; the fin (1e-4 kg [CU]), thruster (1e-3 kg [TS]) and sensor links are
left out. Near the surface [BO] reads the bounding box Gazebo computes from the mesh (no number in the source).

Interface: ``eta`` = [x, y, z, phi, theta, psi] in the project's NED (``hydro.model.fossen``: ENU turned by pi
about x; geographic NED would also swap x and y), ZYX angles of FRD -> NED, continuous; ``nu`` = ``T6 nu_FLU`` (FRD, of
O). ``command(t, eta, nu)`` gives the source's inputs: fins 0..3 (order and rpy of [B]; rad, + turning each about its
joint z axis [FS], clamped to +-80 deg [S, FP]), then the rotor speed command (rad/s) into the rotor dynamics [TS];
the thruster is mounted turned by pi [B], so a *negative* command pushes forward.
``options`` (default: literal UUV Simulator); the switches are our plant's documented differences:
  abs_u_damping  ``|u_r|`` instead of ``u_r`` in the forward-speed damping (literal: anti-damping astern)
  izz_30_5       Izz = 30.5 kg m^2 (ours; [B] gives 35, which violates Ixx + Iyy >= Izz)
  gravity_9_81   g = 9.81 m/s^2 (ours) instead of Gazebo's 9.8 [W]
  no_surface     buoyancy constant at every depth (ours) instead of [BO]'s near-surface volume
  bbox_height    m, the link bounding box height [BO] needs less than ``LENGTH / 2`` below the surface
  current        (3,) m/s, constant world current in the NED above
"""

from __future__ import annotations

import math
from operator import mul

import numpy as np

_E, _U, _P = "uuvsimulator/eca_a9", "uuvsimulator/uuv_simulator", "uuv_gazebo_plugins/uuv_gazebo_plugins/src/"
_X = "uuv_gazebo_plugins/uuv_gazebo_ros_plugins/urdf/"
SOURCES = {  # tag: (repository, path, commit)
    "B": (_E, "eca_a9_description/urdf/eca_a9_base.xacro", "a2ba236ad72c4387f19e22344654747e53f99693"),
    "S": (_E, "eca_a9_description/urdf/eca_a9_snippets.xacro", "5c7e357253c0873d1441ae10910949871cfb944a"),
    # Gazebo-9 form (fork BorgesJVT/uuv_simulator 414c84cbfae378790d3f45d439a4e257e5ae7201): scale 1, offset 0
    "HM": (_U, _P + "HydrodynamicModel.cc", "bea0a1b7da797dd5b443b1778172a69af320890d"),
    "BO": (_U, _P + "BuoyantObject.cc", "0abaafc94053f2ea9bcb72e20dcbe8804f77e417"),
    "UO": (_U, _P + "UnderwaterObjectPlugin.cc", "12edfb2124dee32ecf7b3135a9db98bfc1fb89ac"),
    # with its later versions' command clamp to the joint limits and current subtraction
    "FP": (_U, _P + "FinPlugin.cc", "0da59c10a99af5d6b60b67ab56792390bf40706c"),
    "LD": (_U, _P + "LiftDragModel.cc", "017b2423a7aaa3d6e7a001661bd20e402bab12df"),
    "TP": (_U, _P + "ThrusterPlugin.cc", "1fab55aff4c0a9f4286539fbac0faaf9c8513901"),
    "TC": (_U, _P + "ThrusterConversionFcn.cc", "668e4ffd4f79e08e9fbdc75b32395e3d05d8006a"),
    "DY": (_U, _P + "Dynamics.cc", "b2f9e58c686233fbb0bd1da3eabfb598cbbcb32f"),
    "FS": (_U, _X + "fin_snippets.xacro", "4bc9a9f8089b4309eadb17d6aede1edaf325c3ae"),
    "TS": (_U, _X + "thruster_snippets.xacro", "4bc9a9f8089b4309eadb17d6aede1edaf325c3ae"),
    # no <gravity>: SDF's default 0 0 -9.8, which [UO] also hands to the buoyancy (SetGravity)
    "W": (_U, "uuv_gazebo_worlds/worlds/empty_underwater.world", "9baba956936ca6b2ad83493fc7651fc49752766d"),
    "CU": ("smartslab/uuv_simulator", "uuv_descriptions/urdf/common.urdf.xacro",  # fork; d2r, no_inertial
           "d92ca2fe490b73e1674b4de4dcc082dffd652878"),
}

# [B] eca_a9_base.xacro
MASS, INERTIA = 69.7, np.diag([0.6, 30.0, 35.0])  # kg, kg m^2 about the CoG in link axes: <mass>, <inertia>
R_G = np.zeros(3)                              # m, FLU, <inertial><origin xyz="0 0 0">
RHO, VOLUME = 1027.0, 0.06799987704121499     # kg/m^3, m^3: <fluid_density>${rho}, <volume>
COB = np.array([0.0, 0.0, 0.06])               # m, FLU, <center_of_buoyancy>
LENGTH = 1.98                                  # m, property length: bounds the bounding box half-height [BO]
M_A = np.diag([4.0, 95.0, 75.0, 0.4, 27.0, 32.0])  # kg, kg m^2, FRD, <added_mass>
D_LIN_FWD = np.array([[-8.0, 0, 0, 0, 0, 0], [0, -162.0, 0, 0, 0, 150.0],     # N s/m per m/s etc., FRD,
                      [0, 0, -108.0, 0, -100.0, 0], [0, 0, 0, -13.0, 0, 0],   # <linear_damping_forward_speed>
                      [0, 0, 37.0, 0, -20.0, 0], [0, -34.0, 0, 0, 0, -32.0]])
D_LIN = D_NONLIN = np.zeros((6, 6))            # <linear_damping>, <quadratic_damping> absent: [HM] zeros
FIN_XYZ = np.array([[-0.70777, -0.07876, 0.078586], [-0.70777, -0.07876, -0.078586],   # m, FLU, fin_macro
                    [-0.70777, 0.07876, -0.078586], [-0.70777, 0.07876, 0.078586]])     # <origin xyz>
FIN_RPY = np.array([[0.7904, -0.0998, -0.1003], [2.3512, 0.0998, -0.1003],             # rad, <origin rpy>
                    [-2.3512, 0.0998, 0.1003], [-0.7904, -0.0998, 0.1003]])
THRUSTER_XYZ, THRUSTER_RPY = np.array([-0.9676, 0.0, 0.0]), (0.0, 0.0, math.pi)  # m FLU, rad: thruster <origin>
ROTOR_CONSTANT, THRUSTER_TAU = 0.000049, 0.1  # N s^2/rad^2 (Basic [TC]), s: rotor_constant, dyn_time_constant
# [S] eca_a9_snippets.xacro, fin_two_lines_macro; [CU] d2r
FIN_LIMIT = 80 * 0.01745329                    # rad, max_joint_limit = 80*d2r (min = -max)
FIN_TAU, FIN_AREA = 0.1, 0.04155              # s, m^2: fin_dynamics_time_constant, fin_cross_section_area
FIN_RHO, A0, ALPHA_STALL = 1027.0, 0.0, 0.174533  # kg/m^3, rad, rad: fluid_density, a0, alpha_stall
CLA, CLA_STALL, CDA, CDA_STALL = 13.98, 0.0, 0.0, 0.0  # 1/rad: cla, cla_stall, cda, cda_stall ("" parses as 0)
G_GAZEBO = 9.8                                 # m/s^2, [W] SDF default gravity -> [UO] SetGravity

SWITCHES = ("abs_u_damping", "izz_30_5", "gravity_9_81", "no_surface")
PLANT_OPTIONS = dict.fromkeys(SWITCHES, True)  # our plant's documented differences, all on
T3 = np.diag([1.0, -1.0, -1.0])                # ToNED / FromNED, and ENU world <-> the NED above
T6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


def _rpy(roll, pitch, yaw):
    """URDF fixed-axis rpy: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quat_R(q):
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _quat_zyx(phi, theta, psi):
    """Unit quaternion (wxyz) of ``Rz(psi) Ry(theta) Rx(phi)``."""
    cr, sr, cp, sp, cy, sy = (f(a / 2) for a in (phi, theta, psi) for f in (math.cos, math.sin))
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy]


def _mv(A, x):
    return [sum(map(mul, row, x)) for row in A]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _skew(a):
    return [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]


_MA, _DL, _DF, _DN = (A.tolist() for A in (M_A, D_LIN, D_LIN_FWD, D_NONLIN))
_RG, _COB, _PT = R_G.tolist(), COB.tolist(), THRUSTER_XYZ.tolist()
# Fin joint frames' x (chord) and y (normal) axes and origins; the thruster link's x axis, along which [TP] pushes.
_FINS = [(R[:, 0].tolist(), R[:, 1].tolist(), p.tolist()) for R, p in zip([_rpy(*r) for r in FIN_RPY], FIN_XYZ)]
_THRUST_AXIS = _rpy(*THRUSTER_RPY)[:, 0].tolist()
_TAU_ACT = (FIN_TAU,) * 4 + (THRUSTER_TAU,)


def lift_drag_two_lines(vel):
    """[LD] ``LiftDragTwoLines::compute``: force (N, fin frame) from the velocity in the lift/drag plane (m/s)."""
    angle = math.atan2(vel[1], vel[0])
    if angle > 0.5 * math.pi:          # make sure the angle is in [-pi/2, pi/2]; the flipped velocity has the
        angle -= math.pi               # same length, and only its length is used below
    elif angle < -0.5 * math.pi:
        angle += math.pi
    alpha = angle + A0
    while abs(alpha) > 0.5 * math.pi:
        alpha = alpha - math.pi if alpha > 0 else alpha + math.pi
    u = math.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2)
    q = 0.5 * FIN_RHO * u * u
    if alpha > ALPHA_STALL:
        cl = CLA * ALPHA_STALL + CLA_STALL * (alpha - ALPHA_STALL)
        cd = CDA * ALPHA_STALL + CDA_STALL * (alpha - ALPHA_STALL)
    elif alpha < -ALPHA_STALL:
        cl = -CLA * ALPHA_STALL + CLA_STALL * (alpha + ALPHA_STALL)
        cd = CDA * ALPHA_STALL - CDA_STALL * (alpha + ALPHA_STALL)
    else:
        cd = CDA * alpha if alpha > 0 else -CDA * alpha
        cl = CLA * alpha
    n_lift = math.hypot(vel[0], vel[1])          # |-UnitZ x vel|
    if u == 0.0 or n_lift == 0.0:                 # ignition's Normalize() leaves a zero vector zero
        return [0.0, 0.0, 0.0]
    lift, drag = cl * q * FIN_AREA / n_lift, cd * q * FIN_AREA / u
    return [lift * vel[1] - drag * vel[0], -lift * vel[0] - drag * vel[1], -drag * vel[2]]


def hmfossen(nu_r, abs_u=False):
    """[HM] ``damping + cor`` (FRD, N and N m) of ``ApplyHydrodynamicForces``; ``added`` is solved for instead."""
    s = abs(nu_r[0]) if abs_u else nu_r[0]
    D = [[-dl - s * df for dl, df in zip(rl, rf)] for rl, rf in zip(_DL, _DF)]   # ComputeDampingMatrix
    for i in range(6):
        D[i][i] += -_DN[i][i] * abs(nu_r[i])
    ab = _mv(_MA, nu_r)                                                       # ComputeAddedCoriolisMatrix
    Sa, Sb = ([[-x for x in row] for row in _skew(ab[k:k + 3])] for k in (0, 3))
    Ca = [[0.0] * 3 + Sa[i] for i in range(3)] + [Sa[i] + Sb[i] for i in range(3)]
    return [-d - c for d, c in zip(_mv(D, nu_r), _mv(Ca, nu_r))]             # damping + cor


def buoyant_volume(z, no_surface=False, bbox_height=None):
    """[BO] ``GetBuoyancyForce`` (not a surface vessel): submerged volume (m^3) at link height ``z`` (m, ENU)."""
    if no_surface:
        return VOLUME
    if bbox_height is None:
        if z > -0.5 * LENGTH:
            raise ValueError(f"the link is {-z:.3f} m deep: UUV Simulator's near-surface buoyancy needs the link "
                             "bounding box height; pass options={'bbox_height': h} (m) or 'no_surface'")
        return VOLUME
    h = bbox_height
    if z + h / 2 > 0 and z < 0:
        return VOLUME * (abs(z) + h / 2) / h
    if z + h / 2 < 0:
        return VOLUME
    return 0.0


class _Vehicle:
    """The options resolved into the constants of the right-hand side."""

    def __init__(self, opts):
        I_cg = np.diag([INERTIA[0, 0], INERTIA[1, 1], 30.5]) if opts["izz_30_5"] else INERTIA
        self.g = 9.81 if opts["gravity_9_81"] else G_GAZEBO
        self.abs_u, self.no_surface, self.bbox = opts["abs_u_damping"], opts["no_surface"], opts["bbox_height"]
        S = np.array(_skew(R_G))
        I_O = I_cg - MASS * S @ S
        M_RB = np.block([[MASS * np.eye(3), -MASS * S], [MASS * S, I_O]])
        G = np.block([[np.eye(3), np.zeros((3, 3))], [S, np.eye(3)]])         # wrench at the CoG -> about O
        GMA = G @ T6 @ M_A @ T6
        self.G, self.GMA_lin, self.I_O = G.tolist(), GMA[:, :3].tolist(), I_O.tolist()
        self.M_inv = np.linalg.inv(M_RB + GMA).tolist()
        self.current = (T3 @ np.asarray(opts["current"], dtype=float)).tolist()   # ENU, m/s

    def rhs(self, x, cmd):
        """Derivative of ``x = [p ENU, q (FLU->ENU, wxyz), v, w (FLU), fins, rotor]`` under ``cmd``."""
        qw, qx, qy, qz = np.divide(x[3:7], math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)).tolist()
        R = _quat_R((qw, qx, qy, qz))
        v, w, fins, rotor = x[7:10], x[10:13], x[13:17], x[17]
        vc = _mv(zip(*R), self.current)
        v_r = [a - b for a, b in zip(v, vc)]
        tau = _mv(self.G, [t * s for t, s in zip(hmfossen([v_r[0], -v_r[1], -v_r[2], w[0], -w[1], -w[2]],
                                                          self.abs_u), (1, -1, -1, 1, -1, -1))])
        f, m = tau[:3], tau[3:]
        f_w = [-MASS * self.g * R[2][j] for j in range(3)]                   # Gazebo's gravity at the CoG
        B = buoyant_volume(x[2], self.no_surface, self.bbox) * RHO * self.g  # [BO], at the CoB
        f_b = [B * R[2][j] for j in range(3)]
        f = [a + b + c for a, b, c in zip(f, f_w, f_b)]
        m = [a + b + c for a, b, c in zip(m, _cross(_RG, f_w), _cross(_COB, f_b))]
        for (c0, n0, p), delta in zip(_FINS, fins):                          # [FP] OnUpdate, per fin
            cd, sd = math.cos(delta), math.sin(delta)
            c = [cd * a + sd * b for a, b in zip(c0, n0)]                    # fin link x, y: joint frame turned by
            nn = [cd * b - sd * a for a, b in zip(c0, n0)]                   # delta about its z
            vel = [a + b for a, b in zip(v_r, _cross(w, p))]                 # fin link velocity - current
            vel = [sum(map(mul, vel, c)), sum(map(mul, vel, nn)), 0.0]     # in the lift/drag plane
            F_l = lift_drag_two_lines(vel)
            F = [F_l[0] * a + F_l[1] * b for a, b in zip(c, nn)]             # AddRelativeForce (F_l[2] = 0)
            f, m = [a + b for a, b in zip(f, F)], [a + b for a, b in zip(m, _cross(p, F))]
        thrust = ROTOR_CONSTANT * abs(rotor) * rotor                         # [TC] Basic; [TP] (thrust, 0, 0)
        F = [thrust * a for a in _THRUST_AXIS]
        M = _cross(_PT, F)                                                   # at the thruster link origin
        wv, wr = _cross(w, v), _cross(w, _cross(w, _RG))                    # Newton-Euler about O
        wIw, rwv = _cross(w, _mv(self.I_O, w)), _cross(_RG, wv)
        cur = _mv(self.GMA_lin, _cross(w, vc))
        rhs = [f[j] + F[j] - MASS * (wv[j] + wr[j]) for j in range(3)] + \
              [m[j] + M[j] - wIw[j] - MASS * rwv[j] for j in range(3)]
        nu_dot = _mv(self.M_inv, [a - b for a, b in zip(rhs, cur)])
        q_dot = [0.5 * (-qx * w[0] - qy * w[1] - qz * w[2]), 0.5 * (qw * w[0] + qy * w[2] - qz * w[1]),
                 0.5 * (qw * w[1] - qx * w[2] + qz * w[0]), 0.5 * (qw * w[2] + qx * w[1] - qy * w[0])]
        act_dot = [(u - a) / t for u, a, t in zip(cmd, x[13:18], _TAU_ACT)]   # [DY] FirstOrder
        return _mv(R, v) + q_dot + nu_dot + act_dot


def _options(options):
    opts = dict.fromkeys(SWITCHES, False) | {"bbox_height": None, "current": (0.0, 0.0, 0.0)}
    if bad := sorted(set(options or {}) - set(opts)):
        raise ValueError(f"unknown option(s) {', '.join(bad)}; valid: {', '.join(opts)}")
    opts.update(options or {})
    if bad := [k for k in SWITCHES if not isinstance(opts[k], bool)]:
        raise ValueError(f"option(s) {', '.join(bad)} must be True or False")
    if (h := opts["bbox_height"]) is not None and not (isinstance(h, int | float) and math.isfinite(h) and h > 0):
        raise ValueError(f"bbox_height = {h!r}: must be a positive number of metres")
    if (c := np.asarray(opts["current"], dtype=float)).shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"current = {opts['current']!r}: must be 3 finite numbers (m/s, NED)")
    return opts


def _eta_nu(x):
    R_nb = T3 @ np.array(_quat_R(x[3:7])) @ T3                               # FRD -> NED
    euler = [math.atan2(R_nb[2, 1], R_nb[2, 2]), -math.asin(max(-1.0, min(1.0, R_nb[2, 0]))),
             math.atan2(R_nb[1, 0], R_nb[0, 0])]
    return [x[0], -x[1], -x[2], *euler], [x[7], -x[8], -x[9], x[10], -x[11], -x[12]]


def simulate(command, *, seconds, dt, nu0, eta0=(0.0,) * 6, options=None):
    """Integrate the ECA A9 for ``seconds`` (s) at step ``dt`` (s) from ``eta0`` (NED) and ``nu0`` (FRD).

    Returns ``dict(t=(N,), eta=(N, 6), nu=(N, 6))``, every step (the module docstring gives frames, inputs, options).
    """
    opts = _options(options)
    n = int(round(seconds / dt)) if dt > 0 and seconds > 0 else 0
    if n < 1 or abs(n * dt - seconds) > 1e-9 * seconds:
        raise ValueError(f"seconds = {seconds!r}, dt = {dt!r}: need dt > 0 dividing seconds > 0")
    eta0, nu0 = np.asarray(eta0, dtype=float), np.asarray(nu0, dtype=float)
    for name, a in (("eta0", eta0), ("nu0", nu0)):
        if a.shape != (6,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be 6 finite numbers, got {a.tolist()}")
    veh = _Vehicle(opts)
    qw, qx, qy, qz = _quat_zyx(*eta0[3:])                                    # FRD -> NED; T3 R T3 flips y, z
    x = (T3 @ eta0[:3]).tolist() + [qw, qx, -qy, -qz] + (T6 @ nu0).tolist() + [0.0] * 5
    t, eta, nu = np.arange(n + 1) * dt, np.empty((n + 1, 6)), np.empty((n + 1, 6))
    eta[0], nu[0] = _eta_nu(x)
    for i in range(n):
        ui = np.asarray(command(t[i], eta[i].copy(), nu[i].copy()), dtype=float)
        if ui.shape != (5,) or not np.all(np.isfinite(ui)):
            raise ValueError(f"command at t = {t[i]:g} s must give 5 finite numbers (4 fins rad, rotor rad/s), "
                             f"got {np.ravel(ui).tolist()}")
        ui = np.concatenate([np.clip(ui[:4], -FIN_LIMIT, FIN_LIMIT), ui[4:]]).tolist()   # [FP] joint limits
        k1 = veh.rhs(x, ui)
        k2 = veh.rhs([a + 0.5 * dt * b for a, b in zip(x, k1)], ui)
        k3 = veh.rhs([a + 0.5 * dt * b for a, b in zip(x, k2)], ui)
        k4 = veh.rhs([a + dt * b for a, b in zip(x, k3)], ui)
        x = [a + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        x[3:7] = [c / math.sqrt(sum(c * c for c in x[3:7])) for c in x[3:7]]
        eta[i + 1], nu[i + 1] = _eta_nu(x)
        eta[i + 1, 3:] = eta[i, 3:] + (eta[i + 1, 3:] - eta[i, 3:] + math.pi) % (2 * math.pi) - math.pi  # unwrap
    return {"t": t, "eta": eta, "nu": nu}
