"""Independent 6-DOF reference models (Fossen notation) for the ECA A9 and NPS AUV.

Written from the published sources only -- nothing is imported from ``auv_mujoco``.
Integrated with ``scipy.integrate.solve_ivp``; the project's tests compare MuJoCo
trajectories against these.

Conventions
-----------
Interface (MuJoCo frames):
  * world: x, y horizontal, z UP, sea surface z = 0;
  * body: FLU (x forward, y port/left, z up), origin CO (ECA: CG; NPS: CB);
  * ``pos``: world position of CO; ``quat``: unit quaternion (w, x, y, z) rotating
    body FLU vectors into the world frame; ``nu``: body FLU [u, v, w, p, q, r],
    absolute (relative to ground), linear velocity of the point CO;
  * ``act``: actuator states (ECA: 4 fin angles rad, rotor speed rad/s;
    NPS: rudder, stern planes, bow port, bow starboard (rad), propeller rpm).
Internal (Fossen): world NED-like = diag(1,-1,-1) world_MJ (z down), body FRD =
diag(1,-1,-1) body FLU; 6-vectors convert with T = diag(1,-1,-1,1,-1,-1); rotation
matrices R_NED = T3 R_MJ T3, i.e. quaternion (w, x, -y, -z).

Kinetics (Fossen 2021, eqs. 3.x / 6.x), nu_r = nu - nu_c, nu_c = [R^T V_c; 0]:
  (M_RB + M_A) nu_dot = -C_RB(nu) nu - C_A(nu_r) nu_r [ECA only]
                         + tau(nu_r, act) - g(eta) + M_A nu_c_dot,
  nu_c_dot = [-omega x nu_c_lin; 0]  (current constant in the world frame).
Attitude is integrated as a quaternion (q_dot = 1/2 q * (0, omega)).
"""
import numpy as np
from scipy.integrate import solve_ivp

T3 = np.diag([1.0, -1.0, -1.0])          # FLU <-> FRD, MJ world <-> NED
T6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
T_ACT = 0.1                               # actuator time constant (both vehicles)


# ----------------------------------------------------------------- math helpers
def skew(a):
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a, b):
    """a x b for 3-vectors (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def quat_to_rotm(q):
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _quat_flip(q):
    """MuJoCo (FLU->world z-up) quaternion <-> Fossen (FRD->NED) quaternion."""
    q = np.asarray(q, float)
    return q * np.array([1.0, 1.0, -1.0, -1.0])


def quat_to_euler_zyx(q, frame="mujoco"):
    """ZYX Euler angles (roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll).

    ``q``: (4,) or (N, 4) wxyz MuJoCo quaternion (FLU -> world z-up).
    frame="mujoco": angles of that rotation as is (pitch > 0 = nose DOWN, since
    body y points to port; yaw > 0 = counter-clockwise seen from above).
    frame="ned": Fossen's phi, theta, psi (FRD -> NED; theta > 0 = nose UP,
    psi > 0 = clockwise from above) -- equals (roll, -pitch, -yaw) of "mujoco".
    Returns array (3,) or (N, 3).
    """
    single = np.ndim(q) == 1
    q = np.atleast_2d(np.asarray(q, float))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    if frame == "ned":
        q = _quat_flip(q)
    elif frame != "mujoco":
        raise ValueError(frame)
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out = np.stack([roll, pitch, yaw], axis=1)
    return out[0] if single else out


# ------------------------------------------------------- generic Fossen matrices
def M_rb(m, r_g, I_o):
    """Fossen (3.44): M_RB about CO, CG at r_g from CO, I_o inertia about CO."""
    return np.block([[m * np.eye(3), -m * skew(r_g)], [m * skew(r_g), I_o]])


def C_rb(m, r_g, I_o, nu):
    """Fossen 2021 (3.63), linear-velocity-independent form (valid for absolute nu)."""
    w = nu[3:]
    Sw, Sg = skew(w), skew(r_g)
    C = np.empty((6, 6))
    C[:3, :3], C[:3, 3:] = m * Sw, -m * Sw @ Sg
    C[3:, :3], C[3:, 3:] = m * Sg @ Sw, -skew(I_o @ w)
    return C


def C_a(MA, nu):
    """Added-mass Coriolis/centripetal matrix for symmetric M_A (Fossen 6.x)."""
    a1 = MA[:3, :3] @ nu[:3] + MA[:3, 3:] @ nu[3:]
    a2 = MA[3:, :3] @ nu[:3] + MA[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = C[3:, :3] = -skew(a1)
    C[3:, 3:] = -skew(a2)
    return C


def minus_g(R, W, B, r_g, r_b):
    """-g(eta): restoring forces/moments in FRD, R = R_FRD->NED (z down)."""
    f_g = R.T @ np.array([0.0, 0.0, W])
    f_b = -R.T @ np.array([0.0, 0.0, B])
    return np.concatenate([f_g + f_b, cross(r_g, f_g) + cross(r_b, f_b)])


def _rpy_to_R(roll, pitch, yaw):
    """URDF fixed-axis rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch),
                              np.sin(pitch), np.cos(yaw), np.sin(yaw))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


