"""The hull's block of ``d.M`` on the MuJoCo Warp backend: added mass ``J^T M_A J`` and the implicit damping's
weights and block ``h J^T diag(theta_i d_i) J``, entry for entry as :mod:`auv_mujoco.hydro.plugin.mass`, in
``tril`` order (21 entries, :func:`auv_mujoco.hydro.handles.block_addresses`)."""

from __future__ import annotations

import warp as wp

from auv_mujoco.hydro.mjwarp.tau import f64, vec6d
from auv_mujoco.hydro.model.packed import M_A
from auv_mujoco.hydro.model.plant import IMPLICIT_FROM, IMPLICIT_FULL, IMPLICIT_THETA

vec21d = wp.types.vector(21, wp.float64)
THETA, FROM, FULL = (wp.constant(f64(x)) for x in (IMPLICIT_THETA, IMPLICIT_FROM, IMPLICIT_FULL))


@wp.func
def _flips(i: int):
    return i == 1 or i == 2 or i == 4 or i == 5


@wp.func
def _g(R: wp.mat33d, i: int, a: int):
    """``G[i, a]`` of ``G = blockdiag(R, I)``."""
    if i < 3:
        if a < 3:
            return R[i, a]
        return f64(0.0)
    if a == i:
        return f64(1.0)
    return f64(0.0)


@wp.func
def added_mass(p: wp.array2d(dtype=f64), v: int, R: wp.mat33d):
    """``J^T M_A J`` (J = blockdiag(R^T, I), M_A in FLU) in ``tril`` order, summed as :func:`engine_mass.add_mass`."""
    out = vec21d()
    k = wp.int32(0)  # a dynamic counter (a bare 0 would be a constant in the loops below)
    for i in range(6):
        for j in range(i + 1):
            b = f64(0.0)
            for c in range(6):
                gm = f64(0.0)
                for a in range(6):
                    g = _g(R, i, a)
                    if g != f64(0.0):
                        s = f64(1.0)
                        if _flips(a) != _flips(c):
                            s = f64(-1.0)
                        gm += g * (s * p[v, M_A + 6 * a + c])
                g = _g(R, j, c)
                if g != f64(0.0):
                    b += gm * g
            out[k] = b
            k += 1
    return out


@wp.func
def implicit_weight(x: f64):
    """:func:`plant.implicit_weight`."""
    if not x > FROM:
        return f64(0.0)
    if x >= FULL:
        return THETA
    s = (x - FROM) / (FULL - FROM)
    return THETA * s * s * (f64(3.0) - f64(2.0) * s)


@wp.func
def weigh_damping(h: f64, damp: vec6d, R: wp.mat33d, blk: vec21d):
    """``damp[i] * implicit_weight(h damp[i] / m_i)``, ``m_i`` the block's inertia on body axis ``i``
    (:func:`engine_mass.weigh_damping`)."""
    out = vec6d()
    for i in range(3):
        r0, r1, r2 = R[0, i], R[1, i], R[2, i]
        acc = f64(0.0)
        acc += r0 * blk[0] * r0
        acc += r0 * blk[1] * r1
        acc += r0 * blk[3] * r2
        acc += r1 * blk[1] * r0
        acc += r1 * blk[2] * r1
        acc += r1 * blk[4] * r2
        acc += r2 * blk[3] * r0
        acc += r2 * blk[4] * r1
        acc += r2 * blk[5] * r2
        out[i] = implicit_weight(h * damp[i] / acc) * damp[i]
    out[3] = implicit_weight(h * damp[3] / blk[9]) * damp[3]
    out[4] = implicit_weight(h * damp[4] / blk[14]) * damp[4]
    out[5] = implicit_weight(h * damp[5] / blk[20]) * damp[5]
    return out


@wp.func
def damping_block(h: f64, damp: vec6d, R: wp.mat33d):
    """``h J^T diag(damp) J`` in ``tril`` order (:func:`engine_mass.add_damping`)."""
    out = vec21d()
    k = wp.int32(0)  # a dynamic counter (a bare 0 would be a constant in the loops below)
    for i in range(6):
        for j in range(i + 1):
            b = f64(0.0)
            if i < 3:
                b = R[i, 0] * damp[0] * R[j, 0] + R[i, 1] * damp[1] * R[j, 1] + R[i, 2] * damp[2] * R[j, 2]
            elif i == j:
                b = damp[i]
            out[k] = h * b
            k += 1
    return out
