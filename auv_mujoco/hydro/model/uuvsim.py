"""UUV Simulator plant (Manhaes et al. 2016) as used for the ECA A9 in paper 000.

Terms (FRD body frame, about CO = centre of gravity):

* ``-C_A(nu_r) nu_r`` from the 6x6 added mass (``HydrodynamicModel.cc``);
* forward-speed damping ``tau_D = |u_r| D_fwd nu_r``. UUV Simulator multiplies by ``u_r``, which makes every
  diagonal term *anti*-damping in reverse; ``|u_r|`` is identical for ``u_r >= 0`` and dissipative otherwise;
* per-fin lift, ``LiftDragTwoLines`` (``LiftDragModel.cc``): angle of attack of the fin's own velocity through the
  water in the deflected fin frame, linear lift slope up to stall, constant lift beyond, no drag;
* thruster ``T = k_T w |w|`` along the thrust axis at the thruster position (``ThrusterConversionFcn`` Basic).

Actuator lags (0.1 s, fins and rotor) are MuJoCo ``filterexact`` actuator states, passed in as ``act``.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mujoco.hydro.model.plant import Plant, sparse_entries


class UUVSimPlant(Plant):
    """ECA A9 plant. Geometry in FRD: ``fins`` = [(position, chord axis, normal axis)], thrust axis and position.

    Units: ``rho`` kg/m^3, ``fin_area`` m^2, ``lift_slope`` 1/rad, ``stall_angle`` rad, ``rotor_constant`` N s^2.
    ``act`` = fin deflections (rad, about each fin's span axis; +delta turns the chord toward the normal) then
    rotor speed (rad/s).
    """

    def __init__(self, *, M_A, D_fwd, buoyancy, r_bb, rho, fins, fin_area, lift_slope, stall_angle,
                 rotor_constant, thrust_axis, thrust_pos, controls):
        super().__init__(M_A, buoyancy, r_bb)
        self.controls = tuple(controls)
        if len(self.controls) != len(fins) + 1:
            raise ValueError("UUVSimPlant needs one control per fin plus the thruster")
        self._MA = sparse_entries(M_A)
        self._D = sparse_entries(D_fwd)
        self.D_fwd = np.asarray(D_fwd, dtype=float)
        self.fins = tuple((tuple(map(float, p)), tuple(map(float, c)), tuple(map(float, n))) for p, c, n in fins)
        self._q_gain = 0.5 * rho * fin_area  # lift = CL * (rho/2 |v|^2) * A
        self.lift_slope = float(lift_slope)
        self.stall_angle = float(stall_angle)
        self._tan_stall = math.tan(self.stall_angle)
        self.rotor_constant = float(rotor_constant)
        t = np.asarray(thrust_axis, dtype=float)
        t = t / np.linalg.norm(t)
        self.thrust_axis = tuple(t)
        self.thrust_moment_arm = tuple(np.cross(np.asarray(thrust_pos, dtype=float), t))
        self._bound = self._damping_bound_coefficients()

    def _damping_bound_coefficients(self):
        """Per axis ``(c, a, b)`` of :meth:`damping_bound`: ``c`` the forward-speed damping's rate per m/s, ``a`` and
        ``b`` the fins' lift rate per m/s of hull speed and per rad/s of turn rate (see there)."""
        g = self.lift_slope * self._q_gain
        out = []
        for i in range(6):
            c = max(0.0, -(2.0 if i == 0 else 1.0) * float(self.D_fwd[i, i]))
            a = b = 0.0
            for (px, py, pz), _, _ in self.fins:
                # |w_i| <= 1 on a force axis (a unit normal); on a moment axis |(p x n)_i| <= the distance of the fin
                # from that axis
                arm2 = 1.0 if i < 3 else ((py * py + pz * pz, px * px + pz * pz, px * px + py * py)[i - 3])
                a += g * arm2
                b += g * arm2 * math.sqrt(px * px + py * py + pz * pz)
            out.append((c, a, b))
        return tuple(out)

    @staticmethod
    def fin_flow(fin, delta, v_r, omega):
        """``(c, n, lx, ly)``: one fin's deflected chord and normal (FRD) and its velocity through the water along
        them, ``v_r + omega x p`` at the fin position ``p``."""
        (px, py, pz), (cx, cy, cz), (nx, ny, nz) = fin
        p, q, r = omega
        vx = v_r[0] + q * pz - r * py
        vy = v_r[1] + r * px - p * pz
        vz = v_r[2] + p * py - q * px
        cd, sd = math.cos(delta), math.sin(delta)
        c = (cd * cx + sd * nx, cd * cy + sd * ny, cd * cz + sd * nz)
        n = (cd * nx - sd * cx, cd * ny - sd * cy, cd * nz - sd * cz)
        return c, n, vx * c[0] + vy * c[1] + vz * c[2], vx * n[0] + vy * n[1] + vz * n[2]

    def fin_force(self, fin, delta, v_r, omega):
        """Lift force (FRD) on one fin with deflection ``delta`` (rad); pure function of the state."""
        c, n, lx, ly = self.fin_flow(fin, delta, v_r, omega)
        speed2 = lx * lx + ly * ly
        if speed2 < 1e-18:
            return 0.0, 0.0, 0.0
        alpha = math.atan2(ly, lx)  # fold into [-pi/2, pi/2]: a plate has no leading edge
        if alpha > 0.5 * math.pi:
            alpha -= math.pi
        elif alpha < -0.5 * math.pi:
            alpha += math.pi
        if alpha > self.stall_angle:
            alpha = self.stall_angle
        elif alpha < -self.stall_angle:
            alpha = -self.stall_angle
        # CL q A along normalize(-z x vL) = (ly c - lx n)/|vL|; q = rho/2 |vL|^2.
        k = self.lift_slope * alpha * self._q_gain * math.sqrt(speed2)
        return (k * (ly * c[0] - lx * n[0]), k * (ly * c[1] - lx * n[1]), k * (ly * c[2] - lx * n[2]))

    def tau_hydro(self, nu_r, act):
        u, v, w, p, q, r = nu_r
        tau = [0.0] * 6
        # -C_A(nu_r) nu_r = [a x omega; a x v + b x omega], a = A11 v + A12 omega, b = A21 v + A22 omega.
        ab = [0.0] * 6
        for i, j, m in self._MA:
            ab[i] += m * nu_r[j]
        a1, a2, a3, b1, b2, b3 = ab
        tau[0] = a2 * r - a3 * q
        tau[1] = a3 * p - a1 * r
        tau[2] = a1 * q - a2 * p
        tau[3] = a2 * w - a3 * v + b2 * r - b3 * q
        tau[4] = a3 * u - a1 * w + b3 * p - b1 * r
        tau[5] = a1 * v - a2 * u + b1 * q - b2 * p
        s = abs(u)
        for i, j, d in self._D:
            tau[i] += s * d * nu_r[j]
        v_r = (u, v, w)
        omega = (p, q, r)
        for k, fin in enumerate(self.fins):
            fx, fy, fz = self.fin_force(fin, act[k], v_r, omega)
            if fx or fy or fz:
                x, y, z = fin[0]
                tau[0] += fx
                tau[1] += fy
                tau[2] += fz
                tau[3] += y * fz - z * fy
                tau[4] += z * fx - x * fz
                tau[5] += x * fy - y * fx
        rpm = act[-1]
        thrust = self.rotor_constant * rpm * abs(rpm)
        tx, ty, tz = self.thrust_axis
        mx, my, mz = self.thrust_moment_arm
        tau[0] += thrust * tx
        tau[1] += thrust * ty
        tau[2] += thrust * tz
        tau[3] += thrust * mx
        tau[4] += thrust * my
        tau[5] += thrust * mz
        return tau

    def damping_diagonal(self, nu_r, act):
        """Implicit damping (FRD): the diagonal of ``-d tau / d nu_r`` of the forward-speed damping
        (``-2 |u| D_11`` in surge, ``-|u| D_ii`` else) plus, per unstalled fin, its small-angle lift derivative
        ``lift_slope rho/2 A |v_chord| w_i^2`` with ``w = [n; p x n]`` (deflected normal ``n`` at fin position ``p``:
        the fin's normal velocity is ``w . nu_r``). Clamped at 0 (:meth:`Plant.damping_diagonal`)."""
        u, v, w, p, q, r = nu_r
        s = abs(u)
        D = self.D_fwd
        out = [-2.0 * s * D[0, 0], -s * D[1, 1], -s * D[2, 2], -s * D[3, 3], -s * D[4, 4], -s * D[5, 5]]
        g = self.lift_slope * self._q_gain
        for k, fin in enumerate(self.fins):
            _, n, lx, ly = self.fin_flow(fin, act[k], (u, v, w), (p, q, r))
            px, py, pz = fin[0]
            if abs(ly) > self._tan_stall * abs(lx):
                continue  # stalled (or broadside): the lift no longer grows with the normal velocity
            gk = g * abs(lx)
            wv = (n[0], n[1], n[2], py * n[2] - pz * n[1], pz * n[0] - px * n[2], px * n[1] - py * n[0])
            for i in range(6):
                out[i] += gk * wv[i] * wv[i]
        return [x if x > 0.0 else 0.0 for x in out]

    def damping_bound(self, nu_r):
        """An upper bound of every entry of :meth:`damping_diagonal` at ``nu_r``, whatever the fin deflections:
        ``|u| c_i`` of the forward-speed damping plus, per fin, its lift rate with ``|v_chord| <= |v| + |omega| |p|``
        and ``w_i^2`` bounded by 1 on a force axis and by the fin's squared distance from a moment axis. Cheap (no fin
        flow), so that the callback learns without the diagonal that no axis is near stiff."""
        u, v, w, p, q, r = nu_r
        s, speed, rate = abs(u), math.sqrt(u * u + v * v + w * w), math.sqrt(p * p + q * q + r * r)
        return [(s * c + speed * a + rate * b) * (1.0 + 1e-9) for c, a, b in self._bound]  # rounding: kept above

    def thrust(self, rotor_speed: float) -> float:
        """Thrust (N) at rotor speed ``rotor_speed`` (rad/s)."""
        return self.rotor_constant * rotor_speed * abs(rotor_speed)