# ==================================================================== ECA A9
# Source: UUV Simulator eca_a9 model (eca_a9_description/urdf/eca_a9_base.xacro,
# eca_a9_snippets.xacro; uuv_gazebo_plugins HydrodynamicModel/LiftDrag/Thruster),
# as transcribed in shared/reference/vehicles/eca_a9_uuvsim.yaml.
class _EcaA9:
    name = "eca_a9"
    # mass properties (eca_a9_base.xacro): CO = CG
    m = 69.7
    # Published diag(0.6, 30, 35) violates Ixx + Iyy >= Izz (no physical body, MuJoCo refuses it); the model
    # uses Izz = 30.5 kg m^2 (models/eca_a9/README.md), and so does this reference.
    I_o = np.diag([0.6, 30.0, 30.5])
    r_g = np.zeros(3)
    rho, grav, volume = 1027.0, 9.81, 0.06799987704121499
    W = m * grav
    B = rho * grav * volume
    r_b = np.array([0.0, 0.0, -0.06])          # FRD (= +0.06 up in FLU)
    # added mass (eca_a9_base.xacro <added_mass>, FRD; diagonal so same in FLU)
    MA = np.diag([4.0, 95.0, 75.0, 0.4, 27.0, 32.0])
    use_CA = True
    # linear_damping_forward_speed, already "pre-multiplied by -1" (FRD)
    DF = np.array([[-8.0, 0, 0, 0, 0, 0],
                   [0, -162.0, 0, 0, 0, 150.0],
                   [0, 0, -108.0, 0, -100.0, 0],
                   [0, 0, 0, -13.0, 0, 0],
                   [0, 0, 37.0, 0, -20.0, 0],
                   [0, -34.0, 0, 0, 0, -32.0]])
    # fins (eca_a9_base.xacro joint origins, FLU) and LiftDragTwoLines (snippets)
    fin_xyz = np.array([[-0.70777, -0.07876, 0.078586],
                        [-0.70777, -0.07876, -0.078586],
                        [-0.70777, 0.07876, -0.078586],
                        [-0.70777, 0.07876, 0.078586]])
    fin_rpy = np.array([[0.7904, -0.0998, -0.1003],
                        [2.3512, 0.0998, -0.1003],
                        [-2.3512, 0.0998, 0.1003],
                        [-0.7904, -0.0998, 0.1003]])
    fin_R = np.array([_rpy_to_R(*rpy) for rpy in fin_rpy])   # cols: chord, normal, span
    fin_area, fin_cla, fin_alpha_stall = 0.04155, 13.98, 0.174533
    # thruster (thruster_module_first_order_basic_fcn_macro); flipped: +cmd = forward
    rotor_constant = 0.000049
    cmd_max = np.array([1.3963, 1.3963, 1.3963, 1.3963, 1500.0])

    def fin_forces_flu(self, v_lin, omega, act):
        """Sum of fin forces and moments about CO, FLU, from relative velocities (FLU)."""
        F_tot, M_tot = np.zeros(3), np.zeros(3)
        for i in range(4):
            c, n = self.fin_R[i][:, 0], self.fin_R[i][:, 1]
            d = act[i]
            c2 = np.cos(d) * c + np.sin(d) * n          # deflected chord
            n2 = -np.sin(d) * c + np.cos(d) * n         # deflected normal
            p = self.fin_xyz[i]
            v = v_lin + cross(omega, p)              # fin velocity through water
            vx, vy = v @ c2, v @ n2
            vL = np.hypot(vx, vy)
            if vL < 1e-9:
                continue
            alpha = np.arctan2(vy, vx)
            if alpha > np.pi / 2:
                alpha -= np.pi
            elif alpha < -np.pi / 2:
                alpha += np.pi
            if abs(alpha) <= self.fin_alpha_stall:
                CL = self.fin_cla * alpha
            else:
                CL = np.sign(alpha) * self.fin_cla * self.fin_alpha_stall
            qdyn = 0.5 * self.rho * vL ** 2
            F = CL * qdyn * self.fin_area * (vy * c2 - vx * n2) / vL
            F_tot += F
            M_tot += cross(p, F)
        return F_tot, M_tot

    def tau(self, nu_r, nu, act):
        # damping with the project's |u_r| (dissipative also in reverse)
        tau = abs(nu_r[0]) * (self.DF @ nu_r)
        F, Mf = self.fin_forces_flu(T3 @ nu_r[:3], T3 @ nu[3:], act)
        tau = tau + np.concatenate([T3 @ F, T3 @ Mf])
        w = act[4]
        tau[0] += self.rotor_constant * w * abs(w)      # on the x axis: no moment
        return tau


