"""The handle of a model that carries the compiled plugin: the engine computes the forces, this binds the current.

It offers what :class:`auv_mujoco.hydro.callback.handle.Hydrodynamics` offers (``plant``, ``current``, ``step``,
``check_ready``, ``detach``, body velocities, MuJoCo warnings as :class:`MujocoWarning`) with no Python on the
physics path. The ocean current's Gauss-Markov draws come from its seeded generator, drawn here in blocks before
each step call and consumed one per physics step by the plugin, in the order the Python path draws them; a reset
(time going back) redraws its stationary state, as there.
"""

from __future__ import annotations

import contextlib
import warnings
import weakref

import mujoco
import numpy as np

from auv_mujoco.hydro.handles import VehicleHandle, WarningWatch, check_controls, check_pair
from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.current import OceanCurrent
from auv_mujoco.hydro.model.params import ParameterError, build_plant, hull, numeric, vehicle_prefix
from auv_mujoco.hydro.plugin import abi
from auv_mujoco.hydro.plugin import spec as compiled

#: Handles attached now (weakly held: a dropped handle leaves it): what leak checks count.
ATTACHED: weakref.WeakSet = weakref.WeakSet()


class PluginHydrodynamics(VehicleHandle):
    """Fossen hydrodynamics of one vehicle (``prefix``) of a plugin model for one ``MjData``, bound to that
    vehicle's plugin instance and its slice of ``plugin_state``; see :func:`auv_mujoco.hydro.attach`."""

    #: the engine computing the forces: the compiled MuJoCo engine plugin, in every MjData of the model
    ENGINE = "plugin"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, current: OceanCurrent | None = None,
                 prefix: str | None = None):
        from auv_mujoco.hydro.plugin import data as blocks
        check_pair(model, data)
        self.model, self.data = model, data
        self.prefix = vehicle_prefix(model, prefix)
        self.instance = compiled.instance(model, self.prefix)
        if self.instance < 0:
            raise ParameterError(f"no '{abi.NAME}' instance of this model serves vehicle '{self.prefix}'")
        self.body_id, _, self.dof = hull(model, self.prefix)
        self.plant, self.actuator_ids = build_plant(model, self.body_id, self.prefix)
        self.act_adr = [int(model.actuator_actadr[a]) for a in self.actuator_ids]
        params = compiled.config(model, self.instance)["params"]
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, params)
        stored = numeric(model, params, int(model.numeric_size[i]) if i >= 0 else 0)
        expected = packed.pack(self.plant)
        # MuJoCo writes MJCF numbers with 6 significant digits: a saved and reloaded model matches to that.
        if stored.shape != expected.shape or not np.allclose(stored, expected, rtol=1e-5,
                                                             atol=1e-9 * np.abs(expected).max()):
            raise ParameterError(f"the model's '{params}' no longer matches its <custom> "
                                 "parameters; rebuild the spec with hydro.add_plugin after editing them")
        adr = int(model.plugin_stateadr[self.instance])
        self._state = data.plugin_state[adr:adr + abi.NSTATE]
        self._resolved = blocks.resolved(data, self.instance)  # made by the plugin's init, freed with the data
        if self._resolved is None:
            raise ParameterError(f"this MjData has no block of the plugin '{abi.NAME}' (its init did not run for it, "
                                 "as for an MjData of another model): it would apply no force")
        if self._resolved[abi.R_MODEL] != model._address:
            mujoco.mj_forward(model, data)  # a data made for another copy of the model: the plugin checks this one
        if self._resolved[abi.R_STATUS] != 1:
            raise ParameterError(f"the plugin '{abi.NAME}' refuses this model for this data (MuJoCo's warning named "
                                 "the defect): it would apply no force")
        self._R = data.xmat[self.body_id].reshape(3, 3)
        self._qvel = data.qvel[self.dof:self.dof + 6]
        self._watch = WarningWatch(data)
        self._t_seen = data.time
        self.feed = CurrentFeeds(self._state[None], [current if current is not None else OceanCurrent()])
        self.model.opt.wind[:] = self.current.velocity
        self.attached = True

    # -- the current, mirrored into the plugin state ------------------------------------------------------
    @property
    def current(self) -> OceanCurrent:
        return self.feed.currents[0]

    @current.setter
    def current(self, current: OceanCurrent) -> None:
        self.feed.set(0, current)
        self.model.opt.wind[:] = current.velocity

    def sync(self) -> None:
        """After a reset (time went back): the current's stationary state redrawn, as the Python path does, and the
        whole current written back into the (zeroed) plugin state."""
        if self.data.time < self._t_seen:
            self.feed.redraw(0)
            self._surface_warnings(self._t_seen)
        elif not self._state[abi.S_SYNCED]:  # reset where it was (t = 0 again): the current, not redrawn
            self.feed.push(0)
        self.model.opt.wind[:] = self.current.velocity
        self._t_seen = self.data.time

    # -- stepping -----------------------------------------------------------------------------------------
    def check_controls(self) -> None:
        """ValueError naming every actuator whose ``ctrl`` is NaN or infinite."""
        check_controls(self.model, self.data)

    def check_ready(self) -> None:
        """RuntimeError when detached; ValueError on a non-finite control."""
        if not self.attached:
            raise RuntimeError("hydrodynamics are detached from this MjData; attach them again before stepping")
        self.check_controls()

    def step(self, nstep: int = 1) -> None:
        """``mj_step`` ``nstep`` times after :meth:`check_ready`, the current's draws supplied in blocks."""
        done = 0
        while done < nstep:
            n = min(nstep - done, abi.NOISE_BLOCK)
            with self.stepping(n):
                mujoco.mj_step(self.model, self.data, n)
            done += n

    @contextlib.contextmanager
    def stepping(self, n: int):
        """Around code that advances the physics by up to ``n`` steps (an ``mj_forward`` after them included):
        inputs checked, ``n`` draws of the current supplied, and the Python side brought up to date after."""
        if n > abi.NOISE_BLOCK:
            raise ValueError(f"at most {abi.NOISE_BLOCK} steps per stepping() block, got {n}")
        self.check_ready()
        self.sync()
        if self.current.stochastic:
            self.feed.refill([0], n)
        try:
            yield
        finally:
            self.after_steps()

    def after_steps(self) -> None:
        """Bring the Python side up to date after steps taken elsewhere (a batch, a rollout)."""
        if not self.current.stochastic:  # nothing of the current's changes in the plugin
            self._watch.surface(self.data.time)
            self._t_seen = self.data.time
            return
        self.feed.pull([0])
        self.model.opt.wind[:] = self.current.velocity
        self._surface_warnings(self.data.time)
        self._t_seen = self.data.time

    def _surface_warnings(self, t):
        self._watch.surface(t)

    # -- lifecycle ----------------------------------------------------------------------------------------
    def attach(self) -> PluginHydrodynamics:
        key = self.data._address
        if any(h.data._address == key and h.instance == self.instance for h in ATTACHED):
            raise RuntimeError(f"hydrodynamics are already attached to vehicle '{self.prefix}' (plugin instance "
                               f"{self.instance}) of this MjData")
        self._resolved[abi.R_OFF] = 0
        self.attached = True
        ATTACHED.add(self)
        return self

    def detach(self) -> None:
        """Switch the plugin off for this data; the model keeps it, and its other datas the forces. The model was
        compiled without MuJoCo's fluid model and buoyancy gravcomp: for plain MuJoCo, load the plain model."""
        if self.attached:
            self._surface_warnings(self.data.time)
            self._resolved[abi.R_OFF] = 1
            self.attached = False
            ATTACHED.discard(self)




