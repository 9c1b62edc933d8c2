"""The ocean current in the engine plugin: the Gauss-Markov step of :meth:`OceanCurrent.step` on the plugin's
state (:data:`abi.S_MEAN` ..., the draws Python refills from the current's seeded generator)."""

from __future__ import annotations

import math

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.plugin import abi
from auv_mujoco.hydro.plugin.native import load_f64

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_JIT)
def advance(m, d, state):
    """The Gauss-Markov step of :meth:`OceanCurrent.step` once a physics step has passed (same arithmetic). The
    draws' cursor comes from the state, so it is bounded: outside the block, the step goes without a draw."""
    t = load_f64(d + abi.D_TIME)
    t_last = state[abi.S_T]
    if t < t_last:  # a reset: Python redraws the current's state from its generator (handle.PluginHydrodynamics.sync)
        state[abi.S_T] = t
    elif t - t_last >= 0.999 * load_f64(m + abi.M_TIMESTEP):
        h = t - t_last
        if (state[abi.S_SIGMA] > 0 or state[abi.S_SIGMA + 1] > 0 or state[abi.S_SIGMA + 2] > 0) and h > 0:
            a = math.exp(-state[abi.S_MU] * h)
            s = math.sqrt(1.0 - a * a)
            read = state[abi.S_READ]
            have = state[abi.S_AVAIL] > 0 and 0.0 <= read < abi.NOISE_BLOCK  # NaN: False
            j = abi.S_NOISE + 3 * int(read) if have else 0
            for i in range(3):
                xi = state[j + i] if have else 0.0
                state[abi.S_GM + i] = a * state[abi.S_GM + i] + state[abi.S_SIGMA + i] * s * xi
            if have:
                state[abi.S_AVAIL] -= 1
                state[abi.S_READ] += 1
            else:
                state[abi.S_STARVED] += 1
        state[abi.S_T] = t
