"""Shared pieces of every AUV task: a dm_control ``Physics`` with the hydrodynamics attached and named
accessors, and a ``Task`` base that handles control steps, divergence and reward-term bookkeeping.

Conventions: world z up (sea surface z = 0), body FLU; angles in rad; ``pitch`` is bow-up positive and
``yaw`` counter-clockwise from world +x (East-North-Up), ``roll`` starboard-down positive.
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from auv_mujoco import hydro
from auv_mujoco.hydro.model.fossen import euler
from auv_mujoco.sensors.schedule import disable_sensors, enable_sensors
from auv_mujoco.tasks.hull import Hull
from auv_mujoco.vehicles import PHYSICS_RENDER_FLAGS, VIS_FLAGS_OFF


class AUVPhysics(dm_mujoco.Physics):
    """dm_control physics of one vehicle with :mod:`auv_mujoco.hydro` attached.

    Sensors (rangefinders are the expensive part) are computed once per control step, not per substep: the
    physics substeps run with ``mjDSBL_SENSOR`` and a single ``mj_forward`` at the end brings every derived
    quantity and sensor up to date. A MuJoCo warning or a non-finite state sets :attr:`diverged` instead of
    raising, so the task can end the episode with a flag.
    """

    legacy_step = False
    STEPS_PER_BLOCK = 100  # physics steps per block of the current's draws (the plugin holds 128)

    @classmethod
    def from_model(cls, model, current: hydro.OceanCurrent | None = None):
        physics = super().from_model(model)
        physics.hydro = hydro.attach(physics.model.ptr, physics.data.ptr, current)
        physics.diverged = False
        return physics

    # -- stepping ---------------------------------------------------------------------------------------
    def step(self, nstep: int = 1) -> None:
        run_step_calls(self.step_calls(nstep))

    def step_calls(self, nstep: int = 1):
        """:meth:`step` as a generator of its MuJoCo calls ``(function, *args)``: the caller runs each one (on any
        thread: MuJoCo releases the GIL) before resuming it, and throws an exception of the call back in.
        :class:`~auv_mujoco.tasks.env_batch.EnvBatch` runs the calls of many physics together on a thread pool."""
        m, d = self.model.ptr, self.data.ptr
        left = nstep
        while left > 0:
            n = min(left, self.STEPS_PER_BLOCK)
            left -= n
            # The final mj_forward comes at a new time and may advance the current once more: one draw for it.
            with self.hydro.stepping(n + (left == 0)):
                disable_sensors(m)
                try:
                    with self.check_invalid_state():
                        yield mujoco.mj_step, m, d, n
                except control.PhysicsError:
                    self.diverged = True
                finally:
                    enable_sensors(m)
                if left == 0:
                    yield mujoco.mj_forward, m, d
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            self.diverged = True

    def after_reset(self):
        self.diverged = False
        super().after_reset()

    def forward(self):
        # dm_control's reset is mj_resetData then forward(): the plugin's current, zeroed with the data, is redrawn
        # from its generator here, where the Python path's callback redraws it (dm_control resets once before
        # from_model attaches the handle).
        if getattr(self, "hydro", None) is not None:
            self.hydro.sync()
        super().forward()

    def render(self, *args, **kwargs):
        """dm_control's render with the videos' look: depth fog on, MuJoCo's own rangefinder rays off."""
        if not (kwargs.get("depth") or kwargs.get("segmentation")):
            kwargs["render_flag_overrides"] = {**PHYSICS_RENDER_FLAGS, **(kwargs.get("render_flag_overrides") or {})}
            if kwargs.get("scene_option") is None:
                option = wrapper.MjvOption()
                for flag in VIS_FLAGS_OFF:
                    option.flags[flag] = 0
                kwargs["scene_option"] = option
        return super().render(*args, **kwargs)

    def free(self):
        """Detach the hydrodynamics (the process-global callback forgets this physics)."""
        if getattr(self, "hydro", None) is not None:
            self.hydro.detach()
        super().free()

    # -- named accessors --------------------------------------------------------------------------------
    @property
    def _hull(self):
        return self.hydro.body_id

    def position(self) -> np.ndarray:
        """World position of the body origin CO (m)."""
        return self.data.xpos[self._hull].copy()

    def depth(self) -> float:
        """Depth of CO below the surface (m)."""
        return -float(self.data.xpos[self._hull, 2])

    def rotation(self) -> np.ndarray:
        """Body-to-world rotation matrix."""
        return self.data.xmat[self._hull].reshape(3, 3).copy()

    def euler(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) in rad, ZYX, pitch bow-up positive."""
        return tuple(float(a) for a in euler(self.data.xmat[self._hull].reshape(3, 3)))

    def world_velocity(self) -> np.ndarray:
        """Velocity of CO over ground in the world frame (m/s)."""
        dof = self.hydro.dof
        return self.data.qvel[dof:dof + 3].copy()

    def body_velocity(self) -> np.ndarray:
        """``nu`` = (u, v, w, p, q, r) in the body frame FLU, over ground (m/s, rad/s)."""
        return self.hydro.body_velocity()

    def relative_velocity(self) -> np.ndarray:
        """``nu_r``: body velocity relative to the current (FLU)."""
        return self.hydro.body_velocity_relative()

    def speed(self) -> float:
        return float(np.linalg.norm(self.relative_velocity()[:3]))

    def hull(self) -> Hull:
        """The hull's state as one world of :class:`~auv_mujoco.tasks.hull.Hull` arrays (views)."""
        d, b, dof = self.data, self._hull, self.hydro.dof
        return Hull(d.xpos[b][None], d.xmat[b].reshape(1, 3, 3), d.qvel[None, dof:dof + 3],
                    d.qvel[None, dof + 3:dof + 6])

    def actuator_states(self) -> np.ndarray:
        """Lagged actuator states (rad, rad/s or rpm) in the vehicle's control order."""
        return self.data.act[self.hydro.act_adr].copy()


