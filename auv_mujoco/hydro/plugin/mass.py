"""The compiled plugin's writes into the hull's block of ``d->M``: added mass ``J^T M_A J`` and the implicit damping
``h J^T diag(theta_i d_i) J`` (``J = blockdiag(R^T, I)``), entry for entry as the Python path's
:class:`auv_mujoco.hydro.callback.mass.HullBlock`. The addresses of the block of M are resolved at init
(``R_MADR`` of the instance's resolved block ``ints``, 21 entries in ``tril`` order)."""

from __future__ import annotations

from numba import carray

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.model.packed import M_A
from auv_mujoco.hydro.model.plant import implicit_weight
from auv_mujoco.hydro.plugin import abi
from auv_mujoco.hydro.plugin.native import f64_ptr, load_i64

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_JIT)
def _ma(params, i, j):
    """``M_A`` in FLU (``T6 M_A T6``): the sign flips of y, z, q, r."""
    s = -1.0 if (i in (1, 2, 4, 5)) != (j in (1, 2, 4, 5)) else 1.0
    return s * params[M_A + 6 * i + j]


@njit(**_JIT)
def add_mass(params, R, d, ints):
    """``J^T M_A J`` (J = blockdiag(R^T, I), M_A in FLU) into the hull's lower-triangular block of ``d->M``:
    ``[R A11 R^T, R A12; A21 R^T, A22]``, entries summed in the order of ``G @ MA @ G.T``."""
    M = load_i64(d + abi.D_M)
    k = 0
    for i in range(6):
        for j in range(i + 1):
            b = 0.0
            for c in range(6):
                gm = 0.0  # (G MA)[i, c]
                for a in range(6):
                    g = (R[3 * i + a] if a < 3 else 0.0) if i < 3 else (1.0 if a == i else 0.0)
                    if g != 0.0:
                        gm += g * _ma(params, a, c)
                g = (R[3 * j + c] if c < 3 else 0.0) if j < 3 else (1.0 if c == j else 0.0)
                if g != 0.0:
                    b += gm * g
            p = carray(f64_ptr(M + 8 * ints[abi.R_MADR + k]), (1,))
            p[0] += b
            k += 1


@njit(**_JIT)
def _entry(d, ints, k):
    """Entry ``k`` (tril order) of the hull's block of ``d->M``."""
    return carray(f64_ptr(load_i64(d + abi.D_M) + 8 * ints[abi.R_MADR + k]), (1,))[0]


@njit(**_JIT)
def weigh_damping(h, damp, R, d, ints):
    """``damp[i] *= implicit_weight(h damp[i] / m_i)`` with ``m_i`` the block's inertia on body axis ``i``, as
    :meth:`HullBlock.axis_inertia` and :meth:`Hydrodynamics._apply`."""
    # tril order: (0,0)=0 (1,0)=1 (1,1)=2 (2,0)=3 (2,1)=4 (2,2)=5; (3,3)=9 (4,4)=14 (5,5)=20
    m00, m10, m11, m20, m21, m22 = (_entry(d, ints, 0), _entry(d, ints, 1), _entry(d, ints, 2),
                                    _entry(d, ints, 3), _entry(d, ints, 4), _entry(d, ints, 5))
    for i in range(3):
        r0, r1, r2 = R[i], R[3 + i], R[6 + i]  # column i of R
        acc = 0.0
        acc += r0 * m00 * r0
        acc += r0 * m10 * r1
        acc += r0 * m20 * r2
        acc += r1 * m10 * r0
        acc += r1 * m11 * r1
        acc += r1 * m21 * r2
        acc += r2 * m20 * r0
        acc += r2 * m21 * r1
        acc += r2 * m22 * r2
        damp[i] = implicit_weight(h * damp[i] / acc) * damp[i]
    for i, k in ((3, 9), (4, 14), (5, 20)):
        damp[i] = implicit_weight(h * damp[i] / _entry(d, ints, k)) * damp[i]


@njit(**_JIT)
def add_damping(h, damp, R, d, ints):
    """``h J^T diag(damp) J`` into the same block (``damp`` FRD; a diagonal is the same in FLU):
    ``[R diag(d_lin) R^T, 0; 0, diag(d_ang)]``, as :meth:`HullBlock.add_damping`."""
    M = load_i64(d + abi.D_M)
    k = 0
    for i in range(6):
        for j in range(i + 1):
            if i < 3:
                b = (R[3 * i] * damp[0] * R[3 * j] + R[3 * i + 1] * damp[1] * R[3 * j + 1]
                     + R[3 * i + 2] * damp[2] * R[3 * j + 2])
            else:
                b = damp[i] if i == j else 0.0
            if b != 0.0:
                p = carray(f64_ptr(M + 8 * ints[abi.R_MADR + k]), (1,))
                p[0] += h * b
            k += 1