class CurrentFeeds:
    """The ocean currents of M plugin instances, through their rows ``state`` (M, NSTATE) of ``plugin_state``: one
    data's (M = 1, :class:`PluginHydrodynamics`) or the worlds of a ``mujoco.batch`` (the CPU batched env). Each
    current is written into its row, its Gauss-Markov draws supplied in blocks before steps from its own generator,
    its state read back after them; the draws the plugin did not use are the generator's next ones, kept here
    (``pending``) until the next refill or reset takes them."""

    def __init__(self, state: np.ndarray, currents):
        self.state = state
        m = len(state)
        self.currents: list = [None] * m
        self.pending = np.zeros((m, abi.NOISE_BLOCK, 3))
        self.count = np.zeros(m, dtype=np.int64)  # pending draws per row
        self._block = state[:, abi.S_NOISE:abi.S_NOISE + 3 * abi.NOISE_BLOCK].reshape(m, abi.NOISE_BLOCK, 3)
        for j, c in enumerate(currents):
            self.set(j, c)

    def set(self, j: int, current: OceanCurrent) -> None:
        """Row ``j``'s current, written into its row; draws of a replaced current's generator are not this one's."""
        self.currents[j] = current
        self.count[j] = 0
        self.push(j)

    def push(self, j: int) -> None:
        """Row ``j``'s whole current into its row (a reset of the data zeroes it)."""
        s, c = self.state[j], self.currents[j]
        s[abi.S_MEAN:abi.S_MEAN + 3] = c.mean
        s[abi.S_SIGMA:abi.S_SIGMA + 3] = c.sigma
        s[abi.S_MU] = c.mu
        s[abi.S_GM:abi.S_GM + 3] = c.gm
        s[abi.S_AVAIL] = s[abi.S_READ] = 0.0
        s[abi.S_SYNCED] = 1.0

    def redraw(self, j: int) -> None:
        """After a reset (time went back): row ``j``'s stationary state drawn anew (its first pending draw first)."""
        xi, k = None, self.count[j]
        if k:
            xi = self.pending[j, 0].copy()
            self.pending[j, :k - 1] = self.pending[j, 1:k]
            self.count[j] = k - 1
        self.currents[j].reset(xi)
        self.push(j)

    def refill(self, rows, n: int) -> None:
        """At least ``n`` draws ready for the plugin in each of ``rows`` (stochastic currents): the pending ones first;
        a row with fewer is filled to the block's capacity from its generator, so that the generator is called once in
        many steps (the same stream: the draws left unused stay pending)."""
        rows, ids = _index(rows)
        block, k = self._block, self.count
        most = int(k[rows].max(initial=0))
        if most:
            block[rows, :most] = self.pending[rows, :most]  # a row's cells beyond its count are not read
        for j in ids[k[rows] < n]:
            kj = k[j]
            block[j, kj:] = self.currents[j].rng.standard_normal((abi.NOISE_BLOCK - kj, 3))
            k[j] = abi.NOISE_BLOCK
        self.state[rows, abi.S_AVAIL] = k[rows]
        self.state[rows, abi.S_READ] = 0.0
        k[rows] = 0

    def pull(self, rows, update: bool = True) -> None:
        """After steps: the draws the plugin did not use kept as pending, a starved plugin warned of; ``update``: each
        current's Gauss-Markov state read back into its object (its ``velocity``)."""
        s, (rows, ids) = self.state, _index(rows)
        starved = s[rows, abi.S_STARVED]
        if starved.any():
            warnings.warn(compiled.CompiledUnavailable(
                f"the ocean current's noise ran out for {int(starved.max())} steps: step through the handle (or "
                "refill it) so the Gauss-Markov current follows its generator"), stacklevel=4)
            s[rows, abi.S_STARVED] = 0.0
        read, avail = s[rows, abi.S_READ], s[rows, abi.S_AVAIL]
        read = np.where((read >= 0) & (read <= abi.NOISE_BLOCK), read, abi.NOISE_BLOCK).astype(np.int64)  # a state
        avail = np.where((avail >= 0) & (avail <= abi.NOISE_BLOCK - read), avail, 0).astype(np.int64)  # set from
        k = int(avail.max(initial=0))  # outside: bounded
        if k:
            cells = read[:, None] + np.arange(k)  # within the block where avail reaches: the rest is not read
            cells = np.minimum(cells, abi.NOISE_BLOCK - 1)
            self.pending[rows, :k] = self._block[rows][np.arange(len(ids))[:, None], cells]
        self.count[rows] = avail
        s[rows, abi.S_AVAIL] = s[rows, abi.S_READ] = 0.0
        if update:
            for j in ids:
                c = self.currents[j]
                c.gm = s[j, abi.S_GM:abi.S_GM + 3].copy()
                c._update()


def _index(rows) -> tuple[slice | np.ndarray, np.ndarray]:
    """Rows as an index of the first axis and as an array: a slice where they are one ascending run (one data's
    row, a whole batch), whose views spare the copies of fancy indexing (tens of microseconds on every control step)."""
    ids = np.asarray(rows, dtype=np.int64)
    if len(ids) == 1:
        return slice(int(ids[0]), int(ids[0]) + 1), ids
    if len(ids) and (np.diff(ids) == 1).all():
        return slice(int(ids[0]), int(ids[-1]) + 1), ids
    return ids, ids
