"""One shard of the CPU batched env (:mod:`~auv_mujoco.tasks.batch_env`): a contiguous range of its worlds in one
``mujoco.batch.Batch`` (persistent: one ``MjData`` a world, the compiled hydrodynamics plugin in it) stepped on one
thread, with the task's batched terms of those worlds.

A shard's :meth:`Shard.advance` is a whole control step of its worlds: controls, the substeps with the sensors off
and ``mj_forward`` with them on (MuJoCo releases the GIL), then the terms in numpy (which hold it). The env runs one
shard per thread, so that one shard's Python overlaps the other's C.
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from auv_mujoco.hydro.model.current import OceanCurrent
from auv_mujoco.hydro.plugin import abi
from auv_mujoco.hydro.plugin.handle import CurrentFeeds
from auv_mujoco.tasks.hull import Hull

STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # a batch's state rows
_SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_FORWARD, _NONE = int(mujoco.mjtStage.mjSTAGE_ACC), int(mujoco.mjtStage.mjSTAGE_NONE)  # mj_forward after the substeps


class WorldState(NamedTuple):
    """What the batched terms read of N worlds after a control step: the hull, the actuator states (N, controls) in
    the vehicle's control order, the sensor readings (N, nsensordata), the ocean currents' velocities (N, 3) and the
    simulation times (N,) (s)."""

    hull: Hull
    act: np.ndarray
    sensordata: np.ndarray
    current: np.ndarray
    time: np.ndarray


class Step(NamedTuple):
    """A shard's control step: reward terms, their sum, the task's ends, signals, observations and divergence."""

    terms: dict
    reward: np.ndarray
    ended: np.ndarray
    signals: dict
    obs: np.ndarray
    diverged: np.ndarray


class Shard:
    """Worlds ``lo`` to ``hi`` of a batched env whose episodes the host (a dm_control env) draws; ``make_terms``: the
    task's batched terms class (the registry's ``batch`` column)."""

    def __init__(self, host, make_terms, lo: int, hi: int):
        self.lo, self.hi, n = lo, hi, hi - lo
        physics = host.physics
        model = physics.model.ptr
        self.terms = make_terms(host, n)
        self.batch = b = mj_batch.Batch(model, n, 1, persistent=True)
        # Fields an episode draws, per world: in the batch's own per-simulation copies where MuJoCo can expand them,
        # else (a heightfield) in a model per world.
        self.model_fields = tuple(getattr(self.terms, "MODEL_FIELDS", ()))
        per_world = any(f not in mj_batch.MODEL_FIELDS for f in self.model_fields)
        self.models = [copy.copy(model) for _ in range(n)] if per_world else None
        if self.models is not None:
            b.set_models(self.models)
        self._expanded = {} if per_world else {f: b.expand(f) for f in self.model_fields}
        self._flags = None if self.models is not None else b.expand("opt.disableflags")
        self._flags_on = int(model.opt.disableflags)
        # Terms that read no sensor: the sensors stay off, and the substeps and the final forward are one C call.
        self.reads_sensors = bool(getattr(self.terms, "READS_SENSORS", True)) and model.nsensor > 0
        if not self.reads_sensors:
            self._flags_on |= _SENSORS_OFF
            self._sensors(True)
        # The stages the final forward computes: mj_forward's, or fewer where the terms read no sensor of the rest.
        self._sensor_stage = int(getattr(self.terms, "SENSOR_STAGE", _FORWARD))
        self.currents = _Currents(b, physics.hydro, n)
        self.qpos, self.qvel, self.ctrl, self.act = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl"), b.bind("act")
        self.xpos, self.xmat, self.sensordata = b.bind("xpos"), b.bind("xmat"), b.bind("sensordata")
        self.time = b.bind("time")
        self._act_adr, self._body, dof = physics.hydro.act_adr, physics.hydro.body_id, physics.hydro.dof
        self._vel, self._omega = slice(dof, dof + 3), slice(dof + 3, dof + 6)
        self._actuated = [model.actuator(a).id for a in host.task.ACTUATED]
        fixed = host.task.fixed_controls(physics)
        self._fixed = ([model.actuator(a).id for a in fixed], np.array(list(fixed.values()), dtype=float))
        self.n_sub = int(host._n_sub_steps)
        self._diverged_terms = host.task.diverged_terms()
        self._row = np.zeros(mujoco.mj_stateSize(model, STATE))

    # -- episodes ---------------------------------------------------------------------------------------------
    def take(self, j: int, host) -> None:
        """Local world ``j`` takes the episode the host's task has just drawn (its state, fields and terms)."""
        model = host.physics.model.ptr
        mujoco.mj_getState(model, host.physics.data.ptr, self._row, STATE)
        self.batch.state[j] = self._row
        for name in self.model_fields:
            target = self._expanded[name][j] if self.models is None else getattr(self.models[j], name)
            target[...] = getattr(model, name)
        self.terms.episode(j, host)
        self.currents.start(j, host.physics.hydro)

    def started(self, local) -> None:
        """After :meth:`take` of the worlds ``local``: their derived fields, as the host's reset left its data."""
        if self.models is not None:
            self.batch.set_models(self.models)  # the batch reads the edited fields anew
        self.batch.forward(np.asarray(local, dtype=np.int32))

    # -- a control step ---------------------------------------------------------------------------------------
    def advance(self, stepped: np.ndarray, physical: np.ndarray, previous: np.ndarray) -> Step:
        """The control step of the ``stepped`` worlds (bool, local): controls from the physical actions, the
        physics, then every world's terms (those of the worlds not stepped are discarded by the env)."""
        ids = None if stepped.all() else np.flatnonzero(stepped).astype(np.int32)  # None: every world
        rows = slice(None) if ids is None else ids[:, None]
        self.ctrl[rows, self._actuated] = self.terms.map_action(physical)[slice(None) if ids is None else ids]
        self.ctrl[rows, self._fixed[0]] = self._fixed[1]
        diverged = self.physics(ids)
        terms, signals, obs = self.terms.step(self.state(), physical, previous, diverged)
        if diverged.any():
            terms = {k: np.where(diverged, self._diverged_terms[k], v) for k, v in terms.items()}
        n = len(diverged)  # a term constant over the worlds (a weight of 0 times a number) is one value a world
        terms = {k: np.broadcast_to(np.asarray(v, dtype=float), (n,)) for k, v in terms.items()}
        reward = sum(terms.values())
        return Step(terms, reward, self.terms.ended(reward), signals, obs, diverged)

    def physics(self, ids) -> np.ndarray:
        """The substeps of the worlds ``ids`` (None: all) with the sensors off, then ``mj_forward`` with them on;
        which worlds diverged (a MuJoCo warning rose, an error, or a non-finite state)."""
        warned = self.batch.warning[:, :, 1].copy()
        failed = np.zeros(self.hi - self.lo, dtype=bool)
        self.currents.refill(ids, self.n_sub + 1)  # the final mj_forward may advance the current once more
        if self.reads_sensors:
            self._sensors(False)
        try:
            self.batch.step(ids, self.n_sub, stage=_FORWARD if not self.reads_sensors else _NONE)
        except mj_batch.SimulationError as e:
            failed[e.ids] = True
        finally:
            if self.reads_sensors:
                self._sensors(True)
        if self.reads_sensors:
            try:
                self.batch.forward(ids, self._sensor_stage)
            except mj_batch.SimulationError as e:
                failed[e.ids] = True
        self.currents.pull(ids)
        diverged = failed | (self.batch.warning[:, :, 1] > warned).any(-1)
        return diverged | ~(np.isfinite(self.qpos).all(-1) & np.isfinite(self.qvel).all(-1))

    def _sensors(self, on: bool) -> None:
        flags = self._flags_on if on else self._flags_on | _SENSORS_OFF
        if self.models is None:
            self._flags[:] = flags
            return
        for m in self.models:
            m.opt.disableflags = flags
        self.batch.set_models(self.models)

    def state(self) -> WorldState:
        """Every world's state after a control step, as the batched terms read it."""
        b = self._body
        hull = Hull(self.xpos[:, b], self.xmat[:, b].reshape(-1, 3, 3), self.qvel[:, self._vel],
                    self.qvel[:, self._omega])
        return WorldState(hull, self.act[:, self._act_adr], self.sensordata, self.currents.velocity(), self.time)


