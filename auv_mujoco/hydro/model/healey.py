"""Healey & Lienard (1993) nonlinear 6-DOF model of the 5.3 m NPS vehicle, as in Fossen's MSS ``npsauv.m``.

We follow the current MSS version (Fossen 2024-06-03, revised 2025-06-05): rho = 1025 kg/m^3, g = 9.81 m/s^2,
m = W/g, five inputs (rudder, stern planes, port and starboard bow planes, propeller in rpm), first-order
actuator lags of 0.1 s. All coefficients are non-dimensional (prime system, ``r_k = rho/2 L^k``).

Everything is in Fossen's FRD body frame, about CO (= centre of buoyancy). MSS's ``X_h .. N_h`` contain the
rigid-body Coriolis terms; MuJoCo computes those itself, so they are left out here, and the rest is kept
term by term. MuJoCo's are the standard Newton-Euler terms; MSS (and paper 001's appendix) writes the heave one
with the opposite sign, ``m (v p - u q + x_G p r + y_G q r - z_G (p^2 + q^2))`` on the right-hand side where the
standard form has its negative. ``rigid_body_form="mss"`` adds twice that term: the equations of motion of paper
001's appendix. MSS's current file also writes the pitch gyroscopic term ``-(Iz - Ix) p r`` with the opposite sign
(paper 001 and MSS's 2019 file do not); the variant does not copy that one (model README, "Rigid-body form", with the
measured effect). Three deliberate, documented choices (model README):

* propulsion ``r2 u^2 X_prop`` written as ``r2 Cd0 (a|a| - u|u|)`` with ``a = 0.012 n``: equal for ``u > 0``,
  finite at ``u = 0`` and dissipative in reverse;
* ``prop = 0.012 n / u`` and ``epsilon(n)`` use ``u`` bounded away from zero by 1e-9 m/s (MSS adds 1e-10);
* the crossflow pitch moment is the moment of the strip forces, ``+(rho/2) sum term (w - x q) x dx``; MSS writes
  ``(w + x q)`` there. The two agree when ``q = 0`` (the ``w`` part vanishes by symmetry); ours is dissipative.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mujoco.hydro.model.plant import Plant
from auv_mujoco.vehicles import RIGID_BODY_FORMS

#: Every coefficient the model reads (non-dimensional), grouped as in the paper's appendix.
COEFFICIENTS = (
    "Xpp Xqq Xrr Xpr Xudot Xwq Xvp Xvr Xqds Xqdb2 Xrdr Xvv Xww Xvdr Xwds Xwdb2 Xdsds Xdrdr Xqdsn Xwdsn Xdsdsn "
    "Ypdot Yrdot Ypq Yqr Yvdot Yp Yr Yvq Ywp Ywr Yv Yvw Ydr "
    "Zqdot Zpp Zpr Zrr Zwdot Zq Zvp Zvr Zw Zvv Zds Zdb2 Zqn Zwn Zdsn "
    "Kpdot Krdot Kpq Kqr Kvdot Kp Kr Kvq Kwp Kwr Kv Kvw Kdb2 Kpn Kprop "
    "Mqdot Mpp Mpr Mrr Mwdot Muq Mvp Mvr Muw Mvv Mds Mdb2 Mqn Mwn Mdsn "
    "Npdot Nrdot Npq Nqr Nvdot Np Nr Nvq Nwp Nwr Nv Nvw Ndr Nprop"
).split()

#: Propulsion and crossflow constants the model reads besides the coefficients.
CONSTANTS = ("L", "rho", "Cd0", "prop_speed_ratio", "Ct_coeff", "Cdy", "Cdz", "crossflow_height",
             "crossflow_width", "crossflow_strips")

U_MIN = 1e-9  # m/s, keeps prop = 0.012 n / u finite
#: The pre-scaled coefficients of tau_hydro, in the order it unpacks them into locals (one tuple unpack per call) and
#: the packed vector holds them (:mod:`packed`).
COEFFICIENT_ORDER = tuple((
    "Xvv Xww Xvr Xwq Xvp Xqq Xrr Xpr Xpp Xrdr Xqds Xqdb2 Xvdr Xwds Xwdb2 Xdsds Xdrdr Xqdsn Xwdsn Xdsdsn "
    "Yv Yvw Yp Yr Yvq Ywp Ywr Ypq Yqr Ydr Zw Zvv Zq Zvp Zvr Zpp Zpr Zrr Zds Zdb2 Zqn Zwn Zdsn Kv Kvw Kp "
    "Kr Kvq Kwp Kwr Kpq Kqr Kpn Kprop Kdb2 Muw Mvv Muq Mvp Mvr Mpp Mpr Mrr Mqn Mwn Mdsn Mds Mdb2 Nv Nvw "
    "Np Nr Nvq Nwp Nwr Npq Nqr Nprop Ndr "
).split())


def added_mass(c: dict, L: float, rho: float) -> np.ndarray:
    """Dimensional ``M_A`` (FRD) from the acceleration derivatives: ``r3 Tinv MA' Tinv``."""
    MA = -np.array([
        [c["Xudot"], 0, 0, 0, 0, 0],
        [0, c["Yvdot"], 0, c["Ypdot"], 0, c["Yrdot"]],
        [0, 0, c["Zwdot"], 0, c["Zqdot"], 0],
        [0, c["Kvdot"], 0, c["Kpdot"], 0, c["Krdot"]],
        [0, 0, c["Mwdot"], 0, c["Mqdot"], 0],
        [0, c["Nvdot"], 0, c["Npdot"], 0, c["Nrdot"]],
    ], dtype=float)
    Tinv = np.diag([1, 1, 1, L, L, L])
    return 0.5 * rho * L**3 * Tinv @ MA @ Tinv


