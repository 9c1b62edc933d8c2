"""Vehicles in MuJoCo Warp worlds with the Fossen plant in the step: ``WarpHydrodynamics(model, nworld)``.

    hydro = WarpHydrodynamics(model, nworld=4096, data=start, seed=0)      # Warp's default device
    hydro.set_current(mean=(0.2, 0, 0), sigma=(0.05, 0.05, 0), mu=0.05)    # per world: arrays (nworld, 3)
    hydro.control_step(50)                                                 # 50 physics steps + a forward
    qpos = wp.to_torch(hydro.d.qpos)                                       # (nworld, nq), no copy

The model is any plain model carrying the vehicles' ``<custom>`` hydrodynamic parameters (a model compiled with the
``auv_mujoco.fossen`` plugin is refused: MuJoCo Warp cannot load it). MuJoCo Warp gets a copy with what the plant
replaces switched off, as the CPU callback does (MuJoCo's fluid model and wind, the hull subtrees' buoyancy
``gravcomp``, the site thrusters' gains). Kernels: :mod:`auv_mujoco.hydro.mjwarp.passive`. The current of each
(world, vehicle) draws from ``noise="device"`` (Warp's per-thread generator, keyed by the world's seed and a counter:
reproducible and independent of the number of worlds) or ``noise="host"`` (triples uploaded before each control
step, e.g. from each world's :class:`OceanCurrent` generator, for sequence-exact comparison with the CPU). The
handle follows :class:`auv_mujoco.hydro.HydrodynamicsHandle` (``step`` = :meth:`control_step`).
"""

from __future__ import annotations

import copy

import mujoco
import mujoco_warp as mjw
import numpy as np
import warp as wp

from auv_mujoco.hydro.handles import block_addresses
from auv_mujoco.hydro.mjwarp import current, passive
from auv_mujoco.hydro.mjwarp.current import NOISE_BLOCK, NOISE_DEVICE, NOISE_HOST
from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.packed import MAX_ACT
from auv_mujoco.hydro.model.params import ParameterError, build_plant, hull, subtree, vehicle_prefixes

_SENSOR = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_SPRING_DAMPER = int(mujoco.mjtDisableBit.mjDSBL_SPRING) | int(mujoco.mjtDisableBit.mjDSBL_DAMPER)


def plain_copy(model: mujoco.MjModel) -> tuple[mujoco.MjModel, list]:
    """A copy of ``model`` with what the plant replaces switched off, and its vehicles
    ``(prefix, hull, plant, actuator_ids)``."""
    if model.nplugin:
        raise ParameterError(f"the model has {model.nplugin} engine plugin instance(s) (auv_mujoco.fossen?), which "
                             "MuJoCo Warp cannot load: compile the scene without hydro.add_plugin (spec.compile(), "
                             "not hydro.compile_spec); the Warp plant replaces the plugin")
    mjm = copy.copy(model)
    vehicles = []
    for prefix in vehicle_prefixes(mjm):
        h = hull(mjm, prefix)
        if mjm.body_simple[h.free_id]:
            raise ParameterError(f"body '{mjm.body(h.free_id).name}' of the hull needs simple=\"false\" (added mass "
                                 "enters its mass matrix)")
        plant, actuator_ids = build_plant(mjm, h.body_id, prefix)
        vehicles.append((prefix, h, plant, actuator_ids))
        mjm.body_gravcomp[subtree(mjm, h.body_id)] = 0.0
        for a in actuator_ids:
            if mjm.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE:
                mjm.actuator_gainprm[a] = 0.0
    if not vehicles:
        raise ParameterError("the model has no vehicle with hydrodynamic parameters (<custom> hydro_body)")
    mjm.opt.density = mjm.opt.viscosity = 0.0  # has_fluid is fixed when MuJoCo Warp takes the model
    mjm.opt.wind[:] = 0.0
    return mjm, vehicles


