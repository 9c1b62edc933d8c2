"""N Gymnasium environments stepped as one batch, the physics of all of them on a pool of threads.

A control step of one :class:`~auv_mujoco.tasks.gym_env.AUVEnv` is dm_control's ``control.Environment.step`` between
the adapter's action check and its transition. :class:`EnvBatch` splits that step around ``physics.step``:

1. per environment, in Python: the action check and mapping (:meth:`AUVEnv.physical_action`, every environment's
   before any changes) and the task's ``before_step``;
2. the physics of all environments (:meth:`AUVPhysics.step <auv_mujoco.tasks.base.AUVPhysics.step>`: the substeps
   and the final ``mj_forward`` with the sensors) in lockstep through :meth:`AUVPhysics.step_calls`: the Python
   between MuJoCo calls runs on the calling thread, environment by environment, and each round of MuJoCo calls (one
   per environment) on ``nthread`` threads. The compiled hydrodynamics run inside MuJoCo, which releases the GIL in
   ``mj_step`` and ``mj_forward``, so the C work of different worlds runs in parallel (a whole ``physics.step`` per
   thread would not: the threads would queue for the GIL around every call);
3. per environment, in Python: the task's ``after_step``, reward, observation and termination, the step count and
   the time limit (:func:`after_physics`, dm_control's code after ``physics.step``), then :meth:`AUVEnv.transition`.

Each world is computed by the same code as a single environment's, so the transitions are bit-identical to stepping
the environments one after another (``tests/test_vector.py``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import dm_env
from dm_control.rl import control

from auv_mujoco.tasks.base import AUVPhysics
from auv_mujoco.tasks.gym_env import AUVEnv

__all__ = ["EnvBatch", "thread_count", "before_physics", "after_physics"]


def thread_count(nthread, num_envs: int) -> int:
    """Threads for ``num_envs`` environments: ``nthread`` (``None``: the CPU count), at most one per environment."""
    if nthread is None:
        nthread = os.cpu_count() or 1
    if isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1:
        raise ValueError(f"nthread must be a positive integer or None (the CPU count), got {nthread!r}")
    return max(1, min(nthread, num_envs))


def before_physics(env: control.Environment, action) -> None:
    """dm_control's ``Environment.step`` up to ``physics.step``: the task's ``before_step``."""
    if env._reset_next_step:
        raise RuntimeError("the dm_control environment's episode is over: reset it before stepping")
    env._task.before_step(action, env._physics)


def after_physics(env: control.Environment) -> dm_env.TimeStep:
    """dm_control's ``Environment.step`` after ``physics.step``: sensing, reward, observation, termination."""
    task, physics = env._task, env._physics
    task.after_step(physics)
    reward = task.get_reward(physics)
    observation = task.get_observation(physics)
    if env._flat_observation:
        observation = control.flatten_observation(observation)
    env._step_count += 1
    discount = 1.0 if env._step_count >= env._step_limit else task.get_termination(physics)
    if discount is None:
        return dm_env.TimeStep(dm_env.StepType.MID, reward, 1.0, observation)
    env._reset_next_step = True
    return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, observation)


class EnvBatch:
    """``envs`` (:class:`AUVEnv` objects, each with its own physics and task) stepped together.

    nthread: threads for the physics (``None``: ``os.cpu_count()``; capped at the number of environments; 1: no
    pool). The calling thread runs one share of each round of MuJoCo calls itself, ``nthread - 1`` pool threads the
    others.
    """

    def __init__(self, envs: Sequence[AUVEnv], nthread: int | None = None):
        self.envs = list(envs)
        if not self.envs:
            raise ValueError("EnvBatch needs at least one environment")
        for i, env in enumerate(self.envs):
            if not isinstance(env, AUVEnv):
                raise TypeError(f"environment {i} is a {type(env).__name__}, not an AUVEnv (pass env.unwrapped)")
            if type(env.env).step is not control.Environment.step:
                raise TypeError(f"environment {i}'s dm_control environment overrides step(); it cannot be split")
        self.nthread = thread_count(nthread, len(self.envs))
        self._pool = None if self.nthread == 1 else ThreadPoolExecutor(self.nthread - 1, "auv-physics")

    def step(self, indices: Sequence[int], actions) -> list[tuple]:
        """``(obs, reward, terminated, truncated, info)`` of ``envs[i]`` for each ``i`` in ``indices`` under the
        matching row of ``actions``. Every action is checked before any environment changes (ResetNeeded,
        ValueError as :meth:`AUVEnv.step` raises them)."""
        envs = [self.envs[i] for i in indices]
        physical = []
        for i, env, a in zip(indices, envs, actions):
            try:
                physical.append(env.physical_action(a))
            except ValueError as e:
                raise ValueError(f"environment {i}: {e}") from None
        for env, a in zip(envs, physical):
            before_physics(env.env, a)
        self._step_physics([env.env for env in envs])
        return [env.transition(after_physics(env.env)) for env in envs]

    def _step_physics(self, envs: list[control.Environment]) -> None:
        """Every environment's ``physics.step`` in lockstep: the Python of each step (the handle's checks and
        current, sensor switching, divergence) on this thread, one environment after another; each round of MuJoCo
        calls (one per environment: the substeps, then the final ``mj_forward``) spread over the threads."""
        steps = [_step_calls(env) for env in envs]
        try:
            calls = [next(s, None) for s in steps]
            while live := [k for k, c in enumerate(calls) if c is not None]:
                errors = self._call([calls[k] for k in live])
                for k, error in zip(live, errors):  # an error goes back into its step, which re-raises it
                    calls[k] = next(steps[k], None) if error is None else steps[k].throw(error)
        except BaseException:
            for s in steps:  # the other steps' clean-up (sensors back on, handles updated)
                s.close()
            raise

    def _call(self, calls: list) -> list:
        """Run ``(function, *args)`` calls on this thread and the pool; the exception (or None) of each."""
        k = 1 if self._pool is None else min(self.nthread, len(calls))
        shares = [calls[j * len(calls) // k:(j + 1) * len(calls) // k] for j in range(k)]
        futures = [self._pool.submit(_call_all, share) for share in shares[1:]]
        try:
            errors = _call_all(shares[0])
        finally:
            rest = [f.result() for f in futures]  # every thread done, whatever happened here
        return errors + [e for share in rest for e in share]

    def close(self) -> None:
        """Stop the pool and close every environment (their physics are freed); closing twice is fine."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        for env in self.envs:
            env.close()


def _call_all(calls: list) -> list:
    errors = []
    for function, *args in calls:
        try:
            function(*args)
            errors.append(None)
        except Exception as e:  # noqa: BLE001 - handed back to its step, which raises it
            errors.append(e)
    return errors


def _step_calls(env: control.Environment):
    """The MuJoCo calls of the environment's physics step (:meth:`AUVPhysics.step_calls`; another physics: its whole
    ``step`` as one call)."""
    if isinstance(env._physics, AUVPhysics):
        return env._physics.step_calls(env._n_sub_steps)
    return _whole_step(env._physics, env._n_sub_steps)


def _whole_step(physics, nstep: int):
    yield physics.step, nstep
