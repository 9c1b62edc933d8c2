"""The passive callback's handle: the hydrodynamics of one vehicle on one ``MjData`` of a plain model.

MuJoCo's passive callback is process-global, so one dispatcher serves every attached ``MjData``, and calls
every handle of it (one per vehicle: a model may hold several, each under its own name prefix). Per
evaluation (once per ``mj_step`` with Euler / implicitfast, four times with RK4, once per ``mj_forward``) the
current is brought to the data's time (:mod:`current`), then one evaluation (:mod:`tau`) adds ``tau`` to
``qfrc_passive``, ``J^T M_A J`` to the hull's block of ``data.M`` (:mod:`mass`) so that ``-M_A nu_r_dot`` is
implicit, and with Euler and implicitfast the stiff damping terms ``h J^T D_theta J`` (:mod:`damping`), and redoes
the factorisation. Any other ``MjData`` of a model with a handle attached warns that it steps dry (:mod:`dry`).

While attached, the MuJoCo fluid model, the buoyancy ``gravcomp`` and the plain-MuJoCo thrust gain of the
model are switched off (the plant replaces them) and the current is written to ``opt.wind``; ``detach()``
restores all of it, and so does dropping the handle (the dispatcher holds handles weakly).
"""

from __future__ import annotations

import contextlib
import ctypes
import weakref

import mujoco

from auv_mujoco.hydro.callback import dry, tau
from auv_mujoco.hydro.callback.current import WARNING_CHECK_INTERVAL, CurrentClock
from auv_mujoco.hydro.handles import VehicleHandle, WarningWatch, check_controls, check_pair
from auv_mujoco.hydro.model.current import OceanCurrent
from auv_mujoco.hydro.model.params import ParameterError, build_plant, hull, subtree, vehicle_prefix
from auv_mujoco.hydro.plugin import spec

# Weak: a handle nobody holds (an env dropped without close()) is detached by its finalizer, which frees its
# MjModel / MjData; a strong registry kept every one alive (7 MB per env).
_HANDLES: dict[int, tuple[weakref.ref[Hydrodynamics], ...]] = {}  # address of the mjData -> its handles
# id(model) -> {"model" or a hull body id: [handle count, restores what attaching switched off of it]}
_MODELS: dict[int, dict] = {}
_PASSIVE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)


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


class Hydrodynamics(VehicleHandle):
    """Fossen hydrodynamics of one vehicle (``prefix``, :func:`~auv_mujoco.hydro.model.params.vehicle_prefix`)
    attached to one ``(MjModel, MjData)``. Use :func:`attach`; ``detach()`` undoes it."""

    #: the engine computing the forces: MuJoCo's passive callback, for this data alone (:attr:`evaluator`: by what)
    ENGINE = "callback"
    #: MuJoCo warnings are checked every this many steps, on every reset and on ``detach()``.
    WARNING_CHECK_INTERVAL = WARNING_CHECK_INTERVAL

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, current: OceanCurrent | None = None,
                 prefix: str | None = None, *, reference: bool = False):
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
        self._R = data.xmat[self.body_id].reshape(3, 3)
        self._qvel = data.qvel[self.dof:self.dof + 6]
        # the compiled kernels where they run, unless the reference is asked for: the same terms (tests/test_engines.py)
        compiled = not reference and spec.available()
        self._evaluate = (tau.KernelEvaluation if compiled else tau.PlantEvaluation)(self)
        #: which evaluator computes the terms: "kernels" (compiled) or "plant" (the Python reference)
        self.evaluator = self._evaluate.NAME
        self._watch = WarningWatch(data)
        self._clock = CurrentClock(data.time, self._watch.surface)  # not a method of self: no cycle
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


    # -- per evaluation -------------------------------------------------------------------------------------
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
        if d.time != self._clock.t:
            self._clock.advance(self.current, m, d)
        self._evaluate(m, d, self.current)
