"""The Fossen plant inside MuJoCo Warp's step, batched over worlds: ``WarpHydrodynamics(model, nworld)``.

MuJoCo Warp calls ``Model.callback.passive`` at the end of its passive stage, after ``qfrc_passive`` is assembled
and before ``fwd_acceleration`` factorises ``d.M`` (``docs/design/warp_backend.md``, section 1). The plant kernel
runs there, one thread per (world, vehicle): ``tau`` into ``qfrc_passive`` and ``J^T M_A J`` (plus the implicit
damping ``h J^T diag(theta d) J`` off RK4) into the hull's block of ``d.M``, which MuJoCo Warp then factorises
itself; the CPU path has to call ``mj_factorM`` because C factorised earlier. Parameters come from the model, read
by the CPU path's own readers (:func:`params.build_plant`, :func:`kernels.pack`, :func:`mass_block.block_addresses`).

The ocean current of each (world, vehicle) advances once per physics step, as :meth:`OceanCurrent.step`: between
MuJoCo Warp steps in :meth:`WarpHydrodynamics.control_step` (RK4's four passive calls per step see one current).
Its standard-normal draws come from ``noise="device"`` (Warp's per-thread generator, keyed by the world's seed and
a counter: reproducible and independent of the number of worlds) or ``noise="host"`` (triples uploaded before each
control step, e.g. from each world's :class:`OceanCurrent` generator, for sequence-exact comparison with the CPU).
A non-finite control or state flags its world in :attr:`diverged`; worlds never read each other's state.
"""

from __future__ import annotations

import warp as wp

from auv_mujoco.hydro import kernels
from auv_mujoco.hydro.plant import IMPLICIT_FROM, IMPLICIT_FULL, IMPLICIT_THETA
from auv_mujoco.hydro.warp_damping import damping
from auv_mujoco.hydro.warp_kernels import f64, tau, vec6d, vec8d

vec21d = wp.types.vector(21, wp.float64)
THETA, FROM, FULL = (wp.constant(f64(x)) for x in (IMPLICIT_THETA, IMPLICIT_FROM, IMPLICIT_FULL))
NOISE_DEVICE, NOISE_HOST = 0, 1
NOISE_BLOCK = 128  # host-mode draws held per (world, vehicle): physics steps per control step at most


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
                        gm += g * (s * p[v, kernels.M_A + 6 * a + c])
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


@wp.kernel
def _plant(rk4: int, timestep: wp.array(dtype=float), p: wp.array2d(dtype=f64), body: wp.array(dtype=int),
           dof: wp.array(dtype=int), act_adr: wp.array2d(dtype=int), madr: wp.array2d(dtype=int),
           mean: wp.array2d(dtype=wp.vec3d), gm: wp.array2d(dtype=wp.vec3d), mu: wp.array2d(dtype=f64),
           qvel: wp.array2d(dtype=float), act: wp.array2d(dtype=float), xmat: wp.array2d(dtype=wp.mat33f),
           qfrc_passive: wp.array2d(dtype=float), M: wp.array2d(dtype=float), diverged: wp.array(dtype=int)):
    """:func:`engine._apply` for vehicle ``v`` of world ``w``, minus the factorisation MuJoCo Warp does next."""
    w, v = wp.tid()
    a = vec8d()
    for i in range(int(p[v, kernels.N_ACT])):
        a[i] = f64(act[w, act_adr[v, i]])
        if not wp.isfinite(a[i]):
            diverged[w] = 1
            return  # a non-finite control reached the lag state: no force, the world is flagged
    R = wp.mat33d(xmat[w, body[v]])
    o = dof[v]
    c = mean[w, v] + gm[w, v]
    rate = -mu[w, v] * gm[w, v]
    wx, wy, wz = f64(qvel[w, o]) - c[0], f64(qvel[w, o + 1]) - c[1], f64(qvel[w, o + 2]) - c[2]
    nu_r = vec6d(R[0, 0] * wx + R[1, 0] * wy + R[2, 0] * wz, -(R[0, 1] * wx + R[1, 1] * wy + R[2, 1] * wz),
                 -(R[0, 2] * wx + R[1, 2] * wy + R[2, 2] * wz),
                 f64(qvel[w, o + 3]), -f64(qvel[w, o + 4]), -f64(qvel[w, o + 5]))
    down = wp.vec3d(-R[2, 0], R[2, 1], R[2, 2])
    dVc = wp.vec3d(R[0, 0] * rate[0] + R[1, 0] * rate[1] + R[2, 0] * rate[2],
                   -(R[0, 1] * rate[0] + R[1, 1] * rate[1] + R[2, 1] * rate[2]),
                   -(R[0, 2] * rate[0] + R[1, 2] * rate[1] + R[2, 2] * rate[2]))
    t = tau(p, v, nu_r, down, a, dVc)
    blk = added_mass(p, v, R)
    for k in range(21):
        blk[k] = blk[k] + f64(M[w, madr[v, k]])
    if rk4 == 0:  # RK4's stages need the true acceleration
        h = f64(timestep[w % timestep.shape[0]])
        d = weigh_damping(h, damping(p, v, nu_r, a), R, blk)
        u, vv, ww, pp, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
        t[0] += h * d[0] * (q * ww - r * vv + dVc[0])  # Plant.damping_bias
        t[1] += h * d[1] * (r * u - pp * ww + dVc[1])
        t[2] += h * d[2] * (pp * vv - q * u + dVc[2])
        blk = blk + damping_block(h, d, R)
    for k in range(21):
        M[w, madr[v, k]] = float(blk[k])
    fx, fy, fz = t[0], -t[1], -t[2]  # FRD -> FLU
    qfrc_passive[w, o] += float(R[0, 0] * fx + R[0, 1] * fy + R[0, 2] * fz)
    qfrc_passive[w, o + 1] += float(R[1, 0] * fx + R[1, 1] * fy + R[1, 2] * fz)
    qfrc_passive[w, o + 2] += float(R[2, 0] * fx + R[2, 1] * fy + R[2, 2] * fz)
    qfrc_passive[w, o + 3] += float(t[3])
    qfrc_passive[w, o + 4] -= float(t[4])
    qfrc_passive[w, o + 5] -= float(t[5])


