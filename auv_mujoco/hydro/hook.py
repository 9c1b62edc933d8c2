"""The MuJoCo side of the hydrodynamics: gather state, call the plant, write forces and added mass.

MuJoCo's passive callback is process-global, so one dispatcher serves every attached ``MjData``. Per
evaluation (once per ``mj_step`` with Euler / implicitfast, four times with RK4, once per ``mj_forward``):

1. ``nu_r`` from the hull's free joint and the current, in FRD; actuator states from ``data.act``;
2. ``tau`` from the plant, mapped to the free joint (world force, body torque) into ``qfrc_passive``;
3. ``J^T M_A J`` added to the hull's block of ``data.M`` and the factorisation redone, so that ``-M_A nu_r_dot``
   is implicit and stays stable when added mass exceeds the body mass.

While attached, the MuJoCo fluid model, the buoyancy ``gravcomp`` and the plain-MuJoCo thrust gain of the
model are switched off (the plant replaces them) and the current is written to ``opt.wind``; ``detach()``
restores all of it, and so does dropping the handle (the dispatcher holds handles weakly).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import weakref

import mujoco
import numpy as np

from auv_mujoco.hydro import compiled
from auv_mujoco.hydro.common import WarningWatch, check_controls, check_pair
from auv_mujoco.hydro.current import OceanCurrent
from auv_mujoco.hydro.fossen import T6, body_velocity
from auv_mujoco.hydro.params import ParameterError, build_plant, text
from auv_mujoco.hydro.plugin_handle import PluginHydrodynamics

# Weak: a handle nobody holds (an env dropped without close()) is detached by its finalizer, which frees its
# MjModel / MjData; a strong registry kept every one alive (7 MB per env).
_HANDLES: dict[int, weakref.ref[Hydrodynamics]] = {}  # address of the mjData -> handle
_MODELS: dict[int, list] = {}  # id(model) -> [handle count, saved model fields]
_PASSIVE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)


@_PASSIVE
def _dispatch(m_ptr, d_ptr):
    # A C-level callback, called with raw pointers: MuJoCo also runs it on the temporary mjData of every model
    # compilation, which a Python-level callback cannot receive. Exceptions cannot cross it, so controls are
    # validated in Hydrodynamics.step() and bad states surface through MuJoCo's warnings.
    ref = _HANDLES.get(d_ptr)
    h = ref() if ref is not None else None
    if h is not None:
        h._apply(h.model, h.data)


def _release(key: int, model: mujoco.MjModel, entry: list) -> None:
    """Forget one handle: what ``detach()`` does, also run when a handle is garbage-collected (so it must not
    reference the handle). Restores the model's fields once no handle uses it."""
    _HANDLES.pop(key, None)
    entry[0] -= 1
    if entry[0] == 0:
        saved = entry[1]
        model.opt.density, model.opt.viscosity = saved["density"], saved["viscosity"]
        model.opt.wind[:] = saved["wind"]
        for b, g in saved["gravcomp"].items():
            model.body_gravcomp[b] = g
        for a, gain in saved["gain"].items():
            model.actuator_gainprm[a, :] = gain
        del _MODELS[id(model)]
    if not _HANDLES and mujoco.get_mjcb_passive() is _dispatch:  # a foreign callback is not ours to clear
        mujoco.set_mjcb_passive(None)


