"""MSS's GNC helpers that ``npsauv.m`` and ``SIMnpsauv.m`` call, ported line by line from github.com/cybergalactic/MSS:
``GNC/Smtrx.m``, ``GNC/gvect.m``, ``GNC/eulerang.m`` with ``GNC/Rzyx.m``, ``GNC/rk4.m`` (commit
6dee09748614d6b8cb36844a97a3cb90960a265f) and ``GNC/sat.m`` (commit 108ceda48c5f97cc1cfb27a631610940d5307a8f)."""

from __future__ import annotations

import math

import numpy as np


def Smtrx(a):
    """``GNC/Smtrx.m``: skew-symmetric ``S(a)`` with ``S(a) b = a x b``."""
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], dtype=float)


def sat(x, x_max):
    """``GNC/sat.m``: elementwise ``-x_max <= x <= x_max``."""
    return np.minimum(np.maximum(x, -x_max), x_max)


def sign(a):
    """MATLAB ``sign`` (0 at 0)."""
    return float((a > 0) - (a < 0))


def gvect(W, B, theta, phi, r_g, r_b):
    """``GNC/gvect.m``: restoring forces about CO of a submerged body."""
    sth, cth = math.sin(theta), math.cos(theta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    return np.array([
        (W - B) * sth,
        -(W - B) * cth * sphi,
        -(W - B) * cth * cphi,
        -(r_g[1] * W - r_b[1] * B) * cth * cphi + (r_g[2] * W - r_b[2] * B) * cth * sphi,
        (r_g[2] * W - r_b[2] * B) * sth + (r_g[0] * W - r_b[0] * B) * cth * cphi,
        -(r_g[0] * W - r_b[0] * B) * cth * sphi - (r_g[1] * W - r_b[1] * B) * sth])


def eulerang(phi, theta, psi):
    """``GNC/eulerang.m`` with ``GNC/Rzyx.m``: ``J = blkdiag(R_zyx, T_theta)``."""
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    J1 = np.array([[cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
                   [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
                   [-sth, cth * sphi, cth * cphi]])
    if cth == 0:
        raise ValueError("J2 is singular for theta = +-90 degrees")
    J2 = np.array([[1, sphi * sth / cth, cphi * sth / cth], [0, cphi, -sphi], [0, sphi / cth, cphi / cth]])
    J = np.zeros((6, 6))
    J[:3, :3], J[3:, 3:] = J1, J2
    return J


def rk4(f, x, u, h):
    """``GNC/rk4.m``, autonomous branch: one step of length ``h`` with ``u`` held constant."""
    xo = x
    k1 = h * f(xo, u)
    x = xo + 0.5 * k1
    k2 = h * f(x, u)
    x = xo + 0.5 * k2
    k3 = h * f(x, u)
    x = xo + k3
    k4 = h * f(x, u)
    return xo + (k1 + 2 * (k2 + k3) + k4) / 6
