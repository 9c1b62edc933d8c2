"""A task's scene as MuJoCo Warp takes it: compiled plain (no engine plugin), with the episode's obstacles, target
and terrain, next to the CPU environment that drew them."""

from __future__ import annotations

import contextlib

import mujoco

from auv_mujoco import hydro, tasks

#: model fields a task's ``initialize_episode`` writes (obstacle layout, target, terrain)
EPISODE_FIELDS = ("geom_pos", "geom_size", "geom_rbound", "geom_aabb", "site_pos", "site_size", "hfield_data")


@contextlib.contextmanager
def _plain_specs(out: list):
    """While open, every scene a task compiles is also compiled plain into ``out``."""
    compile_spec = hydro.compile_spec
    hydro.compile_spec = lambda spec: (out.append(spec.copy().compile()), compile_spec(spec))[1]
    try:
        yield
    finally:
        hydro.compile_spec = compile_spec


def load_with_plain_model(domain: str, task: str, task_kwargs=None, environment_kwargs=None):
    """``(env, plain)``: the CPU environment (reset) and its scene compiled plain, with this episode's fields and
    the environment's state (qpos, qvel, act, ctrl) in ``plain_data``."""
    plain: list = []
    with _plain_specs(plain):
        env = tasks.load(domain, task, task_kwargs, environment_kwargs)
    env.reset()
    return env, sync_episode(env, plain[-1])


def sync_episode(env, plain: mujoco.MjModel) -> mujoco.MjModel:
    """``plain`` with ``env``'s episode fields (after a reset they may have changed)."""
    live = env.physics.model.ptr
    for field in EPISODE_FIELDS:
        getattr(plain, field)[:] = getattr(live, field)
    return plain


def data_of(env, plain: mujoco.MjModel) -> mujoco.MjData:
    """An ``MjData`` of ``plain`` holding ``env``'s state."""
    d = mujoco.MjData(plain)
    for field in ("qpos", "qvel", "act", "ctrl"):
        getattr(d, field)[:] = getattr(env.physics.data, field)
    d.time = env.physics.data.time
    return d


def free(env) -> None:
    """Free a ``tasks.load`` environment's physics (its hydrodynamics detached): dm_env's ``close`` does nothing."""
    env.physics.free()
