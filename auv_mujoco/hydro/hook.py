"""The MuJoCo side of the hydrodynamics: gather state, call the plant, write forces and added mass.

MuJoCo's passive callback is process-global, so one dispatcher serves every attached ``MjData``, and calls
every handle of it (one per vehicle: a model may hold several, each under its own name prefix). Per
evaluation (once per ``mj_step`` with Euler / implicitfast, four times with RK4, once per ``mj_forward``):

1. ``nu_r`` from the hull's free joint and the current, in FRD; actuator states from ``data.act``;
2. ``tau`` from the plant, mapped to the free joint (world force, body torque) into ``qfrc_passive``;
3. ``J^T M_A J`` added to the hull's block of ``data.M`` (:mod:`mass_block`) and the factorisation redone, so that
   ``-M_A nu_r_dot`` is implicit and stays stable when added mass exceeds the body mass; with Euler and
   implicitfast also ``h J^T D_theta J`` (``D_theta = diag(theta_i d_i)``, ``d`` = ``plant.damping_diagonal``,
   ``theta_i`` = ``plant.implicit_weight`` of the axis' stiffness) with its frame term ``plant.damping_bias``,
   which makes the stiff damping implicit.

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

from auv_mujoco.hydro import compiled, dry
from auv_mujoco.hydro.common import HullVelocities, WarningWatch, check_controls, check_pair
from auv_mujoco.hydro.current import OceanCurrent
from auv_mujoco.hydro.fossen import T6
from auv_mujoco.hydro.mass_block import HullBlock
from auv_mujoco.hydro.params import ParameterError, build_plant, hull, subtree, vehicle_prefix
from auv_mujoco.hydro.plant import IMPLICIT_FROM, implicit_weight
from auv_mujoco.hydro.plugin_handle import PluginHydrodynamics

# Weak: a handle nobody holds (an env dropped without close()) is detached by its finalizer, which frees its
# MjModel / MjData; a strong registry kept every one alive (7 MB per env).
_HANDLES: dict[int, tuple[weakref.ref[Hydrodynamics], ...]] = {}  # address of the mjData -> its handles
# id(model) -> {"model" or a hull body id: [handle count, restores what attaching switched off of it]}
_MODELS: dict[int, dict] = {}
_PASSIVE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
#: False: the damping stays explicit on this path (benchmarks/stability_sweep.py compares); the plugin compiles it in.
IMPLICIT_DAMPING = True


@_PASSIVE
def _dispatch(m_ptr, d_ptr):
    # A C-level callback, called with raw pointers: MuJoCo also runs it on the temporary mjData of every model
    # compilation, which a Python-level callback cannot receive. Exceptions cannot cross it, so controls are
    # validated in Hydrodynamics.step() and bad states surface through MuJoCo's warnings.
    refs = _HANDLES.get(d_ptr, ())
    if not refs and m_ptr in dry.WATCHED:
        dry.warn(m_ptr, d_ptr)
    for ref in refs:  # a tuple: a finalizer running meanwhile replaces it, never mutates it
        h = ref()
        if h is not None:
            h._apply(h.model, h.data)


def _switch_off(m, bodies, actuators, fluid):
    """Zero what the plant replaces: MuJoCo's fluid model (with ``fluid``; the wind is the current's), the buoyancy
    ``gravcomp`` of ``bodies``, the thrust gain of ``actuators``; returns what restores them."""
    saved = m.opt.density, m.opt.viscosity, m.opt.wind.copy(), m.body_gravcomp[bodies], m.actuator_gainprm[actuators]
    if fluid:
        m.opt.density = m.opt.viscosity = 0.0
    m.body_gravcomp[bodies], m.actuator_gainprm[actuators] = 0.0, 0.0

    def restore():
        if fluid:
            m.opt.density, m.opt.viscosity, m.opt.wind[:] = saved[:3]
        m.body_gravcomp[bodies], m.actuator_gainprm[actuators] = saved[3:]
    return restore


def _release(key: int, ref: weakref.ref, model: mujoco.MjModel, entry: dict, hull_id: int) -> None:
    """Forget one handle: what ``detach()`` does, also run when a handle is garbage-collected (so it must not
    reference the handle). Restores a vehicle's fields once no handle uses it, the model's once none does."""
    rest = tuple(r for r in _HANDLES.pop(key, ()) if r is not ref)
    if rest:
        _HANDLES[key] = rest
    for k in (hull_id, "model"):
        entry[k][0] -= 1
        if entry[k][0] == 0:
            entry.pop(k)[1]()
    if not entry:
        del _MODELS[id(model)]
    dry.unwatch(model)
    if not _HANDLES and mujoco.get_mjcb_passive() is _dispatch:  # a foreign callback is not ours to clear
        mujoco.set_mjcb_passive(None)


class Hydrodynamics(HullVelocities):
    """Fossen hydrodynamics of one vehicle (``prefix``, :func:`~auv_mujoco.hydro.params.vehicle_prefix`) attached to
    one ``(MjModel, MjData)``. Use :func:`attach`; ``detach()`` undoes it."""

    #: the engine computing the forces: the Python plant in MuJoCo's passive callback
    ENGINE = "callback"
    #: MuJoCo warnings are checked every this many steps, on every reset and on ``detach()``.
    WARNING_CHECK_INTERVAL = 100

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, current: OceanCurrent | None = None,
                 prefix: str | None = None):
        check_pair(model, data)
        self.model, self.data = model, data
        self.prefix = vehicle_prefix(model, prefix)
        # The free body is the hull, or the attachment frame it is welded to (same frame): its dofs move the hull.
        self.body_id, free, self.dof = hull(model, self.prefix)
        if model.body_simple[free]:
            raise ParameterError(f"body '{model.body(free).name}' of the hull needs simple=\"false\" (added mass "
                                 "enters its mass matrix)")
        self.plant, self.actuator_ids = build_plant(model, self.body_id, self.prefix)
        self.act_adr = [int(model.actuator_actadr[a]) for a in self.actuator_ids]
        self.current = current if current is not None else OceanCurrent()
        self._xmat = data.xmat[self.body_id]
        self._R = self._xmat.reshape(3, 3)
        self._block = HullBlock(model, data, self.dof, self._R, T6 @ self.plant.M_A @ T6)  # M_A in FLU
        self._inertia_floor = None  # half the axis inertia at the first evaluation (data.M is unset before it)
        self._damping_bound = getattr(self.plant, "damping_bound", None)  # cheap, where the diagonal is costly
        self._qvel = data.qvel[self.dof:self.dof + 6]
        self._qfrc = data.qfrc_passive[self.dof:self.dof + 6]
        self._t_current = data.time
        self._watch = WarningWatch(data)
        self._steps = 0
        self._subtree = subtree(model, self.body_id)
        self._finalizer = None
        self.attached = False

    # -- lifecycle ------------------------------------------------------------------------------------------
    def attach(self) -> Hydrodynamics:
        key = self.data._address
        if any(getattr(r(), "body_id", None) == self.body_id for r in _HANDLES.get(key, ())):
            raise RuntimeError(f"hydrodynamics are already attached to vehicle '{self.prefix}' (hull "
                               f"'{self.model.body(self.body_id).name}') of this MjData")
        installed = mujoco.get_mjcb_passive()
        if installed is not None and installed is not _dispatch:
            raise RuntimeError("another mjcb_passive callback is installed; remove it before attaching")
        m = self.model
        entry = _MODELS.setdefault(id(m), {})
        if "model" not in entry:
            entry["model"] = [0, _switch_off(m, [], [], fluid=True)]
        if self.body_id not in entry:
            thrust = [a for a in self.actuator_ids if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE]
            entry[self.body_id] = [0, _switch_off(m, self._subtree, thrust, fluid=False)]
        for k in (self.body_id, "model"):
            entry[k][0] += 1
        dry.watch(m)
        ref = weakref.ref(self)
        _HANDLES[key] = (*_HANDLES.get(key, ()), ref)
        self._finalizer = weakref.finalize(self, _release, key, ref, m, entry, self.body_id)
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
        nu_r = (r0 * wx + r3 * wy + r6 * wz, -(r1 * wx + r4 * wy + r7 * wz), -(r2 * wx + r5 * wy + r8 * wz),
                p, -q, -r)
        act = [act[i] for i in self.act_adr]
        dVc = (r0 * ax + r3 * ay + r6 * az, -(r1 * ax + r4 * ay + r7 * az), -(r2 * ax + r5 * ay + r8 * az))
        tau = self.plant.tau(nu_r, (-r6, r7, r8), act, dVc)  # (-r6, r7, r8): world z-down axis in body FRD
        self._block.add_added_mass()
        # RK4's stages need the true acceleration; IMPLICIT_DAMPING = False: the explicit damping, for comparisons
        if IMPLICIT_DAMPING and m.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
            self._implicit_damping(m.opt.timestep, nu_r, act, dVc, tau)
        fx, fy, fz = tau[0], -tau[1], -tau[2]  # FRD -> FLU
        f = self._qfrc  # free joint: world force at the body origin, torque in the body frame
        f[0] += r0 * fx + r1 * fy + r2 * fz
        f[1] += r3 * fx + r4 * fy + r5 * fz
        f[2] += r6 * fx + r7 * fy + r8 * fz
        f[3] += tau[3]
        f[4] -= tau[4]
        f[5] -= tau[5]
        mujoco.mj_factorM(m, d)
        if d.nefc:
            mujoco.mj_projectConstraint(m, d)

    def _implicit_damping(self, h, nu_r, act, dVc, tau):
        """The stiff damping terms into the block and their frame term into ``tau`` (``Plant.damping_diagonal``).
        Skipped, as the plugin's weights would be exactly 0, while every axis is below half the threshold stiffness
        against half its inertia at the first evaluation (moving fins change it by far less)."""
        if self._inertia_floor is None:
            self._inertia_floor = [0.5 * IMPLICIT_FROM * mk for mk in self._block.axis_inertia()]
        bound = self._damping_bound
        if bound is not None and all(h * bk <= fk for bk, fk in zip(bound(nu_r), self._inertia_floor)):
            return
        damping = self.plant.damping_diagonal(nu_r, act)
        if all(h * dk <= fk for dk, fk in zip(damping, self._inertia_floor)):
            return
        damping = [implicit_weight(h * dk / mk) * dk for dk, mk in zip(damping, self._block.axis_inertia())]
        bx, by, bz = self.plant.damping_bias(h, damping, nu_r, dVc)
        tau[0] += bx
        tau[1] += by
        tau[2] += bz
        self._block.add_damping(h, damping)


def attach(model: mujoco.MjModel, data: mujoco.MjData, current: OceanCurrent | None = None,
           prefix: str | None = None):
    """Attach the hydrodynamics of the vehicle under ``prefix`` (None: the model's only one; ``"auv1/"`` for one
    attached so with PyMJCF) to ``(model, data)``: a handle (also a context manager), one per vehicle of a data.
    On a plain model this is the Python path: a passive callback, which holds the handle weakly (dropping its last
    reference detaches it, so keep it while stepping). Where the compiled plugin serves the vehicle
    (:func:`auv_mujoco.hydro.add_plugin`) the engine computes the forces and the handle binds the current. The
    handle's ``ENGINE`` says which: ``"callback"`` or ``"plugin"``."""
    prefix = vehicle_prefix(model, prefix)
    if compiled.instance(model, prefix) >= 0:
        return PluginHydrodynamics(model, data, current, prefix).attach()
    return Hydrodynamics(model, data, current, prefix).attach()
