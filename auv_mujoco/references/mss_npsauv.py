"""Literal Python port of Fossen's MSS ``npsauv.m`` (NPS AUV, Healey & Lienard 1993) with MSS's own ``rk4.m``.

Source (github.com/cybergalactic/MSS): ``CRAFT/AUV/models/npsauv.m`` at commit
108ceda48c5f97cc1cfb27a631610940d5307a8f (Fossen 2024-06-03, revised 2025-06-05 "Corrected the sign of Cz"),
ported line by line; MSS's GNC helpers it calls are in :mod:`.mss_gnc` (``rk4.m``: ``ui`` held over each step, as
``SIMnpsauv.m`` calls it). Nothing here is shared with the plant (``auv_mujoco.hydro``).

Versions compared:

* ``VESSELS/models/npsauv.m`` (commit 4fc5fbc2e...): the same file before MSS moved it, without the 2025-06-05
  revision: ``tau_crossflow = rho/2 [0 -Cy +Cz 0 -Cm -Cn]``. ``crossflow_heave="2024-06-03"`` selects it.
* ``VESSELS/npsauv.m`` (commit 2a04df5d..., Lauvdal 1994, revised to 2019): rho = 1000 kg/m^3, g = 9.8 m/s^2,
  m = 5454.54 kg, six inputs (top/bottom bow plane ``delta_b``), no actuator dynamics, ``inv(M)`` hard-coded to four
  digits, crossflow strips ``0.5 (0.6 (v + xL r)^2 + 0.6 (w - xL q)^2)`` without Hx, Bx. Not ported. Its rigid-body
  terms have the standard Newton-Euler signs.

The 2024 rewrite differs from the standard Newton-Euler form in two rigid-body terms (options; the default first):

* heave, ``Z_h``: ``+ mass*(v_r p - u_r q + ...)`` (MSS, as paper 001's appendix ``m[w_dot + uq - vp ...]``);
  the standard form is ``- mass*(...)``. ``heave_rigid_body = "mss" | "standard"``.
* pitch, ``M_h``: ``-(Iz - Ix) p r``; Euler's equation gives ``+(Iz - Ix) p r`` (so do paper 001 and the 2019 file).
  It vanishes in the vertical plane (p = r = 0). ``pitch_rigid_body = "mss" | "standard"``.

Our plant's documented choices (``auv_mujoco/hydro/model/healey.py``, ``models/nps_auv/README.md``), also as options:
``propulsion = "mss" | "plant"`` (``r2 u_r^2 Xprop`` or ``r2 Cd0 (a|a| - u|u|)``, a = 0.012 n), ``u_min = "mss" |
"plant"`` (``u + 1e-10`` or ``|u| >= 1e-9`` in ``prop`` and ``epsilon``, no 1e-10 in its denominator, ``Ct + 1``
clamped at 0), ``crossflow_pitch = "mss" | "strip_moment"`` (``-Cm`` with ``(w_r + xL q)`` or the moment of the strip
forces, ``+rho/2 sum drag (w_r - xL q) xL``). :data:`PLANT_FORM` switches all of them to the plant's.

State ``x = [u v w p q r xpos ypos zpos phi theta psi delta_r delta_s delta_bp delta_bs n]`` (FRD m/s, rad/s; NED
m; rad; rad; rpm), input ``ui = [delta_r delta_s delta_bp delta_bs n]`` (rad, rpm) through MSS's 0.1 s lag.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mujoco.references.mss_gnc import Smtrx, eulerang, gvect, rk4, sat, sign

#: Option -> allowed values; the first is the default (literal MSS).
OPTIONS = {
    "heave_rigid_body": ("mss", "standard"),
    "pitch_rigid_body": ("mss", "standard"),
    "propulsion": ("mss", "plant"),
    "u_min": ("mss", "plant"),
    "crossflow_pitch": ("mss", "strip_moment"),
    "crossflow_heave": ("2025-06-05", "2024-06-03"),
}
#: Our plant's form: the standard rigid body and every documented choice of ``auv_mujoco/hydro/model/healey.py``.
PLANT_FORM = {"heave_rigid_body": "standard", "pitch_rigid_body": "standard", "propulsion": "plant",
              "u_min": "plant", "crossflow_pitch": "strip_moment"}

# ---- AUV parameters (npsauv.m) ----
L = 5.3;    g = 9.81                                      # noqa: E702  m, m/s^2
xG = 0;     yG = 0;     zG = 0.061                        # noqa: E702  m, CG from CO (FRD)
xB = 0;     yB = 0;     zB = 0                            # noqa: E702  m, CB = CO
W = 53400;  B = 53400                                     # noqa: E702  N
rho = 1025; mass = W / g                                  # noqa: E702  kg/m^3, kg
Ix = 2038;  Iy = 13587;  Iz = 13587                       # noqa: E702  kg m^2 about CO
Ixy = -13.58; Iyz = -13.58; Ixz = -13.58                  # noqa: E702  kg m^2
Cdy = 0.5;  Cdz = 0.6                                     # noqa: E702  crossflow drag coefficients
r_bb = np.array([xB, yB, zB], dtype=float)
r_bg = np.array([xG, yG, zG], dtype=float)

# Prime-scaling variables (Fossen 2021, Appendix D.2)
Tinv = np.diag([1, 1, 1, L, L, L])
r2 = (1 / 2) * rho * L**2
r3 = (1 / 2) * rho * L**3
r4 = (1 / 2) * rho * L**4
r5 = (1 / 2) * rho * L**5

# Nondimensional mass and hydrodynamic derivatives
m = mass / r3

Xpp = 7.0e-3;   Xqq = -1.5e-2;   Xrr = 4.0e-3;    Xpr = 7.5e-4            # noqa: E702
Xudot = -7.6e-3; Xwq = -2.0e-1;  Xvp = -3.0e-3;   Xvr = 2.0e-2            # noqa: E702
Xqds = 2.5e-2;  Xqdb2 = -1.3e-3; Xrdr = -1.0e-3;  Xvv = 5.3e-2            # noqa: E702
Xww = 1.7e-1;   Xvdr = 1.7e-3;   Xwds = 4.6e-2;   Xwdb2 = 0.5e-2          # noqa: E702
Xdsds = -1.0e-2; Xdrdr = -1.0e-2; Xqdsn = 2.0e-3                         # noqa: E702
Xwdsn = 3.5e-3; Xdsdsn = -1.6e-3                                          # noqa: E702

Ypdot = 1.2e-4; Yrdot = 1.2e-3;  Ypq = 4.0e-3;    Yqr = -6.5e-3           # noqa: E702
Yvdot = -5.5e-2; Yp = 3.0e-3;    Yr = 3.0e-2;     Yvq = 2.4e-2            # noqa: E702
Ywp = 2.3e-1;   Ywr = -1.9e-2;   Yv = -1.0e-1;    Yvw = 6.8e-2            # noqa: E702
Ydr = 2.7e-2

Zqdot = -6.8e-3; Zpp = 1.3e-4;   Zpr = 6.7e-3;    Zrr = -7.4e-3           # noqa: E702
Zwdot = -2.4e-1; Zq = -1.4e-1;   Zvp = -4.8e-2;   Zvr = 4.5e-2            # noqa: E702
Zw = -3.0e-1;   Zvv = -6.8e-2;   Zds = -7.3e-2;   Zdb2 = -1.3e-2          # noqa: E702
Zqn = -2.9e-3;  Zwn = -5.1e-3;   Zdsn = -1.0e-2                           # noqa: E702

Kpdot = -1.0e-3; Krdot = -3.4e-5; Kpq = -6.9e-5;  Kqr = 1.7e-2            # noqa: E702
Kvdot = 1.2e-4; Kp = -1.1e-2;    Kr = -8.4e-4;    Kvq = -5.1e-3           # noqa: E702
Kwp = -1.3e-4;  Kwr = 1.4e-2;    Kv = 3.1e-3;     Kvw = -1.9e-1           # noqa: E702
Kdb2 = 0;       Kpn = -5.7e-4;   Kprop = 0                                # noqa: E702

Mqdot = -1.7e-2; Mpp = 5.3e-5;   Mpr = 5.0e-3;    Mrr = 2.9e-3            # noqa: E702
Mwdot = -6.8e-3; Muq = -6.8e-2;  Mvp = 1.2e-3;    Mvr = 1.7e-2            # noqa: E702
Muw = 1.0e-1;   Mvv = -2.6e-2;   Mds = -4.1e-2;   Mdb2 = 3.5e-3           # noqa: E702
Mqn = -1.6e-3;  Mwn = -2.9e-3;   Mdsn = -5.2e-3                           # noqa: E702

Npdot = -3.4e-5; Nrdot = -3.4e-3; Npq = -2.1e-2;  Nqr = 2.7e-3            # noqa: E702
Nvdot = 1.2e-3; Np = -8.4e-4;    Nr = -1.6e-2;    Nvq = -1.0e-2           # noqa: E702
Nwp = -1.7e-2;  Nwr = 7.4e-3;    Nv = -7.4e-3;    Nvw = -2.7e-2           # noqa: E702
Ndr = -1.3e-2;  Nprop = 0                                                 # noqa: E702


# Rigid-body and added mass matrices (Fossen 2021, Chapter 3)
I_g = np.array([[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]], dtype=float)
MRB = np.block([[mass * np.eye(3), -mass * Smtrx(r_bg)], [mass * Smtrx(r_bg), I_g]])
MA = -np.array([[Xudot, 0, 0, 0, 0, 0],
                [0, Yvdot, 0, Ypdot, 0, Yrdot],
                [0, 0, Zwdot, 0, Zqdot, 0],
                [0, Kvdot, 0, Kpdot, 0, Krdot],
                [0, 0, Mwdot, 0, Mqdot, 0],
                [0, Nvdot, 0, Npdot, 0, Nrdot]], dtype=float)
MA = r3 * Tinv @ MA @ Tinv
M = MRB + MA
_Minv = np.linalg.inv(M)  # M \ b of every call, factored once (M is constant)

max_u = np.array([math.radians(20)] * 4 + [1500.0])  # rad, rpm
T_actuator = 0.1  # s, unified actuator time constant
Cd0 = 0.00385
eps_prop = 1e-10  # avoid dividing by zero
dxL = L / 10  # section length
epsilon_drag = 1e-6  # avoid dividing by zero
Hx = 0.53  # m, average height of submerged body
Bx = 0.53  # m, average width of submerged body
_SECTIONS = tuple(-L / 2 + k * dxL for k in range(11))  # for xL = -L/2:dxL:L/2


def check_options(options) -> dict:
    """The full option set (defaults: literal MSS); an unknown name or value raises ``ValueError`` naming it."""
    opts = {k: v[0] for k, v in OPTIONS.items()}
    for k, v in dict(options or {}).items():
        if k not in OPTIONS:
            raise ValueError(f"unknown option '{k}'; valid options: {', '.join(OPTIONS)}")
        if v not in OPTIONS[k]:
            raise ValueError(f"option {k} = {v!r}: must be one of {OPTIONS[k]}")
        opts[k] = v
    return opts


def npsauv(x, ui, Vc=0.0, betaVc=0.0, w_c=0.0, opts=None):
    """``xdot`` (17,) of ``npsauv.m`` at state ``x`` and command ``ui``; ``opts`` from :func:`check_options`."""
    o = opts or check_options(None)
    x = np.asarray(x, dtype=float)
    ui = np.asarray(ui, dtype=float)
    if len(x) != 17:
        raise ValueError("x-vector must have dimension 17!")
    if len(ui) != 5:
        raise ValueError("u-vector must have dimension 5!")
    # Dimensional states
    u, v, w, p, q, r = x[:6].tolist()
    phi, theta, psi = x[9:12].tolist()
    u_actual = x[12:17]
    # Ocean currents expressed in BODY, nu_c = [u_c v_c w_c 0 0 0]'
    u_c = Vc * math.cos(betaVc - psi)
    v_c = Vc * math.sin(betaVc - psi)
    u_r = u - u_c  # Relative velocities
    v_r = v - v_c
    w_r = w - w_c
    Dnu_c = np.array([v_c * r, -u_c * r, 0, 0, 0, 0])  # Time derivative of nu_c
    # Actuator dynamics and saturation limits
    u_actual = sat(u_actual, max_u)  # Saturation of control inputs
    udot = (ui - u_actual) / T_actuator  # First-order actuator dynamics
    delta_r, delta_s, delta_bp, delta_bs, n_rpm = u_actual.tolist()  # Actual control inputs
    n = n_rpm / 60 * 2 * math.pi

    # Control forces and moments
    if o["u_min"] == "mss":
        prop = 0.012 * n / (u + eps_prop)
        Ct = 0.008 * L**2 * abs(prop) * prop / 2
        Ct1 = 0.008 * L**2 / 2
        epsilon = -1 + sign(n) / sign(u + eps_prop) * (math.sqrt(Ct + 1) - 1) / (math.sqrt(Ct1 + 1) - 1 + eps_prop)
    else:  # plant: |u| >= 1e-9 keeps its sign, Ct + 1 clamped at 0
        ue = u if abs(u) >= 1e-9 else math.copysign(1e-9, u)
        prop = 0.012 * n / ue
        Ct = 0.008 * L**2 * abs(prop) * prop / 2
        Ct1 = 0.008 * L**2 / 2
        epsilon = -1 + sign(n) / (1 if ue > 0 else -1) * (math.sqrt(max(Ct + 1, 0)) - 1) / (math.sqrt(Ct1 + 1) - 1)
    Xprop = Cd0 * (abs(prop) * prop - 1)
    a = 0.012 * n
    thrust = r2 * u_r**2 * Xprop if o["propulsion"] == "mss" else r2 * Cd0 * (a * abs(a) - u_r * abs(u_r))

    tau1 = (r3 * (Xrdr * u_r * r * delta_r + (Xqds * delta_s + Xqdb2 * delta_bp + Xqdb2 * delta_bs) * u_r * q)
            + r2 * (Xvdr * u_r * v_r * delta_r + (Xwds * delta_s + Xwdb2 * delta_bs + Xwdb2 * delta_bp) * u_r * w_r
                    + (Xdsds * delta_s**2 + Xdrdr * delta_r**2) * u_r**2)
            + r3 * Xqdsn * u_r * q * delta_s * epsilon + r2 * (Xwdsn * u_r * w_r * delta_s
                                                               + Xdsdsn * u_r**2 * delta_s**2) * epsilon + thrust)
    tau2 = r2 * Ydr * u_r**2 * delta_r
    tau3 = (r2 * u_r**2 * (Zds * delta_s + Zdb2 * delta_bs + Zdb2 * delta_bp)
            + r3 * Zqn * u_r * q * epsilon + r2 * (Zwn * u_r * w_r + Zdsn * u_r**2 * delta_s) * epsilon)
    tau4 = (r4 * Kpn * u_r * p * epsilon + r3 * u_r**3 * Kprop
            + r3 * u_r**2 * (Kdb2 * delta_bp + Kdb2 * delta_bs))
    tau5 = (r4 * Mqn * u_r * q * epsilon + r3 * (Mwn * w_r * u_r + Mdsn * u_r**2 * delta_s) * epsilon
            + r3 * u_r**2 * (Mds * delta_s + Mdb2 * delta_bp + Mdb2 * delta_bs))
    tau6 = r3 * u_r**2 * Nprop + r3 * u_r**2 * Ndr * delta_r
    tau_control = np.array([tau1, tau2, tau3, tau4, tau5, tau6])

    # Cross-flow drag assuming a block-shaped body and strip theory
    Cy = Cz = Cm = Cn = 0.0
    for xL in _SECTIONS:  # Cross-flow drag integrals
        Ucf = math.sqrt((v_r + xL * r)**2 + (w_r - xL * q)**2) + epsilon_drag
        drag_term = Cdy * Hx * (v_r + xL * r)**2 + Cdz * Bx * (w_r - xL * q)**2
        Cy = Cy + dxL * drag_term * (v_r + xL * r) / Ucf
        Cz = Cz + dxL * drag_term * (w_r - xL * q) / Ucf
        if o["crossflow_pitch"] == "mss":
            Cm = Cm + dxL * drag_term * (w_r + xL * q) / Ucf * xL
        else:  # -Cm = moment of the strip forces -drag (w_r - xL q) at xL about CO
            Cm = Cm - dxL * drag_term * (w_r - xL * q) / Ucf * xL
        Cn = Cn + dxL * drag_term * (v_r + xL * r) / Ucf * xL
    Cz_sign = -1 if o["crossflow_heave"] == "2025-06-05" else 1
    tau_crossflow = (rho / 2) * np.array([0, -Cy, Cz_sign * Cz, 0, -Cm, -Cn])

    # Restoring forces and moments
    tau_hydrostatic = -gvect(W, B, theta, phi, r_bg, r_bb)

    # Hydrodynamic forces and moments
    X_h = (r2 * (Xvv * v_r**2 + Xww * w_r**2)
           + r3 * ((m + Xvr) * v_r * r + (Xwq - m) * w_r * q + Xvp * v_r * p)
           + r4 * ((m * xG / L + Xqq) * q**2 + (m * xG / L + Xrr) * r**2 - m * yG / L * p * q
                   + (Xpr - m * zG / L) * p * r + Xpp * p**2))
    Y_h = (r2 * (Yv * u_r * v_r + Yvw * v_r * w_r)
           + r3 * (Yp * u_r * p + Yr * u_r * r + Yvq * v_r * q + Ywp * w_r * p + Ywr * w_r * r)
           + r4 * (Ypq * p * q + Yqr * q * r)
           - mass * (u_r * r - w_r * p + xG * p * q - yG * (p**2 + r**2) + zG * q * r))
    heave_sign = 1 if o["heave_rigid_body"] == "mss" else -1
    Z_h = (r2 * (Zw * w_r * u_r + Zvv * v_r**2)
           + r3 * (Zq * u_r * q + Zvp * v_r * p + Zvr * v_r * r)
           + r4 * (Zpp * p**2 + Zpr * p * r + Zrr * r**2)
           + heave_sign * mass * (v_r * p - u_r * q + xG * p * r + yG * q * r - zG * (p**2 + q**2)))
    K_h = (r3 * (Kv * u_r * v_r + Kvw * v_r * w_r)
           + r4 * (Kp * u_r * p + Kr * u_r * r + Kvq * v_r * q + Kwp * w_r * p + Kwr * w_r * r)
           + r5 * (Kpq * p * q + Kqr * q * r)
           + (Iy - Iz) * q * r - Ixy * p * r - (r**2 - q**2) * Iyz + Ixz * p * q
           - mass * (yG * (v_r * p - u_r * q) - zG * (u_r * r - w_r * p)))
    pitch_sign = -1 if o["pitch_rigid_body"] == "mss" else 1
    M_h = (r3 * (Muw * u_r * w_r + Mvv * v_r**2)
           + r4 * (Muq * u_r * q + Mvp * v_r * p + Mvr * v_r * r)
           + r5 * (Mpp * p**2 + Mpr * p * r + Mrr * r**2)
           + pitch_sign * (Iz - Ix) * p * r + Ixy * q * r - Iyz * p * q - (p**2 - r**2) * Ixz
           + mass * (xG * (v_r * p - u_r * q) - zG * (w_r * q - v_r * r)))
    N_h = (r3 * (Nv * u_r * v_r + Nvw * v_r * w_r)
           + r4 * (Np * u_r * p + Nr * u_r * r + Nvq * v_r * q + Nwp * w_r * p + Nwr * w_r * r)
           + r5 * (Npq * p * q + Nqr * q * r)
           + (Ix - Iy) * p * q + (p**2 - q**2) * Ixy + Iyz * p * r - Ixz * q * r
           - mass * (xG * (u_r * r - w_r * p) - yG * (w_r * q - v_r * r)))
    tau_hydrodynamic = np.array([X_h, Y_h, Z_h, K_h, M_h, N_h])

    # Kinematic transformation matrix - Euler angles
    J = eulerang(phi, theta, psi)
    # State derivatives - generalized velocity, position, and actuator states
    return np.concatenate([Dnu_c + _Minv @ (tau_control + tau_hydrodynamic + tau_crossflow + tau_hydrostatic),
                           J @ x[:6], udot])


def simulate(command, *, seconds, dt, nu0, eta0=(0.0,) * 6, options=None) -> dict:
    """RK4 from ``(nu0, eta0)`` with the actuators at zero; ``command(t, eta, nu) -> ui`` once per step.

    Returns ``t`` (N,), ``eta`` (N, 6) NED and ``nu`` (N, 6) FRD at every step, and ``actuators`` (N, 5).
    """
    if not (seconds > 0 and dt > 0 and math.isfinite(seconds) and math.isfinite(dt)):
        raise ValueError(f"seconds = {seconds} and dt = {dt} must be positive and finite")
    opts = check_options(options)
    nu0, eta0 = np.asarray(nu0, dtype=float), np.asarray(eta0, dtype=float)
    if nu0.shape != (6,) or eta0.shape != (6,):
        raise ValueError(f"nu0 and eta0 must have 6 elements, got {nu0.shape} and {eta0.shape}")
    steps = int(round(seconds / dt))
    x = np.concatenate([nu0, eta0, np.zeros(5)])
    out = np.empty((steps + 1, 17))
    out[0] = x

    def f(x, ui):
        return npsauv(x, ui, opts=opts)

    for k in range(steps):
        ui = np.asarray(command(k * dt, x[6:12].copy(), x[:6].copy()), dtype=float)
        if ui.shape != (5,) or not np.all(np.isfinite(ui)):
            raise ValueError(f"command at t = {k * dt:g} s must be 5 finite numbers (rad x4, rpm), got {ui}")
        x = rk4(f, x, ui, dt)
        out[k + 1] = x
    return dict(t=np.arange(steps + 1) * dt, eta=out[:, 6:12], nu=out[:, :6], actuators=out[:, 12:17])
