"""N worlds of one task on the CPU with no per-world Python on the step: ``make_vector_env(64, domain, task)``.

The worlds are split into ``nthread`` shards (:mod:`~auv_mujoco.tasks.batch_shard`), each a ``mujoco.batch.Batch``
(persistent: one ``MjData`` a world, the compiled hydrodynamics plugin in it) stepped by one thread of a pool. A
control step writes each shard's controls into its state rows, runs the substeps with the sensors off and then
``mj_forward`` with them on (the GIL released, as :class:`~auv_mujoco.tasks.base.AUVPhysics` steps one world), and
computes the observation, the reward terms and the ends of the shard's worlds at once in numpy: the task's batched
terms (the registry's ``batch`` column), which the single task calls on one world. One shard's Python runs while the
other's C does, so that the step, not only its physics, scales with the threads.

World ``i``'s episodes are drawn by the single task itself, on a host environment, with the generator an
:class:`~auv_mujoco.tasks.gym_env.AUVEnv` seeded ``seed + i`` has: so the transitions are those of N single
environments, as ``SyncVectorEnv`` over ``gymnasium.make`` steps them (``tests/test_batch_env.py``). A drawing costs
Python, but only at a world's reset, not per step.

A world whose state turns non-finite, or whose warnings rise (MuJoCo's ``BADQACC`` and the like), ends its episode
with the task's diverged terms and its last observation, as the single env does; the other worlds never see it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from auv_mujoco.tasks import arguments, registry
from auv_mujoco.tasks.base import AUVPhysics
from auv_mujoco.tasks.batch_shard import Shard
from auv_mujoco.tasks.gym_env import AUVEnv

#: Fewest worlds a thread's shard takes by default: below that, on 2 cores, the pool's hand-offs cost more than the
#: second thread gains (``benchmarks/bench_batch.py --sweep``, two runs, obstacle course and seafloor: 8 worlds ran
#: 0.55-0.85x on 2 threads of 1, 16 worlds 0.75-1.02x, 32 worlds 0.78-1.32x, 64 worlds 1.00-1.50x).
WORLDS_PER_THREAD = 16


class BatchVectorEnv(VectorEnv):
    """``num_envs`` worlds of ``domain/task`` in ``nthread`` shards on as many threads (None: the CPU count, at most
    one a :data:`WORLDS_PER_THREAD` worlds); see the module docstring. ``task_kwargs``: as ``AUVEnv``'s."""

    def __init__(self, num_envs: int, domain: str, task: str, task_kwargs: dict | None = None,
                 nthread: int | None = None, autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP):
        self.num_envs = n = _positive(num_envs, "num_envs")
        self.nthread = (max(1, min(os.cpu_count() or 1, n // WORLDS_PER_THREAD)) if nthread is None
                        else min(n, _positive(nthread, "nthread")))
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        entry = registry.entry(domain, task)
        if entry.batch is None:
            raise ValueError(f"{domain}/{task} has no batched CPU env yet; use AUVVectorEnv (batched=False)")
        kwargs = arguments.check_task_kwargs(task_kwargs)
        self.host = AUVEnv(domain, task, kwargs)  # draws every world's episodes; its spaces are the worlds'
        self._pool = None
        try:
            self._build(entry, kwargs)
        except BaseException:  # a half-built env: its threads and its host go too
            if self._pool is not None:
                self._pool.shutdown(wait=False)
            self.host.close()
            raise

    def _build(self, entry, kwargs) -> None:
        n, host, env = self.num_envs, self.host, self.host.env
        if env._n_sub_steps > AUVPhysics.STEPS_PER_BLOCK:  # one block of the current's draws per control step
            raise ValueError(f"{env._n_sub_steps} physics steps per control step; the batched env takes at most "
                             f"{AUVPhysics.STEPS_PER_BLOCK}")
        make_terms = registry.constructor(entry.batch)
        bounds = [k * n // self.nthread for k in range(self.nthread + 1)]
        self.shards = [Shard(env, make_terms, lo, hi) for lo, hi in zip(bounds, bounds[1:])]
        self._pool = ThreadPoolExecutor(self.nthread - 1) if self.nthread > 1 else None
        self._step_limit = env._step_limit
        self.single_observation_space, self.single_action_space = host.observation_space, host.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = dict(host.metadata, autoreset_mode=self.autoreset_mode)
        self.render_mode = None
        self._lo, self._hi = host._lo, host._hi
        self._obs_lo, self._obs_hi = host.observation_space.low, host.observation_space.high
        random = kwargs.get("random")
        self._generators = [np.random.RandomState(random) for _ in range(n)]  # as each AUVEnv's task has
        self._obs = np.zeros((n,) + host.observation_space.shape, dtype=np.float32)
        self._previous = np.zeros((n,) + host.action_space.shape)
        self._first = np.ones(n, dtype=bool)
        self._steps = np.zeros(n, dtype=np.int64)
        self._ended = np.zeros(n, dtype=bool)
        self._started = False

    def world(self, i: int) -> tuple[Shard, int]:
        """The shard of world ``i`` and its index there."""
        for shard in self.shards:
            if shard.lo <= i < shard.hi:
                return shard, i - shard.lo
        raise IndexError(f"world {i} of {self.num_envs}")

    def _each(self, work) -> list:
        """``work(shard)`` for every shard, one per thread (the first on this one), in shard order."""
        if self._pool is None:
            return [work(s) for s in self.shards]
        futures = [self._pool.submit(work, s) for s in self.shards[1:]]
        try:
            first = work(self.shards[0])
        finally:
            rest = [f.result() for f in futures]  # every thread done, whatever happened here
        return [first, *rest]

    # -- episodes ---------------------------------------------------------------------------------------------
    def _start(self, worlds, infos: dict) -> dict:
        """New episodes in ``worlds``, each drawn by the host's task with the world's generator."""
        host = self.host.env
        started = {id(s): [] for s in self.shards}
        for i in worlds:
            host.task._random = self._generators[i]
            ts = host.reset()
            shard, j = self.world(i)
            shard.take(j, host)
            started[id(shard)].append(j)
            self._obs[i] = self.host._flat(ts.observation)
            infos = self._add_info(infos, dict(host.task.info(host.physics)), i)
        for shard in self.shards:
            if started[id(shard)]:
                shard.started(started[id(shard)])
        self._first[worlds], self._steps[worlds], self._ended[worlds] = True, 0, False
        return infos

    def reset(self, *, seed=None, options: dict | None = None):
        """Every world restarted (or those of ``options["reset_mask"]``, a bool array); ``seed``: None, an int (world
        i gets ``seed + i``) or one seed per world."""
        self._check_open("reset")
        seeds = arguments.vector_seeds(seed, self.num_envs)
        options = arguments.check_options(options, ("reset_mask",), "BatchVectorEnv.reset")
        mask = arguments.reset_mask(options, self.num_envs, self._started, "BatchVectorEnv.reset")
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self._generators[i] = np.random.RandomState(seeds[i])
        infos = self._start(np.flatnonzero(mask), {})
        self._started = True
        return self._obs.copy(), infos

    # -- stepping ---------------------------------------------------------------------------------------------
    def step(self, actions):
        """One control step of every world (NEXT_STEP: the worlds whose episode ended restart instead, reward 0).
        ``actions``: (num_envs, action size) in [-1, 1]."""
        self._check_open("step")
        if not self._started:
            raise ResetNeeded("BatchVectorEnv.step() called before reset(); call reset() to start the episodes")
        a = np.asarray(actions, dtype=float)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions have shape {a.shape}, expected {self.action_space.shape} (num_envs, action "
                             "size)")
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a).all(-1)).tolist()
            raise ValueError(f"actions of worlds {bad} have non-finite entries")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._ended.any():
            raise ResetNeeded(f"worlds {np.flatnonzero(self._ended).tolist()} ended: reset() before stepping, "
                              "autoreset_mode is DISABLED")
        restarting = self._ended.copy() if mode == AutoresetMode.NEXT_STEP else np.zeros(self.num_envs, bool)
        stepped = ~restarting
        physical = self._lo + (np.clip(a, -1.0, 1.0) + 1.0) * 0.5 * (self._hi - self._lo)
        previous = np.where(self._first[:, None], physical, self._previous)
        steps = self._each(lambda s: s.advance(stepped[s.lo:s.hi], physical[s.lo:s.hi], previous[s.lo:s.hi]))
        self._steps[stepped] += 1
        reward, terminated, truncated, infos = self._transitions(stepped, steps)
        self._previous[stepped], self._first[stepped] = physical[stepped], False
        if restarting.any():
            reward[restarting], terminated[restarting], truncated[restarting] = 0.0, False, False
            infos = self._start(np.flatnonzero(restarting), infos)
        ended = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and ended.any():
            worlds = np.flatnonzero(ended)
            for i in worlds:  # as SyncVectorEnv: the ended episode's last observation and info, then the reset's
                final = {k: v[i].item() for k, v in infos.items() if not k.startswith("_") and infos[f"_{k}"][i]}
                for k in final:
                    infos[f"_{k}"][i] = False
                infos = self._add_info(infos, {"final_obs": self._obs[i].copy(), "final_info": final}, i)
            infos = self._start(worlds, infos)
            self._ended[:] = False
        else:
            self._ended = ended
        return self._obs.copy(), reward, terminated, truncated, infos

    def _transitions(self, stepped, steps):
        """Rewards, ends and infos of the ``stepped`` worlds, as the single env's ``step`` gives them."""
        join = lambda parts: np.concatenate(parts) if len(parts) > 1 else parts[0]  # noqa: E731
        diverged, obs = join([s.diverged for s in steps]), join([s.obs for s in steps])
        reward, ended = np.where(stepped, join([s.reward for s in steps]), 0.0), join([s.ended for s in steps])
        bad_obs = ~np.isfinite(obs).all(-1)
        keep = stepped & ~diverged & ~bad_obs  # a diverged world keeps its last observation
        self._obs[keep] = np.clip(obs[keep].astype(np.float32), self._obs_lo, self._obs_hi)
        diverged = diverged | (stepped & bad_obs)
        truncated = stepped & (self._steps >= self._step_limit)
        terminated = stepped & ~truncated & (diverged | ended)
        infos = {f"reward/{k}": join([s.terms[k] for s in steps]) for k in steps[0].terms}
        infos.update((k, join([s.signals[k] for s in steps])) for k in steps[0].signals)
        infos["diverged"] = diverged & stepped
        out, every = {}, stepped.all()
        for k, v in infos.items():
            out[k], out[f"_{k}"] = (v.copy() if every else np.where(stepped, v, np.zeros_like(v))), stepped.copy()
        return reward, terminated, truncated, out

    def physics_only(self) -> None:
        """Every world's physics of one control step, with no terms: what a step without Python would cost (for
        benchmarks; the worlds' states advance, their episodes' bookkeeping does not)."""
        self._each(lambda s: s.physics(None))

    # -- the rest of the API ----------------------------------------------------------------------------------
    def _check_open(self, method: str) -> None:
        if self.closed:
            raise RuntimeError(f"BatchVectorEnv.{method}() called after close()")

    def close_extras(self, **kwargs) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        self.host.close()
        self.shards = []


def _positive(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