class WarpHydrodynamics:
    """``nworld`` MuJoCo Warp worlds of ``model`` from ``data`` (default ``qpos0``), the plant of every vehicle
    installed as MuJoCo Warp's passive callback; see the module docstring.

    noise: ``"device"`` (seeded per world from ``seed``) or ``"host"`` (:meth:`supply_noise` before each control
    step). ``nconmax``, ``njmax``: MuJoCo Warp's contact and constraint capacities (its defaults when None).
    ``batch_sizes``: model fields given one row per world (``{"geom_pos": nworld}``: per-world obstacles), as
    ``mjw.put_model`` takes them.
    """

    #: the engine computing the forces: MuJoCo Warp kernels in its passive callback
    ENGINE = "mjwarp"

    def __init__(self, model: mujoco.MjModel, nworld: int = 1, data: mujoco.MjData | None = None, *,
                 noise: str = "device", seed: int = 0, device=None, nconmax: int | None = None,
                 njmax: int | None = None, batch_sizes: dict | None = None):
        if noise not in ("device", "host"):
            raise ValueError(f"noise must be 'device' or 'host', got {noise!r}")
        if int(nworld) < 1:
            raise ValueError(f"nworld must be >= 1, got {nworld}")
        if model.opt.disableflags & _SPRING_DAMPER == _SPRING_DAMPER:
            raise ValueError("MuJoCo Warp skips the passive callback with both spring and damper disabled: the "
                             "plant would apply no force")
        self.mjm, vehicles = plain_copy(model)
        self.nworld, self.nvehicle = int(nworld), len(vehicles)
        self.noise_mode = NOISE_HOST if noise == "host" else NOISE_DEVICE
        self.prefixes = [v[0] for v in vehicles]
        self.plants = [v[2] for v in vehicles]
        self.body_ids = [v[1].body_id for v in vehicles]
        self.dofs = [v[1].dof for v in vehicles]
        self.act_adr = [[int(self.mjm.actuator_actadr[a]) for a in v[3]] for v in vehicles]
        vectors = [packed.pack(v[2]) for v in vehicles]
        if any(len(a) > MAX_ACT for a in self.act_adr):
            raise ParameterError(f"a plant reads at most {MAX_ACT} controls")
        with wp.ScopedDevice(device):
            self.device = wp.get_device()
            self.m = mjw.put_model(self.mjm, batch_sizes=batch_sizes)
            start = data if data is not None else mujoco.MjData(self.mjm)
            self.d = mjw.put_data(self.mjm, start, nworld=self.nworld, nconmax=nconmax, njmax=njmax)
            width = max(len(p) for p in vectors)
            table = np.zeros((self.nvehicle, width))
            for i, p in enumerate(vectors):
                table[i, :len(p)] = p
            act = np.zeros((self.nvehicle, MAX_ACT), np.int32)
            for i, a in enumerate(self.act_adr):
                act[i, :len(a)] = a
            madr = np.stack([block_addresses(self.mjm, dof) for dof in self.dofs]).astype(np.int32)
            shape = (self.nworld, self.nvehicle)
            self.params = wp.array(table, dtype=wp.float64)
            self._body = wp.array(np.array(self.body_ids, np.int32), dtype=int)
            self._dof = wp.array(np.array(self.dofs, np.int32), dtype=int)
            self._act = wp.array(act, dtype=int)
            self._madr = wp.array(madr, dtype=int)
            self.mean, self.sigma, self.gm = (wp.zeros(shape, dtype=wp.vec3d) for _ in range(3))
            self.mu = wp.zeros(shape, dtype=wp.float64)
            self.noise = wp.zeros((*shape, NOISE_BLOCK), dtype=wp.vec3d)
            self.read = wp.full(shape, NOISE_BLOCK, dtype=int)  # host mode: nothing supplied yet
            self.counter, self.starved = wp.zeros(shape, dtype=int), wp.zeros(shape, dtype=int)
            seeds = np.random.SeedSequence(seed).generate_state(self.nworld * self.nvehicle, np.uint32)
            self.seed = wp.array(seeds.view(np.int32).reshape(shape), dtype=int)
            self.diverged = wp.zeros(self.nworld, dtype=int)
        self._rk4 = int(self.mjm.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4)
        self.m.callback.passive = self._passive
        self.attached = True

    # -- the handle protocol (hydro.HydrodynamicsHandle) ----------------------------------------------------
    @property
    def plant(self):
        """The plant of the worlds' vehicle (:attr:`plants`: one per vehicle)."""
        if self.nvehicle != 1:
            raise ValueError(f"these worlds hold {self.nvehicle} vehicles: their plants are .plants")
        return self.plants[0]

    def step(self, nstep: int = 1) -> None:
        """:meth:`control_step` of ``nstep`` physics steps, after a check that the plant is still attached."""
        if not self.attached:
            raise RuntimeError("hydrodynamics are detached from these worlds; make a new WarpHydrodynamics")
        self.control_step(nstep)

    def detach(self) -> None:
        """The plant out of MuJoCo Warp's passive callback: the worlds step as plain MuJoCo Warp (with what the plant
        replaces still switched off in :attr:`mjm`)."""
        if self.attached:
            self.m.callback.passive = None
            self.attached = False

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.detach()

    # -- the step -------------------------------------------------------------------------------------------
    def _passive(self, m, d):
        wp.launch(passive.plant, dim=(d.nworld, self.nvehicle),
                  inputs=[self._rk4, m.opt.timestep, self.params, self._body, self._dof, self._act, self._madr,
                          self.mean, self.gm, self.mu, d.qvel, d.act, d.xmat],
                  outputs=[d.qfrc_passive, d.M, self.diverged], device=self.device)

    def advance_current(self) -> None:
        """Every current by one physics step."""
        wp.launch(current.advance, dim=(self.nworld, self.nvehicle),
                  inputs=[self.noise_mode, self.m.opt.timestep, self.sigma, self.mu, self.gm, self.noise, self.read,
                          self.seed, self.counter, self.starved], device=self.device)

    def control_step(self, nstep: int) -> None:
        """``nstep`` physics steps with sensors off, then ``mjw.forward`` with sensors on, the current advanced
        before every evaluation at a new time (as the CPU tasks' :meth:`AUVPhysics.step_calls`), and the divergence
        check. Launches only: capturable in a graph, no host synchronisation."""
        if isinstance(nstep, bool) or not isinstance(nstep, int) or nstep < 1:
            raise ValueError(f"nstep must be a positive integer, got {nstep!r}")
        flags = self.m.opt.disableflags
        self.m.opt.disableflags = flags | _SENSOR  # a host int, read when the launches are made (or captured)
        try:
            for i in range(nstep):
                if i:
                    self.advance_current()
                mjw.step(self.m, self.d)
        finally:
            self.m.opt.disableflags = flags
        self.advance_current()
        mjw.forward(self.m, self.d)
        self.check_finite()

    def check_finite(self) -> None:
        wp.launch(passive.check_finite, dim=self.nworld, inputs=[self.d.qpos, self.d.qvel, self.d.qacc],
                  outputs=[self.diverged], device=self.device)

    # -- the current ------------------------------------------------------------------------------------------
    def set_current(self, mean=(0.0, 0.0, 0.0), sigma=0.0, mu=0.0, gm=None, vehicle: int | None = None) -> None:
        """Current parameters (world frame, m/s; mu 1/s), each broadcast to ``(nworld, 3)`` (``mu``: ``(nworld,)``), for
        every vehicle or one. ``gm``: the Gauss-Markov state; default a stationary draw from the device's stream."""
        mean = np.broadcast_to(np.asarray(mean, float), (self.nworld, 3))
        sigma = np.broadcast_to(np.asarray(sigma, float), (self.nworld, 3))
        mu = np.broadcast_to(np.asarray(mu, float), (self.nworld,))
        if not (np.isfinite(mean).all() and np.isfinite(sigma).all() and np.isfinite(mu).all()):
            raise ValueError("current mean, sigma and mu must be finite")
        if (sigma < 0).any() or (mu < 0).any():
            raise ValueError("current sigma and mu must be >= 0")
        if ((sigma > 0).any(axis=1) & (mu <= 0)).any():
            raise ValueError("a Gauss-Markov current (sigma > 0) needs mu > 0")
        if gm is not None and not np.isfinite(np.asarray(gm, float)).all():
            raise ValueError("the current's Gauss-Markov state gm must be finite")
        if vehicle is not None and not 0 <= vehicle < self.nvehicle:
            raise ValueError(f"vehicle must be in [0, {self.nvehicle}), got {vehicle}")
        vehicles = range(self.nvehicle) if vehicle is None else [vehicle]
        for name, value in (("mean", mean), ("sigma", sigma), ("mu", mu)):
            host = getattr(self, name).numpy()
            for v in vehicles:
                host[:, v] = value
            getattr(self, name).assign(host)
        if gm is None:
            self.redraw_current(np.ones(self.nworld, bool), vehicle)
        else:
            host = self.gm.numpy()
            for v in vehicles:
                host[:, v] = np.broadcast_to(np.asarray(gm, float), (self.nworld, 3))
            self.gm.assign(host)

    def redraw_current(self, reset, vehicle: int | None = None) -> None:
        """A stationary Gauss-Markov state, from the device's stream, for the worlds where ``reset`` (a bool
        ``wp.array`` or array of shape (nworld,)) is set, of every vehicle or one."""
        if not isinstance(reset, wp.array):
            reset = wp.array(np.asarray(reset, bool), dtype=bool, device=self.device)
        wp.launch(current.redraw, dim=(self.nworld, self.nvehicle),
                  inputs=[-1 if vehicle is None else int(vehicle), reset, self.sigma, self.gm, self.seed,
                          self.counter], device=self.device)

    def supply_noise(self, xi) -> None:
        """Host mode: the standard-normal triples of the next physics steps, shape ``(nworld, nvehicle, n, 3)``
        (n <= :data:`NOISE_BLOCK`); the current takes one per physics step, and a starved one takes 0."""
        xi = np.asarray(xi, float)
        if xi.ndim != 4 or xi.shape[:2] != (self.nworld, self.nvehicle) or xi.shape[3] != 3 \
                or xi.shape[2] > NOISE_BLOCK:
            raise ValueError(f"noise must have shape ({self.nworld}, {self.nvehicle}, n <= {NOISE_BLOCK}, 3), got "
                             f"{xi.shape}")
        if not np.isfinite(xi).all():
            raise ValueError("noise must be finite")
        n = xi.shape[2]
        block = np.zeros((self.nworld, self.nvehicle, NOISE_BLOCK, 3))
        block[:, :, NOISE_BLOCK - n:] = xi  # read from NOISE_BLOCK - n on; past the end the current is starved
        self.noise.assign(block)
        self.read.assign(np.full((self.nworld, self.nvehicle), NOISE_BLOCK - n, np.int32))

    def current_velocity(self) -> np.ndarray:
        """(nworld, nvehicle, 3) current velocities now (world frame, m/s): a host copy."""
        return self.mean.numpy() + self.gm.numpy()
