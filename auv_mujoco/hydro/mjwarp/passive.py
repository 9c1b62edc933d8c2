"""One evaluation of the hydrodynamics inside MuJoCo Warp's step, for every (world, vehicle) at once.

MuJoCo Warp calls ``Model.callback.passive`` at the end of its passive stage, after ``qfrc_passive`` is assembled
and before ``fwd_acceleration`` factorises ``d.M`` (``docs/design/warp_backend.md``, section 1). The plant kernel
runs there, one thread per (world, vehicle): ``tau`` into ``qfrc_passive`` and ``J^T M_A J`` (plus the implicit
damping ``h J^T diag(theta d) J`` off RK4) into the hull's block of ``d.M``, which MuJoCo Warp then factorises
itself; the CPU path has to call ``mj_factorM`` because C factorised earlier. Parameters come from the model, read
by the CPU path's own readers (:func:`params.build_plant`, :func:`packed.pack`, :func:`handles.block_addresses`).

The ocean current it reads advances once per physics step, between MuJoCo Warp steps (:mod:`current`; RK4's four
passive calls per step see one current). A non-finite control or state flags its world in ``diverged``; worlds
never read each other's state.
"""

from __future__ import annotations

import warp as wp

from auv_mujoco.hydro.mjwarp.damping import damping
from auv_mujoco.hydro.mjwarp.mass import added_mass, damping_block, weigh_damping
from auv_mujoco.hydro.mjwarp.tau import f64, tau, vec6d, vec8d
from auv_mujoco.hydro.model.packed import N_ACT


@wp.kernel
def plant(rk4: int, timestep: wp.array(dtype=float), p: wp.array2d(dtype=f64), body: wp.array(dtype=int),
           dof: wp.array(dtype=int), act_adr: wp.array2d(dtype=int), madr: wp.array2d(dtype=int),
           mean: wp.array2d(dtype=wp.vec3d), gm: wp.array2d(dtype=wp.vec3d), mu: wp.array2d(dtype=f64),
           qvel: wp.array2d(dtype=float), act: wp.array2d(dtype=float), xmat: wp.array2d(dtype=wp.mat33f),
           qfrc_passive: wp.array2d(dtype=float), M: wp.array2d(dtype=float), diverged: wp.array(dtype=int)):
    """:func:`engine._apply` for vehicle ``v`` of world ``w``, minus the factorisation MuJoCo Warp does next."""
    w, v = wp.tid()
    a = vec8d()
    for i in range(int(p[v, N_ACT])):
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


@wp.kernel
def check_finite(qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), qacc: wp.array2d(dtype=float),
                  diverged: wp.array(dtype=int)):
    w = wp.tid()
    for i in range(qpos.shape[1]):
        if not wp.isfinite(qpos[w, i]):
            diverged[w] = 1
    for i in range(qvel.shape[1]):
        if not (wp.isfinite(qvel[w, i]) and wp.isfinite(qacc[w, i])):
            diverged[w] = 1
