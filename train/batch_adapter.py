"""stable-baselines3's ``VecEnv`` API over the CPU batched env (:class:`~auv_mujoco.tasks.batch_env.BatchVectorEnv`),
with ``DummyVecEnv``'s semantics and each world's SB3 ``Monitor`` file.

``step_wait`` resets a world in the step that ends its episode (the batched env's ``SAME_STEP`` autoreset): the
last observation goes to ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` marks a time limit,
rewards are float32; ``seed`` applies at the next ``reset()``. Each world's finished episodes are written as a
``Monitor`` of a ``DummyVecEnv`` environment writes them (``monitor_dir/worker<i>.monitor.csv``, the same header
and rows) and given in ``info["episode"]``, so a run trained on this env reads as one trained on N single envs.
"""

from __future__ import annotations

import time
from copy import deepcopy
from pathlib import Path

import numpy as np
from stable_baselines3.common.monitor import Monitor, ResultsWriter
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from auv_mujoco.tasks.batch_env import BatchVectorEnv

__all__ = ["BatchVecEnv"]


class BatchVecEnv(VecEnv):
    """SB3 ``VecEnv`` of a :class:`BatchVectorEnv` in ``SAME_STEP`` autoreset. ``monitor_dir``: each world's
    ``Monitor`` file there (None: none); ``monitor_elapsed_s`` > 0 appends to existing files, their times
    continuing from there (a resumed run)."""

    def __init__(self, venv: BatchVectorEnv, monitor_dir=None, monitor_elapsed_s: float = 0.0, env_id: str = ""):
        if not isinstance(venv, BatchVectorEnv) or venv.autoreset_mode.name != "SAME_STEP":
            raise TypeError(f"BatchVecEnv wraps a BatchVectorEnv in SAME_STEP autoreset, got {venv!r}")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.metadata = venv.metadata
        n = venv.num_envs
        t0 = time.time()
        self._writers = None if monitor_dir is None else [
            ResultsWriter(str(Path(monitor_dir) / f"worker{i}"), header={"t_start": t0, "env_id": env_id},
                          override_existing=monitor_elapsed_s == 0.0) for i in range(n)]
        self._t_start = t0 - monitor_elapsed_s
        self._returns, self._lengths = np.zeros(n), np.zeros(n, dtype=np.int64)
        self._actions = None
        self.closed = False

    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._returns[:], self._lengths[:] = 0.0, 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("BatchVecEnv.step_wait() without step_async(actions)")
        actions, self._actions = np.asarray(self._actions), None
        obs, reward, terminated, truncated, infos = self.venv.step(actions)
        done = terminated | truncated
        final = infos.get("final_info", {})
        step_infos = final if done.any() else infos
        keys = [k for k in step_infos if not k.startswith("_") and k not in ("final_obs", "final_info")]
        if done.any():  # the ended worlds' step infos are under final_info, the others' at the top
            columns = [np.where(done, final.get(k, infos.get(k)), infos.get(k, final.get(k))).tolist() for k in keys]
        else:
            columns = [infos[k].tolist() for k in keys]
        out = [dict(zip(keys, row)) for row in zip(*columns)]
        self._returns += reward
        self._lengths += 1
        for i in np.flatnonzero(done):  # the keys in the order Monitor and DummyVecEnv add them
            info = out[i]
            info["episode"] = episode = {"r": round(float(self._returns[i]), 6), "l": int(self._lengths[i]),
                                         "t": round(time.time() - self._t_start, 6)}
            if self._writers is not None:
                self._writers[i].write_row(episode)
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            info["terminal_observation"] = infos["final_obs"][i]
            self._returns[i], self._lengths[i] = 0.0, 0
        for i in np.flatnonzero(~done):
            out[i]["TimeLimit.truncated"] = False
        return obs, reward.astype(np.float32), done, deepcopy(out)

    def close(self) -> None:
        if self.closed:
            return
        for w in self._writers or ():
            w.close()
        self.venv.close()
        self.closed = True

    def get_images(self):
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list:
        """The attribute of the host environment (every world's task and spaces are its)."""
        return [getattr(self.venv.host, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"the worlds of a BatchVecEnv share one host environment: cannot set {attr_name!r} "
                             "per world")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list:
        method = getattr(self.venv.host, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        """True for SB3's ``Monitor``: every world's infos carry its ``episode`` as a monitored env's do."""
        return [wrapper_class is Monitor for _ in self._get_indices(indices)]