class Hydrodynamics:
    """Fossen hydrodynamics attached to one ``(MjModel, MjData)``. Use :func:`attach`; ``detach()`` undoes it."""

    #: MuJoCo warnings are checked every this many steps, on every reset and on ``detach()``.
    WARNING_CHECK_INTERVAL = 100

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, current: OceanCurrent | None = None):
        check_pair(model, data)
        self.model, self.data = model, data
        body = text(model, "hydro/body")
        self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if self.body_id < 0:
            raise ParameterError(f"'hydro/body' names body '{body}', which the model does not have")
        jnt = model.body_jntadr[self.body_id]
        if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ParameterError(f"hull body '{body}' must have a free joint as its first joint")
        if model.body_simple[self.body_id]:
            raise ParameterError(f"hull body '{body}' needs simple=\"false\" (added mass enters its mass matrix)")
        self.dof = int(model.jnt_dofadr[jnt])
        self.plant, self.actuator_ids = build_plant(model, self.body_id)
        self.act_adr = [int(model.actuator_actadr[a]) for a in self.actuator_ids]
        self.current = current if current is not None else OceanCurrent()
        self._MA = T6 @ self.plant.M_A @ T6  # FLU
        self._G = np.eye(6)
        self._G3 = self._G[:3, :3]
        self._GMA = np.empty((6, 6))
        self._B = np.empty((6, 6))
        self._tril_flat = np.ravel_multi_index(np.tril_indices(6), (6, 6))
        idx = self._mass_matrix_index()
        # Views into MjData's fixed buffers, made once: the hot path then touches no MuJoCo attribute.
        self._M_index = idx
        self._M_block = data.M[idx[0]:idx[0] + 21] if np.array_equal(idx, idx[0] + np.arange(21)) else None
        self._xmat = data.xmat[self.body_id]
        self._R = self._xmat.reshape(3, 3)
        self._qvel = data.qvel[self.dof:self.dof + 6]
        self._qfrc = data.qfrc_passive[self.dof:self.dof + 6]
        self._t_current = data.time
        self._watch = WarningWatch(data)
        self._steps = 0
        self._subtree = [b for b in range(model.nbody) if self._in_subtree(b)]
        self._finalizer = None
        self.attached = False

    def _in_subtree(self, b):
        while b > 0:
            if b == self.body_id:
                return True
            b = self.model.body_parentid[b]
        return False

    def _mass_matrix_index(self):
        """Addresses in the sparse ``data.M`` of the hull's 6x6 lower-triangular block, in ``tril`` order."""
        m = self.model
        idx = []
        for i, j in zip(*np.tril_indices(6)):
            row = self.dof + i
            adr = m.M_rowadr[row]
            cols = list(m.M_colind[adr:adr + m.M_rownnz[row]])
            idx.append(adr + cols.index(self.dof + j))
        return np.array(idx)

    # -- lifecycle ------------------------------------------------------------------------------------------
    def attach(self) -> Hydrodynamics:
        key = self.data._address
        if key in _HANDLES:
            raise RuntimeError("hydrodynamics are already attached to this MjData")
        installed = mujoco.get_mjcb_passive()
        if installed is not None and installed is not _dispatch:
            raise RuntimeError("another mjcb_passive callback is installed; remove it before attaching")
        m = self.model
        entry = _MODELS.get(id(m))
        if entry is None:
            thrust = [a for a in self.actuator_ids if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE]
            saved = dict(density=m.opt.density, viscosity=m.opt.viscosity, wind=m.opt.wind.copy(),
                         gravcomp={b: m.body_gravcomp[b] for b in self._subtree},
                         gain={a: m.actuator_gainprm[a].copy() for a in thrust})
            m.opt.density = 0.0
            m.opt.viscosity = 0.0
            for b in self._subtree:
                m.body_gravcomp[b] = 0.0
            for a in thrust:
                m.actuator_gainprm[a, :] = 0.0
            entry = _MODELS[id(m)] = [0, saved]
        entry[0] += 1
        _HANDLES[key] = weakref.ref(self)
        self._finalizer = weakref.finalize(self, _release, key, m, entry)
        self._finalizer.atexit = False  # at interpreter exit the models go too; nothing to restore
        # Installed after registering: a gc pass in between may finalize the last other handle, which clears the
        # callback when the registry is empty.
        if mujoco.get_mjcb_passive() is None:
            mujoco.set_mjcb_passive(_dispatch)
        m.opt.wind[:] = self.current.velocity
        self.attached = True
        return self

    def detach(self) -> None:
        """Restore plain MuJoCo for this data (and the model's fields once no handle uses it)."""
        if not self.attached:
            return
        self._surface_warnings(self.data.time)
        self._finalizer()  # _release, once
        self.attached = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.detach()

    # -- per evaluation -------------------------------------------------------------------------------------
    def _advance_time(self, m, d):
        t = d.time
        if t < self._t_current:  # reset by the user, or by MuJoCo after a bad state (with a warning)
            self.current.reset()
            # d.time is already the reset's: a divergence happened by the last time seen before it
            self._surface_warnings(self._t_current)
            self._t_current = t
            m.opt.wind[:] = self.current.velocity
        elif t - self._t_current >= 0.999 * m.opt.timestep:
            self.current.step(t - self._t_current)
            self._t_current = t
            self._steps += 1
            if self._steps % self.WARNING_CHECK_INTERVAL == 0:
                self._surface_warnings(t)
            if self.current.stochastic:
                m.opt.wind[:] = self.current.velocity

    def _surface_warnings(self, t):
        self._watch.surface(t)

    def check_controls(self) -> None:
        """ValueError naming every actuator whose ``ctrl`` is NaN or infinite."""
        check_controls(self.model, self.data)

    def check_ready(self) -> None:
        """Everything a step needs, checked before it: RuntimeError unless this handle is attached and its callback
        is MuJoCo's (``mujoco.set_mjcb_passive`` elsewhere replaces it, and the steps would then run without any
        hydrodynamics); then :meth:`check_controls`."""
        if not self.attached:
            raise RuntimeError("hydrodynamics are detached from this MjData; attach them again before stepping")
        if mujoco.get_mjcb_passive() is not _dispatch:  # the setter keeps the very object given to it
            raise RuntimeError("the mjcb_passive callback of auv_mujoco.hydro was replaced "
                               f"(now {mujoco.get_mjcb_passive()!r}): stepping would run without hydrodynamics")
        self.check_controls()

    def step(self, nstep: int = 1) -> None:
        """``mj_step`` after :meth:`check_ready`: a replaced callback or bad input raises before anything moves."""
        self.check_ready()
        mujoco.mj_step(self.model, self.data, nstep)

    @contextlib.contextmanager
    def stepping(self, n: int):
        """Around code that advances the physics by up to ``n`` steps: :meth:`check_ready` first (the plugin path's
        handle also supplies the current's draws here)."""
        self.check_ready()
        yield

    def sync(self) -> None:
        """Nothing to do on this path (the callback sees resets itself); the plugin path's handle redraws its
        current here."""

    def after_steps(self) -> None:
        """Nothing to do on this path; the plugin path's handle reads the current back after foreign steps."""

    def _apply(self, m, d):
        if d.time != self._t_current:
            self._advance_time(m, d)
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = self._xmat.tolist()
        vx, vy, vz, p, q, r = self._qvel.tolist()
        cx, cy, cz = self.current.velocity
        wx, wy, wz = vx - cx, vy - cy, vz - cz
        ax, ay, az = self.current.rate
        act = d.act.tolist()
        if not math.isfinite(math.fsum(act)):
            return  # a NaN control reached the lag state; MuJoCo warns (BADCTRL) and resets
        # nu_r in FRD: T6 fossen.body_velocity(R, qvel, v_c), unrolled into scalars on this hot path (tests/test_hook.py
        # holds it to the reference).
        tau = self.plant.tau(
            (r0 * wx + r3 * wy + r6 * wz, -(r1 * wx + r4 * wy + r7 * wz), -(r2 * wx + r5 * wy + r8 * wz),
             p, -q, -r),
            (-r6, r7, r8),  # world z-down axis in body FRD
            [act[i] for i in self.act_adr],
            (r0 * ax + r3 * ay + r6 * az, -(r1 * ax + r4 * ay + r7 * az), -(r2 * ax + r5 * ay + r8 * az)))
        fx, fy, fz = tau[0], -tau[1], -tau[2]  # FRD -> FLU
        f = self._qfrc  # free joint: world force at the body origin, torque in the body frame
        f[0] += r0 * fx + r1 * fy + r2 * fz
        f[1] += r3 * fx + r4 * fy + r5 * fz
        f[2] += r6 * fx + r7 * fy + r8 * fz
        f[3] += tau[3]
        f[4] -= tau[4]
        f[5] -= tau[5]
        # J^T M_A J with J = blockdiag(R^T, I): the added mass as seen by the free joint's coordinates.
        self._G3[:] = self._R
        np.matmul(self._G, self._MA, out=self._GMA)
        np.matmul(self._GMA, self._G.T, out=self._B)
        block = self._B.take(self._tril_flat)
        if self._M_block is not None:
            self._M_block += block
        else:
            d.M[self._M_index] += block
        mujoco.mj_factorM(m, d)
        if d.nefc:
            mujoco.mj_projectConstraint(m, d)

    # -- conveniences ---------------------------------------------------------------------------------------
    def body_velocity(self):
        """``nu`` (FLU: u, v, w, p, q, r; m/s, rad/s) of the hull now, over ground."""
        return body_velocity(self._R, self._qvel)

    def body_velocity_relative(self):
        """``nu_r`` (FLU: u, v, w, p, q, r; m/s, rad/s) of the hull now, relative to the current."""
        return body_velocity(self._R, self._qvel, np.asarray(self.current.velocity))


def attach(model: mujoco.MjModel, data: mujoco.MjData, current: OceanCurrent | None = None):
    """Attach the hydrodynamics to ``(model, data)``; returns the handle (also a context manager).

    On a plain model this is the Python path: a passive callback, which holds the handle weakly (dropping its
    last reference detaches it, so keep it while stepping). On a model that declares the compiled plugin
    (:func:`auv_mujoco.hydro.add_plugin`) the engine computes the forces and the handle binds the current."""
    if compiled.instance(model) >= 0:
        return PluginHydrodynamics(model, data, current).attach()
    return Hydrodynamics(model, data, current).attach()