# ==================================================================== NPS AUV
# Source: Healey & Lienard (1993) as implemented in Fossen's MSS toolbox,
# CRAFT/AUV/models/npsauv.m (Fossen 2024, rev. 2025); see nps_auv_mss.yaml.
class _NpsAuv:
    name = "nps_auv"
    L, rho, grav = 5.3, 1025.0, 9.81
    W = B = 53400.0
    m = W / grav
    r_g = np.array([0.0, 0.0, 0.061])          # FRD, CG below CO (= CB)
    r_b = np.zeros(3)
    Ix, Iy, Iz, Ixy, Iyz, Ixz = 2038.0, 13587.0, 13587.0, -13.58, -13.58, -13.58
    I_o = np.array([[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]])
    use_CA = False                              # Healey coefficients include it
    cmd_max = np.array([np.deg2rad(20)] * 4 + [1500.0])
    # non-dimensional hydrodynamic derivatives (npsauv.m)
    Xpp, Xqq, Xrr, Xpr = 7.0e-3, -1.5e-2, 4.0e-3, 7.5e-4
    Xudot, Xwq, Xvp, Xvr = -7.6e-3, -2.0e-1, -3.0e-3, 2.0e-2
    Xqds, Xqdb2, Xrdr, Xvv = 2.5e-2, -1.3e-3, -1.0e-3, 5.3e-2
    Xww, Xvdr, Xwds, Xwdb2 = 1.7e-1, 1.7e-3, 4.6e-2, 0.5e-2
    Xdsds, Xdrdr, Xqdsn, Xwdsn, Xdsdsn = -1.0e-2, -1.0e-2, 2.0e-3, 3.5e-3, -1.6e-3
    Ypdot, Yrdot, Ypq, Yqr = 1.2e-4, 1.2e-3, 4.0e-3, -6.5e-3
    Yvdot, Yp, Yr, Yvq = -5.5e-2, 3.0e-3, 3.0e-2, 2.4e-2
    Ywp, Ywr, Yv, Yvw, Ydr = 2.3e-1, -1.9e-2, -1.0e-1, 6.8e-2, 2.7e-2
    Zqdot, Zpp, Zpr, Zrr = -6.8e-3, 1.3e-4, 6.7e-3, -7.4e-3
    Zwdot, Zq, Zvp, Zvr = -2.4e-1, -1.4e-1, -4.8e-2, 4.5e-2
    Zw, Zvv, Zds, Zdb2 = -3.0e-1, -6.8e-2, -7.3e-2, -1.3e-2
    Zqn, Zwn, Zdsn = -2.9e-3, -5.1e-3, -1.0e-2
    Kpdot, Krdot, Kpq, Kqr = -1.0e-3, -3.4e-5, -6.9e-5, 1.7e-2
    Kvdot, Kp, Kr, Kvq = 1.2e-4, -1.1e-2, -8.4e-4, -5.1e-3
    Kwp, Kwr, Kv, Kvw = -1.3e-4, 1.4e-2, 3.1e-3, -1.9e-1
    Kdb2, Kpn, Kprop = 0.0, -5.7e-4, 0.0
    Mqdot, Mpp, Mpr, Mrr = -1.7e-2, 5.3e-5, 5.0e-3, 2.9e-3
    Mwdot, Muq, Mvp, Mvr = -6.8e-3, -6.8e-2, 1.2e-3, 1.7e-2
    Muw, Mvv, Mds, Mdb2 = 1.0e-1, -2.6e-2, -4.1e-2, 3.5e-3
    Mqn, Mwn, Mdsn = -1.6e-3, -2.9e-3, -5.2e-3
    Npdot, Nrdot, Npq, Nqr = -3.4e-5, -3.4e-3, -2.1e-2, 2.7e-3
    Nvdot, Np, Nr, Nvq = 1.2e-3, -8.4e-4, -1.6e-2, -1.0e-2
    Nwp, Nwr, Nv, Nvw = -1.7e-2, 7.4e-3, -7.4e-3, -2.7e-2
    Ndr, Nprop = -1.3e-2, 0.0
    Cd0 = 0.00385
    # crossflow drag (npsauv.m strip theory)
    Cdy, Cdz, Hx, Bx = 0.5, 0.6, 0.53, 0.53
    x_strip = -L / 2 + np.arange(11) * L / 10
    dx_strip = L / 10

    def __init__(self):
        L, rho = self.L, self.rho
        self.r2, self.r3, self.r4, self.r5 = (0.5 * rho * L ** k for k in (2, 3, 4, 5))
        MAp = -np.array([
            [self.Xudot, 0, 0, 0, 0, 0],
            [0, self.Yvdot, 0, self.Ypdot, 0, self.Yrdot],
            [0, 0, self.Zwdot, 0, self.Zqdot, 0],
            [0, self.Kvdot, 0, self.Kpdot, 0, self.Krdot],
            [0, 0, self.Mwdot, 0, self.Mqdot, 0],
            [0, self.Nvdot, 0, self.Npdot, 0, self.Nrdot]])
        Tinv = np.diag([1, 1, 1, L, L, L])
        self.MA = self.r3 * Tinv @ MAp @ Tinv

    def tau(self, nu_r, nu, act):
        s = self
        r2, r3, r4, r5, L = s.r2, s.r3, s.r4, s.r5, s.L
        u, v, w = nu_r[:3]
        p, q, r = nu[3:]
        # hydrodynamic forces (MSS X_h..N_h without the rigid-body terms)
        X = (r2 * (s.Xvv * v * v + s.Xww * w * w)
             + r3 * (s.Xvr * v * r + s.Xwq * w * q + s.Xvp * v * p)
             + r4 * (s.Xqq * q * q + s.Xrr * r * r + s.Xpr * p * r + s.Xpp * p * p))
        Y = (r2 * (s.Yv * u * v + s.Yvw * v * w)
             + r3 * (s.Yp * u * p + s.Yr * u * r + s.Yvq * v * q + s.Ywp * w * p + s.Ywr * w * r)
             + r4 * (s.Ypq * p * q + s.Yqr * q * r))
        Z = (r2 * (s.Zw * u * w + s.Zvv * v * v)
             + r3 * (s.Zq * u * q + s.Zvp * v * p + s.Zvr * v * r)
             + r4 * (s.Zpp * p * p + s.Zpr * p * r + s.Zrr * r * r))
        K = (r3 * (s.Kv * u * v + s.Kvw * v * w)
             + r4 * (s.Kp * u * p + s.Kr * u * r + s.Kvq * v * q + s.Kwp * w * p + s.Kwr * w * r)
             + r5 * (s.Kpq * p * q + s.Kqr * q * r))
        M = (r3 * (s.Muw * u * w + s.Mvv * v * v)
             + r4 * (s.Muq * u * q + s.Mvp * v * p + s.Mvr * v * r)
             + r5 * (s.Mpp * p * p + s.Mpr * p * r + s.Mrr * r * r))
        N = (r3 * (s.Nv * u * v + s.Nvw * v * w)
             + r4 * (s.Np * u * p + s.Nr * u * r + s.Nvq * v * q + s.Nwp * w * p + s.Nwr * w * r)
             + r5 * (s.Npq * p * q + s.Nqr * q * r))
        # control forces
        dr, ds, dbp, dbs = act[:4]
        n_p = act[4] / 60.0 * 2.0 * np.pi
        u_e = u if abs(u) >= 1e-9 else np.copysign(1e-9, u)
        prop = 0.012 * n_p / u_e
        Ct = 0.008 * L ** 2 * abs(prop) * prop / 2
        Ct1 = 0.008 * L ** 2 / 2
        # max(.,0): guard (not in MSS) against sqrt of a negative for strong reverse prop
        eps = -1.0 + np.sign(n_p) / np.sign(u_e) * (
            (np.sqrt(max(Ct + 1.0, 0.0)) - 1.0) / (np.sqrt(Ct1 + 1.0) - 1.0))
        a = 0.012 * n_p
        X_prop = r2 * s.Cd0 * (a * abs(a) - u * abs(u))  # = MSS r2 u^2 Xprop for u > 0
        X += (r3 * (s.Xrdr * u * r * dr + (s.Xqds * ds + s.Xqdb2 * dbp + s.Xqdb2 * dbs) * u * q)
              + r2 * (s.Xvdr * u * v * dr + (s.Xwds * ds + s.Xwdb2 * dbs + s.Xwdb2 * dbp) * u * w
                      + (s.Xdsds * ds ** 2 + s.Xdrdr * dr ** 2) * u * u)
              + r3 * s.Xqdsn * u * q * ds * eps
              + r2 * (s.Xwdsn * u * w * ds + s.Xdsdsn * u * u * ds ** 2) * eps + X_prop)
        Y += r2 * s.Ydr * u * u * dr
        Z += (r2 * u * u * (s.Zds * ds + s.Zdb2 * dbs + s.Zdb2 * dbp)
              + r3 * s.Zqn * u * q * eps + r2 * (s.Zwn * u * w + s.Zdsn * u * u * ds) * eps)
        K += (r4 * s.Kpn * u * p * eps + r3 * u ** 3 * s.Kprop
              + r3 * u * u * (s.Kdb2 * dbp + s.Kdb2 * dbs))
        M += (r4 * s.Mqn * u * q * eps + r3 * (s.Mwn * w * u + s.Mdsn * u * u * ds) * eps
              + r3 * u * u * (s.Mds * ds + s.Mdb2 * dbp + s.Mdb2 * dbs))
        N += r3 * u * u * s.Nprop + r3 * u * u * s.Ndr * dr
        # crossflow drag: strip forces and their moments about CO
        xk = s.x_strip
        vk, wk = v + xk * r, w - xk * q
        Ucf = np.sqrt(vk ** 2 + wk ** 2) + 1e-6
        term = s.Cdy * s.Hx * vk ** 2 + s.Cdz * s.Bx * wk ** 2
        dY = -(s.rho / 2) * s.dx_strip * term * vk / Ucf
        dZ = -(s.rho / 2) * s.dx_strip * term * wk / Ucf
        Y += dY.sum()
        Z += dZ.sum()
        M += np.sum(-xk * dZ)
        N += np.sum(xk * dY)
        return np.array([X, Y, Z, K, M, N])


