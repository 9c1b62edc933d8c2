"""stable-baselines3's ``VecEnv`` API over :class:`~auv_mujoco.tasks.vector_env.AUVVectorEnv`: N environments in one
process, their physics on a thread pool, with ``DummyVecEnv``'s semantics.

``step_wait`` resets an environment in the step that ends its episode (SB3's autoreset: the last observation goes to
``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` marks a time limit); rewards are float32; ``seed``
and ``set_options`` apply at the next ``reset()``. ``wrappers`` (e.g. SB3's ``Monitor``) wrap each environment above
the batch: a wrapper sees the transition the batch computed for it, so ``Monitor`` writes the same episode rows and
``info["episode"]`` as it does in a ``DummyVecEnv``. Wrappers must pass actions and observations through unchanged.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from copy import deepcopy

import gymnasium
import numpy as np
from stable_baselines3.common import env_util
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from auv_mujoco.tasks.vector_env import AUVVectorEnv

__all__ = ["BatchedVecEnv"]


class _BatchSlot(gymnasium.Wrapper):
    """The bottom of one environment's wrapper chain: ``step`` returns the transition the batch computed for it."""

    def __init__(self, env):
        super().__init__(env)
        self.transition = None

    def step(self, action):
        transition, self.transition = self.transition, None
        if transition is None:
            raise RuntimeError("an environment of a BatchedVecEnv is stepped by its vector env only (step_async / "
                               "step_wait)")
        return transition


class BatchedVecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``venv``'s environments, each wrapped by its entry of ``wrappers`` (callables env -> env,
    or ``None``). ``envs``: the wrapped environments (``get_attr``, ``env_method`` and ``env_is_wrapped`` reach
    through them as in ``DummyVecEnv``). ``close()`` closes the wrappers and ``venv``."""

    def __init__(self, venv: AUVVectorEnv, wrappers: Sequence[Callable[[gymnasium.Env], gymnasium.Env] | None]
                 | None = None):
        if not isinstance(venv, AUVVectorEnv):
            raise TypeError(f"BatchedVecEnv wraps an AUVVectorEnv (gymnasium.make_vec of an auv_mujoco id), got "
                            f"{type(venv).__name__}")
        wrappers = list(wrappers) if wrappers is not None else [None] * venv.num_envs
        if len(wrappers) != venv.num_envs:
            raise ValueError(f"wrappers: one per environment ({venv.num_envs}), got {len(wrappers)}")
        self.venv = venv
        self._slots = [_BatchSlot(env) for env in venv.envs]
        self.envs = [w(slot) if w is not None else slot for w, slot in zip(wrappers, self._slots)]
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.metadata = self.envs[0].metadata
        shape = venv.single_observation_space.shape
        self.buf_obs = np.zeros((self.num_envs, *shape), dtype=venv.single_observation_space.dtype)
        self.buf_rews = np.zeros(self.num_envs, dtype=np.float32)
        self.buf_dones = np.zeros(self.num_envs, dtype=bool)
        self.buf_infos: list[dict] = [{} for _ in range(self.num_envs)]
        self._actions = None
        self.closed = False

    def reset(self):
        for i, env in enumerate(self.envs):
            options = {"options": self._options[i]} if self._options[i] else {}
            self.buf_obs[i], self.reset_infos[i] = env.reset(seed=self._seeds[i], **options)
        self._reset_seeds()  # seeds and options are used once
        self._reset_options()
        return self.buf_obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("BatchedVecEnv.step_wait() without step_async(actions)")
        actions, self._actions = np.asarray(self._actions), None
        expected = (self.num_envs, *self.action_space.shape)
        if actions.shape != expected:
            raise ValueError(f"actions have shape {actions.shape}, expected {expected} (num_envs, action size)")
        transitions = self.venv.batch.step(range(self.num_envs), actions)
        for i, (env, slot, transition) in enumerate(zip(self.envs, self._slots, transitions)):
            slot.transition = transition
            obs, self.buf_rews[i], terminated, truncated, self.buf_infos[i] = env.step(actions[i])
            self.buf_dones[i] = terminated or truncated
            self.buf_infos[i]["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[i]:
                self.buf_infos[i]["terminal_observation"] = obs
                obs, self.reset_infos[i] = env.reset()
            self.buf_obs[i] = obs
        return self.buf_obs.copy(), self.buf_rews.copy(), self.buf_dones.copy(), deepcopy(self.buf_infos)

    def close(self) -> None:
        if self.closed:
            return
        for env in self.envs:
            env.close()
        self.venv.close()
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            warnings.warn(f"The render mode is {self.render_mode}, but this method assumes it is `rgb_array` to "
                          "obtain images.", stacklevel=2)
            return [None] * self.num_envs
        return [env.render() for env in self.envs]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list:
        return [env.get_wrapper_attr(attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value, indices: VecEnvIndices = None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list:
        return [env.get_wrapper_attr(method_name)(*method_args, **method_kwargs) for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [env_util.is_wrapped(env, wrapper_class) for env in self._targets(indices)]

    def _targets(self, indices: VecEnvIndices) -> list[gymnasium.Env]:
        return [self.envs[i] for i in self._get_indices(indices)]
