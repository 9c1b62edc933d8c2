"""The ocean current on the MuJoCo Warp backend: :meth:`OceanCurrent.step` and :meth:`OceanCurrent.reset` for every
(world, vehicle), with draws from Warp's per-thread generator (``NOISE_DEVICE``) or uploaded by the host
(``NOISE_HOST``, :class:`auv_mujoco.hydro.mjwarp.handle.WarpHydrodynamics`)."""

from __future__ import annotations

import warp as wp

from auv_mujoco.hydro.mjwarp.tau import f64

NOISE_DEVICE, NOISE_HOST = 0, 1
NOISE_BLOCK = 128  # host-mode draws held per (world, vehicle): physics steps per control step at most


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
def advance(mode: int, timestep: wp.array(dtype=float), sigma: wp.array2d(dtype=wp.vec3d),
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
def redraw(vehicle: int, reset: wp.array(dtype=bool), sigma: wp.array2d(dtype=wp.vec3d),
                    gm: wp.array2d(dtype=wp.vec3d), seed: wp.array2d(dtype=int), counter: wp.array2d(dtype=int)):
    """:meth:`OceanCurrent.reset` on the device's draws, for the worlds in ``reset`` (``vehicle`` -1: all)."""
    w, v = wp.tid()
    if reset[w] and (vehicle < 0 or v == vehicle):
        state = wp.rand_init(seed[w, v], counter[w, v])
        counter[w, v] += 1
        s = sigma[w, v]
        gm[w, v] = wp.vec3d(s[0] * f64(wp.randn(state)), s[1] * f64(wp.randn(state)), s[2] * f64(wp.randn(state)))