_VEHICLES = {"eca_a9": _EcaA9, "nps_auv": _NpsAuv}
_CACHE = {}


def _vehicle(name):
    if name not in _VEHICLES:
        raise ValueError(f"unknown vehicle {name!r}; expected one of {sorted(_VEHICLES)}")
    if name not in _CACHE:
        veh = _VEHICLES[name]()
        veh.M = M_rb(veh.m, veh.r_g, veh.I_o) + veh.MA
        veh.Minv = np.linalg.inv(veh.M)
        _CACHE[name] = veh
    return _CACHE[name]


# ------------------------------------------------------------------ dynamics
def _rhs(t, x, veh, ctrl, Vc_ned):
    """State x = [p_NED(3), q_FRD->NED(4, wxyz), nu_FRD(6), act(5)]."""
    quat = x[3:7] / np.linalg.norm(x[3:7])
    R = quat_to_rotm(quat)
    nu, act = x[7:13], x[13:18]
    omega = nu[3:]
    cmd = np.clip(np.asarray(ctrl(t), float), -veh.cmd_max, veh.cmd_max)
    nu_c = np.concatenate([R.T @ Vc_ned, np.zeros(3)])
    nu_r = nu - nu_c
    nu_c_dot = np.concatenate([-cross(omega, nu_c[:3]), np.zeros(3)])
    f = (-C_rb(veh.m, veh.r_g, veh.I_o, nu) @ nu + veh.tau(nu_r, nu, act)
         + minus_g(R, veh.W, veh.B, veh.r_g, veh.r_b) + veh.MA @ nu_c_dot)
    if veh.use_CA:
        f -= C_a(veh.MA, nu_r) @ nu_r
    nu_dot = veh.Minv @ f
    p_dot = R @ nu[:3]
    q_dot = 0.5 * quat_mul(quat, np.concatenate([[0.0], omega]))
    q_dot += (1.0 - x[3:7] @ x[3:7]) * x[3:7]           # soft norm stabilisation
    act_dot = (cmd - act) / T_ACT
    return np.concatenate([p_dot, q_dot, nu_dot, act_dot])