class HealeyPlant(Plant):
    """NPS AUV plant. ``coeffs``: the :data:`COEFFICIENTS`; ``act`` = (dr, ds, dbp, dbs rad, n rpm)."""

    def __init__(self, *, coeffs: dict, L, rho, buoyancy, r_bb, Cd0, prop_speed_ratio, Ct_coeff, Cdy, Cdz,
                 crossflow_height, crossflow_width, crossflow_strips, controls, rigid_body_form="standard",
                 mass=0.0, r_bg=(0.0, 0.0, 0.0)):
        missing = [k for k in COEFFICIENTS if k not in coeffs]
        if missing:
            raise ValueError(f"Healey model: missing coefficients {missing}")
        super().__init__(added_mass(coeffs, L, rho), buoyancy, r_bb)
        self.controls = tuple(controls)
        if len(self.controls) != 5:
            raise ValueError("HealeyPlant needs 5 controls: rudder, stern planes, bow port, bow starboard, propeller")
        self.c = dict(coeffs)
        self.L, self.rho, self.Cd0 = float(L), float(rho), float(Cd0)
        self.prop_speed_ratio = float(prop_speed_ratio)  # m/s per rad/s of shaft speed (0.012)
        n = int(crossflow_strips)
        if n < 2:
            raise ValueError("crossflow_strips must be >= 2")
        dx = L / (n - 1)
        self._strips = tuple(-0.5 * L + k * dx for k in range(n))
        self._cf = (0.5 * rho * dx, Cdy * crossflow_height, Cdz * crossflow_width)
        self._Ct_gain = 0.5 * Ct_coeff * L**2
        self._eps_den = math.sqrt(self._Ct_gain + 1.0) - 1.0
        r2, r3, r4, r5 = (0.5 * rho * L**k for k in (2, 3, 4, 5))
        g = self.c
        # Pre-scaled coefficients: every term below is (scale * coefficient) * state product.
        self._k = {k: g[k] * s for s, keys in (
            (r2, "Xvv Xww Xvdr Xwds Xwdb2 Xdsds Xdrdr Xwdsn Xdsdsn Yv Yvw Ydr Zw Zvv Zds Zdb2 Zwn Zdsn"),
            (r3, "Xvr Xwq Xvp Xrdr Xqds Xqdb2 Xqdsn Yp Yr Yvq Ywp Ywr Zq Zvp Zvr Zqn Kv Kvw Kprop Kdb2 Muw Mvv "
                 "Mwn Mdsn Mds Mdb2 Nv Nvw Nprop Ndr"),
            (r4, "Xqq Xrr Xpr Xpp Ypq Yqr Zpp Zpr Zrr Kp Kr Kvq Kwp Kwr Kpn Muq Mvp Mvr Mqn Np Nr Nvq Nwp Nwr"),
            (r5, "Kpq Kqr Mpp Mpr Mrr Npq Nqr"),
        ) for k in keys.split()}
        self._r2Cd0 = r2 * Cd0
        self._kv = tuple(self._k[name] for name in COEFFICIENT_ORDER)
        self._kd = tuple(self._k[name] for name in ("Yv", "Zw", "Kp", "Muq", "Nr"))
        if rigid_body_form not in RIGID_BODY_FORMS:
            raise ValueError(f"rigid_body_form must be one of {RIGID_BODY_FORMS}, got {rigid_body_form!r}")
        if rigid_body_form == "mss" and not mass > 0:
            raise ValueError("rigid_body_form='mss' needs the vehicle's mass (kg) and centre of gravity r_bg (m, FRD)")
        self.rigid_body_form = rigid_body_form
        # 2 m and r_bg (FRD, m): the heave correction 2 m (v p - u q + x_G p r + y_G q r - z_G (p^2 + q^2)), or 0
        self._rb = (2.0 * mass if rigid_body_form == "mss" else 0.0, *map(float, r_bg))

    def propulsion(self, u, n_rpm):
        """``(X_prop, epsilon)``: propeller surge force (N) and the efficiency term ``epsilon(n)``."""
        n = n_rpm * (2.0 * math.pi / 60.0)  # MSS converts rpm to rad/s
        a = self.prop_speed_ratio * n
        ue = u if abs(u) >= U_MIN else math.copysign(U_MIN, u)
        prop = a / ue
        Ct = self._Ct_gain * abs(prop) * prop
        sn = 0.0 if n == 0 else math.copysign(1.0, n)
        su = 1.0 if ue > 0 else -1.0
        # sign(n)/sign(u) (sqrt(Ct+1)-1)/(sqrt(Ct1+1)-1); Ct+1 >= 0 whenever sign(n) != 0 and sign(u) match.
        eps = -1.0 + (sn / su) * (math.sqrt(max(Ct + 1.0, 0.0)) - 1.0) / self._eps_den
        return self._r2Cd0 * (a * abs(a) - u * abs(u)), eps

    def crossflow(self, v, w, q, r):
        """Crossflow drag (Y, Z, M, N) by strip theory."""
        k0, ky, kz = self._cf
        Y = Z = M = N = 0.0
        for x in self._strips:
            vk = v + x * r
            wk = w - x * q
            ucf = math.sqrt(vk * vk + wk * wk) + 1e-6
            term = k0 * (ky * vk * vk + kz * wk * wk) / ucf
            dY = -term * vk
            dZ = -term * wk
            Y += dY
            Z += dZ
            M -= x * dZ
            N += x * dY
        return Y, Z, M, N

    def tau_hydro(self, nu_r, act):
        u, v, w, p, q, r = nu_r
        dr, ds, dbp, dbs, n_rpm = act
        (Xvv, Xww, Xvr, Xwq, Xvp, Xqq, Xrr, Xpr, Xpp, Xrdr, Xqds, Xqdb2, Xvdr, Xwds, Xwdb2, Xdsds, Xdrdr, Xqdsn,
         Xwdsn, Xdsdsn, Yv, Yvw, Yp, Yr, Yvq, Ywp, Ywr, Ypq, Yqr, Ydr, Zw, Zvv, Zq, Zvp, Zvr, Zpp, Zpr, Zrr, Zds,
         Zdb2, Zqn, Zwn, Zdsn, Kv, Kvw, Kp, Kr, Kvq, Kwp, Kwr, Kpq, Kqr, Kpn, Kprop, Kdb2, Muw, Mvv, Muq, Mvp,
         Mvr, Mpp, Mpr, Mrr, Mqn, Mwn, Mdsn, Mds, Mdb2, Nv, Nvw, Np, Nr, Nvq, Nwp, Nwr, Npq, Nqr, Nprop,
         Ndr) = self._kv
        Xp, eps = self.propulsion(u, n_rpm)
        uu = u * u
        X = (Xvv * v * v + Xww * w * w
             + Xvr * v * r + Xwq * w * q + Xvp * v * p
             + Xqq * q * q + Xrr * r * r + Xpr * p * r + Xpp * p * p
             + Xrdr * u * r * dr + (Xqds * ds + Xqdb2 * (dbp + dbs)) * u * q
             + Xvdr * u * v * dr + (Xwds * ds + Xwdb2 * (dbs + dbp)) * u * w
             + (Xdsds * ds * ds + Xdrdr * dr * dr) * uu
             + (Xqdsn * u * q * ds + Xwdsn * u * w * ds + Xdsdsn * uu * ds * ds) * eps + Xp)
        Y = (Yv * u * v + Yvw * v * w
             + Yp * u * p + Yr * u * r + Yvq * v * q + Ywp * w * p + Ywr * w * r
             + Ypq * p * q + Yqr * q * r + Ydr * uu * dr)
        Z = (Zw * u * w + Zvv * v * v
             + Zq * u * q + Zvp * v * p + Zvr * v * r
             + Zpp * p * p + Zpr * p * r + Zrr * r * r
             + uu * (Zds * ds + Zdb2 * (dbs + dbp))
             + (Zqn * u * q + Zwn * u * w + Zdsn * uu * ds) * eps)
        m2, xg, yg, zg = self._rb
        if m2:
            Z += m2 * (v * p - u * q + xg * p * r + yg * q * r - zg * (p * p + q * q))
        K = (Kv * u * v + Kvw * v * w
             + Kp * u * p + Kr * u * r + Kvq * v * q + Kwp * w * p + Kwr * w * r
             + Kpq * p * q + Kqr * q * r
             + Kpn * u * p * eps + Kprop * uu * u + Kdb2 * uu * (dbp + dbs))
        M = (Muw * u * w + Mvv * v * v
             + Muq * u * q + Mvp * v * p + Mvr * v * r
             + Mpp * p * p + Mpr * p * r + Mrr * r * r
             + (Mqn * u * q + Mwn * u * w + Mdsn * uu * ds) * eps
             + uu * (Mds * ds + Mdb2 * (dbp + dbs)))
        N = (Nv * u * v + Nvw * v * w
             + Np * u * p + Nr * u * r + Nvq * v * q + Nwp * w * p + Nwr * w * r
             + Npq * p * q + Nqr * q * r
             + Nprop * uu + Ndr * uu * dr)
        cY, cZ, cM, cN = self.crossflow(v, w, q, r)
        return [X, Y + cY, Z + cZ, K, M + cM, N + cN]

    def damping_diagonal(self, nu_r, act):
        """Implicit damping (FRD; N s/m, N m s): minus the surge propulsion's ``d/du`` and the linear, speed-
        proportional derivatives ``Yv u, Zw u, Kp u, Muq u, Nr u``, each clamped at 0
        (:meth:`Plant.damping_diagonal`). The crossflow and ``epsilon`` terms stay explicit: measured within 1-5 %
        of the finite-difference diagonal at 0.5-9 m/s, and the NPS AUV is stable to 3x its top speed with these."""
        u = nu_r[0]
        Yv, Zw, Kp, Muq, Nr = self._kd
        return [max(0.0, 2.0 * self._r2Cd0 * abs(u)), max(0.0, -Yv * u), max(0.0, -Zw * u),
                max(0.0, -Kp * u), max(0.0, -Muq * u), max(0.0, -Nr * u)]

    def steady_speed(self, n_rpm: float) -> float:
        """Straight-line steady surge speed (m/s) at shaft speed ``n_rpm``: ``u = 0.012 n`` (n in rad/s)."""
        return self.prop_speed_ratio * n_rpm * 2.0 * math.pi / 60.0