class _Currents:
    """Every world's ocean current in the plugin state of its batch row (:class:`~auv_mujoco.hydro.plugin.handle.
    CurrentFeeds`, as a single env's handle feeds its one): the velocities the terms read, and the Gauss-Markov draws
    of the stochastic ones, each from its world's generator."""

    def __init__(self, batch, handle, n: int):
        adr = int(handle.model.plugin_stateadr[handle.instance])
        self.state = batch.bind("plugin_state")[:, adr:adr + abi.NSTATE]
        self.feeds = CurrentFeeds(self.state, [OceanCurrent()] * n)
        self.stochastic = np.zeros(n, dtype=bool)

    def start(self, j: int, handle) -> None:
        """World ``j`` takes the current its host episode drew (its row already holds the current's state)."""
        self.feeds.set(j, handle.current)
        k = handle.feed.count[0]
        self.feeds.pending[j, :k], self.feeds.count[j] = handle.feed.pending[0, :k], k
        self.stochastic[j] = handle.current.stochastic

    def _rows(self, ids):
        live = self.stochastic if ids is None else self.stochastic[ids]
        return np.flatnonzero(live) if ids is None else np.asarray(ids)[live]

    def refill(self, ids, n: int) -> None:
        rows = self._rows(ids)
        if len(rows):
            self.feeds.refill(rows, n)

    def pull(self, ids) -> None:
        rows = self._rows(ids)
        if len(rows):
            self.feeds.pull(rows, update=False)  # the terms read the velocity from the rows

    def velocity(self) -> np.ndarray:
        """(N, 3) world velocities of the currents (m/s): mean plus Gauss-Markov part."""
        return self.state[:, abi.S_MEAN:abi.S_MEAN + 3] + self.state[:, abi.S_GM:abi.S_GM + 3]