@wp.func
def _draw(mode: int, noise: wp.array3d(dtype=wp.vec3d), read: wp.array2d(dtype=int), seed: wp.array2d(dtype=int),
          counter: wp.array2d(dtype=int), starved: wp.array2d(dtype=int), w: int, v: int):
    """The next standard-normal triple of (world, vehicle)."""
    if mode == NOISE_HOST:
        k = read[w, v]
        if k >= noise.shape[2]:
            starved[w, v] += 1
            return wp.vec3d()
        read[w, v] = k + 1
        return noise[w, v, k]
    state = wp.rand_init(seed[w, v], counter[w, v])
    counter[w, v] += 1
    return wp.vec3d(f64(wp.randn(state)), f64(wp.randn(state)), f64(wp.randn(state)))


@wp.kernel
def _advance_current(mode: int, timestep: wp.array(dtype=float), sigma: wp.array2d(dtype=wp.vec3d),
                     mu: wp.array2d(dtype=f64), gm: wp.array2d(dtype=wp.vec3d), noise: wp.array3d(dtype=wp.vec3d),
                     read: wp.array2d(dtype=int), seed: wp.array2d(dtype=int), counter: wp.array2d(dtype=int),
                     starved: wp.array2d(dtype=int)):
    """:meth:`OceanCurrent.step` by one physics step (same arithmetic)."""
    w, v = wp.tid()
    s = sigma[w, v]
    h = f64(timestep[w % timestep.shape[0]])
    if (s[0] > f64(0.0) or s[1] > f64(0.0) or s[2] > f64(0.0)) and h > f64(0.0):
        a = wp.exp(-mu[w, v] * h)
        k = wp.sqrt(f64(1.0) - a * a)
        xi = _draw(mode, noise, read, seed, counter, starved, w, v)
        g = gm[w, v]
        gm[w, v] = wp.vec3d(a * g[0] + s[0] * k * xi[0], a * g[1] + s[1] * k * xi[1], a * g[2] + s[2] * k * xi[2])


@wp.kernel
def _redraw_current(vehicle: int, reset: wp.array(dtype=bool), sigma: wp.array2d(dtype=wp.vec3d),
                    gm: wp.array2d(dtype=wp.vec3d), seed: wp.array2d(dtype=int), counter: wp.array2d(dtype=int)):
    """:meth:`OceanCurrent.reset` on the device's draws, for the worlds in ``reset`` (``vehicle`` -1: all)."""
    w, v = wp.tid()
    if reset[w] and (vehicle < 0 or v == vehicle):
        state = wp.rand_init(seed[w, v], counter[w, v])
        counter[w, v] += 1
        s = sigma[w, v]
        gm[w, v] = wp.vec3d(s[0] * f64(wp.randn(state)), s[1] * f64(wp.randn(state)), s[2] * f64(wp.randn(state)))


@wp.kernel
def _check_finite(qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), qacc: wp.array2d(dtype=float),
                  diverged: wp.array(dtype=int)):
    w = wp.tid()
    for i in range(qpos.shape[1]):
        if not wp.isfinite(qpos[w, i]):
            diverged[w] = 1
    for i in range(qvel.shape[1]):
        if not (wp.isfinite(qvel[w, i]) and wp.isfinite(qacc[w, i])):
            diverged[w] = 1