class AUVTask(base.Task):
    """Base task: physical action spec for the controlled actuators, divergence handling, reward terms.

    Subclasses define ``ACTUATED`` (actuator names the agent drives, in action order), implement
    :meth:`reward_terms` (an ordered dict whose sum is the reward) and :meth:`features` (observations), and
    may fix other actuators in :meth:`fixed_controls`.
    """

    ACTUATED: tuple[str, ...] = ()
    #: observation name -> (low, high) physical bounds, per element; the Gymnasium box (values are clipped).
    OBS_BOUNDS: dict = {}

    def __init__(self, random=None, action_limits=None):
        super().__init__(random=random)
        self._action_limits = action_limits  # optional (lo, hi) per actuated control, physical units
        self._last_obs = None
        self.terms: dict = {}
        self.last_action = None
        self._episode_started = False

    # -- actions ----------------------------------------------------------------------------------------
    def _ids(self, physics):
        return [physics.model.name2id(n, "actuator") for n in self.ACTUATED]

    def action_spec(self, physics):
        ids = self._ids(physics)
        lo, hi = physics.model.actuator_ctrlrange[ids].T
        if self._action_limits is not None:
            lo, hi = np.asarray(self._action_limits, dtype=float).T
        return specs.BoundedArray((len(ids),), float, lo, hi, name="\t".join(self.ACTUATED))

    def fixed_controls(self, physics) -> dict:
        """Actuator name -> constant command for the actuators the agent does not drive."""
        return {}

    def before_step(self, action, physics):
        action = np.asarray(action, dtype=float)
        if getattr(self, "_spec", None) is None:
            self._spec = self.action_spec(physics)
            self._actuated_ids = self._ids(physics)
            self._fixed_ids = {physics.model.name2id(n, "actuator"): n for n in self.fixed_controls(physics)}
        spec = self._spec
        if action.shape != spec.shape:
            raise ValueError(f"action has shape {action.shape}, expected {spec.shape} ({', '.join(self.ACTUATED)})")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action has non-finite entries: {action.tolist()}")
        action = np.clip(action, spec.minimum, spec.maximum)
        self.previous_action = self.last_action if self.last_action is not None else action
        self.last_action = action
        ctrl = physics.data.ctrl
        ctrl[self._actuated_ids] = self.map_action(action, physics)
        fixed = self.fixed_controls(physics)
        for i, name in self._fixed_ids.items():
            ctrl[i] = fixed[name]

    def map_action(self, action, physics):
        """Task action (physical units) -> commands of ``ACTUATED``; identity by default."""
        return action

    # -- episodes ---------------------------------------------------------------------------------------
    def initialize_episode(self, physics):
        self._episode_started = True
        self.last_action = None
        self.previous_action = None
        self._last_obs = None
        self.terms = {}
        super().initialize_episode(physics)

    def get_observation(self, physics):
        if not self._episode_started:
            # dm_control asks for the observation spec before the first reset; tasks with per-episode targets
            # need an episode for that: a throwaway one, with the generator restored so seeding is unaffected.
            state = self.random.get_state()
            self.initialize_episode(physics)
            self.random.set_state(state)
        if physics.diverged and self._last_obs is not None:
            return self._last_obs  # never NaN: the last finite observation, with the episode ending
        obs = collections.OrderedDict(
            (k, np.atleast_1d(np.asarray(v, dtype=float))) for k, v in self.features(physics).items())
        if not all(np.all(np.isfinite(v)) for v in obs.values()):
            physics.diverged = True
            if self._last_obs is not None:
                return self._last_obs
            obs = collections.OrderedDict((k, np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0))
                                          for k, v in obs.items())
        self._last_obs = obs
        return obs

    def get_reward(self, physics):
        self.terms = self.diverged_terms() if physics.diverged else self.reward_terms(physics)
        return float(sum(self.terms.values()))

    def get_termination(self, physics):
        if physics.diverged:
            return 0.0
        return self.termination(physics)

    def termination(self, physics):
        """Discount 0.0 to end the episode (task failure or success), ``None`` to continue."""
        return None

    def features(self, physics) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def reward_terms(self, physics) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def diverged_terms(self) -> dict:  # pragma: no cover - abstract
        """The reward terms of a step whose simulation diverged, on every engine: the task's failure, every other
        term 0. There is no finite state to judge, and breaking the simulation must never end an episode better
        than failing it."""
        raise NotImplementedError

    def reward_bounds(self, physics) -> tuple[float, float]:  # pragma: no cover - abstract
        """Documented (low, high) bounds of the per-step reward, checked by the suite tests."""
        raise NotImplementedError

    def signals(self, physics) -> dict:
        """Named error signals of the task (physical units), for evaluation metrics; none by default."""
        return {}

    def criterion(self, t, signals) -> dict:
        """The paper's success criterion of one finished episode, from its times ``t`` (s) and the per-step
        :meth:`signals` (name -> list); ``{}`` where the task has none (the default)."""
        return {}

    def info(self, physics) -> dict:
        """Per-step diagnostics for the Gymnasium ``info``: every reward term (``reward/<term>``), the task's
        error signals and the divergence flag."""
        out = {f"reward/{k}": v for k, v in self.terms.items()}
        out.update(self.signals(physics))
        out["diverged"] = bool(physics.diverged)
        return out


def run_step_calls(calls) -> None:
    """Run the MuJoCo calls of an :meth:`AUVPhysics.step_calls` generator on this thread, in order."""
    for function, *args in calls:
        try:
            function(*args)
        except BaseException as e:
            calls.throw(e)  # the step's own clean-up (sensors back on, the handle updated), then re-raised
            raise