def simulate(vehicle, t_end, ctrl_fn, *, pos0, quat0, nu0, act0=None,
             current_world=(0.0, 0.0, 0.0), t_eval=None, rtol=1e-9, atol=1e-9,
             breakpoints=None, method="DOP853"):
    """Integrate the reference model; all inputs/outputs in MuJoCo frames (see module doc).

    ``breakpoints``: times where ctrl_fn changes; the integration is split there and
    within each segment ctrl_fn is sampled strictly inside the segment.
    Returns dict t (N,), pos (N,3), quat (N,4) wxyz, nu (N,6) FLU, act (N,5).
    """
    veh = _vehicle(vehicle)
    t_end = float(t_end)
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, int(round(t_end / 0.1)) + 1)
    t_eval = np.asarray(t_eval, float)
    if (t_eval.ndim != 1 or len(t_eval) == 0 or np.any(np.diff(t_eval) <= 0)
            or t_eval[0] < 0 or t_eval[-1] > t_end + 1e-9 * max(1.0, t_end)):
        raise ValueError("t_eval must be strictly increasing within [0, t_end]")
    t_end = max(t_end, float(t_eval[-1]))
    act0 = np.zeros(5) if act0 is None else np.asarray(act0, float)
    q0 = np.asarray(quat0, float)
    x = np.concatenate([T3 @ np.asarray(pos0, float), _quat_flip(q0 / np.linalg.norm(q0)),
                        T6 @ np.asarray(nu0, float), act0])
    Vc_ned = T3 @ np.asarray(current_world, float)

    edges = [0.0] + sorted(float(b) for b in (breakpoints or []) if 0.0 < b < t_end) + [t_end]
    edges = [e for i, e in enumerate(edges) if i == 0 or e > edges[i - 1]]
    ys = []
    if t_eval[0] == 0.0:
        ys.append((1, x.copy()))
    for a, b in zip(edges[:-1], edges[1:]):
        lo, hi = a + 1e-9 * (b - a), b - 1e-9 * (b - a)
        def ctrl(t, lo=lo, hi=hi):
            return ctrl_fn(min(max(t, lo), hi))

        mask = (t_eval > a) & (t_eval <= b)
        te = np.union1d(t_eval[mask], [b])
        sol = solve_ivp(_rhs, (a, b), x, method=method, t_eval=te, rtol=rtol, atol=atol,
                        args=(veh, ctrl, Vc_ned))
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{a}, {b}]: {sol.message}")
        keep = np.isin(te, t_eval[mask])
        ys.append((int(mask.sum()), sol.y[:, keep].T))
        x = sol.y[:, -1].copy()
        x[3:7] /= np.linalg.norm(x[3:7])
    Y = np.vstack([np.atleast_2d(y) for n, y in ys if n > 0]) if ys else np.zeros((0, 18))
    quat = Y[:, 3:7] / np.linalg.norm(Y[:, 3:7], axis=1, keepdims=True)
    return {"t": t_eval.copy(),
            "pos": Y[:, 0:3] @ T3,
            "quat": _quat_flip(quat),
            "nu": Y[:, 7:13] @ T6,
            "act": Y[:, 13:18].copy()}


def energy(vehicle, pos, quat, nu):
    """Mechanical energy 1/2 nu^T M nu + W h_G - B h_B (MuJoCo frames, per sample)."""
    veh = _vehicle(vehicle)
    pos, quat, nu = np.atleast_2d(pos), np.atleast_2d(quat), np.atleast_2d(nu)
    out = []
    for p, q, n in zip(pos, quat, nu):
        R = quat_to_rotm(q)
        n_frd = T6 @ n
        h_g = (p + R @ (T3 @ veh.r_g))[2]
        h_b = (p + R @ (T3 @ veh.r_b))[2]
        out.append(0.5 * n_frd @ veh.M @ n_frd + veh.W * h_g - veh.B * h_b)
    return np.array(out)
