"""ECA A9 posture, position and trajectory control (paper 000, Fang et al. 2022).

## Description
The X-rudder ECA A9 (:mod:`auv_mujoco.tasks.eca_a9.base`) in 6-DOF, the agent driving the four fins and the
thruster directly (the paper's 6-DOF setting) at a 0.1 s control step. World East-North-Up (z up, sea surface
z = 0), body FLU, angles in rad. Tasks: ``posture`` (:class:`Posture`, reach and hold a random attitude at cruise
speed), ``position`` (:class:`Position`, reach a random 3-D point), ``trajectory`` (:class:`Trajectory`, follow
the moving reference point of a random :class:`~auv_mujoco.tasks.eca_a9.paths.Path`).

## Action space
| index | name | unit | range |
|---|---|---|---|
| 0-3 | ``fin0`` .. ``fin3`` | rad | [-0.35, 0.35] (``fin_limit``) |
| 4 | ``thruster`` | rad/s | [0, 1500] (``thrust_range``; 0-110 N, 3.7 m/s steady) |

The UUV Simulator fin lift stalls at 10 deg angle of attack and is constant beyond, so twice the stall angle covers
stall plus 10 deg of local inflow (rotation, side-slip) and wider deflections would only shrink the useful
resolution. The thruster runs forward only, because the forward-speed damping model is only valid for u >= 0.

## Observation space
The task's own entries first (each task's docstring), then (physical units, body FLU):

| name | size | unit | meaning |
|---|---|---|---|
| ``gravity`` | 3 | - | world down in the body frame: roll and pitch without singularity |
| ``velocity`` | 3 | m/s | (u, v, w) |
| ``angular_velocity`` | 3 | rad/s | (p, q, r) |
| ``depth`` | 1 | m | depth of CO |
| ``fins`` | 4 | rad | lagged fin angles |
| ``rotor_speed`` | 1 | rad/s | lagged rotor speed |

The lag states are part of the plant state.

## Rewards
Each term is ``weight * shaping`` with a bounded shaping (``TERMS`` lists weight and shaping range; ``weights``
overrides weights), so the per-step reward lies in ``reward_bounds()``; tracking terms are non-negative so that
ending an episode early never pays. ``info`` holds every term as ``reward/<term>``. The paper gives no constants;
each task's docstring gives its terms, defaults and why. Common terms:

| term | weight | shaping |
|---|---|---|
| ``rates`` | 0.1 | ``-min(|omega|^2 / (1 rad/s)^2, 1)`` |
| ``control`` | 0.1 | ``-mean((da / span)^2)`` (action change) |
| ``failure`` | 10 | ``-1`` when the episode fails (below) or the simulation diverges (then every other term is 0) |

The failure weight is ten steps of full reward; losing the rest of a non-negative return is the main deterrent.

## Starting state
CO at the paper's (0, 0, -50) m (``trajectory``: within ``initial_offset`` of it); roll and pitch offsets uniform in
``+-initial_tilt`` (0.05 rad); speed uniform in ``initial_speed`` (1-2 m/s) with the rotor at its steady value
(404 rad/s per m/s); heading and target or path per task. Randomness comes only from the task's generator.

## Episode end
Failure: CO within a half hull length (0.99 m) of the surface or of the seafloor (-100 m), more than
``region_radius`` = 300 m from the start horizontally (five times the farthest target, beyond any 120 s path), or a
task-specific loss (``trajectory``: the reference lost). Success (``position``: the target reached). Time limit:
``posture`` 60 s, ``position`` 90 s, ``trajectory`` 120 s.

## Arguments
``tasks.load("eca_a9", task, task_kwargs)``: ``time_limit`` (s), ``random`` (seed) and the task's keyword
arguments, common to all three: ``fin_limit`` (rad), ``thrust_range`` (rad/s), ``initial_speed`` (m/s),
``initial_tilt`` (rad), ``region_radius`` (m), ``weights`` (term -> weight), ``corrections`` (names of the measured
reward and fin-range corrections of :mod:`~auv_mujoco.tasks.eca_a9.corrections`, e.g. ``["arrival_bonus"]``); and
each task's own (its docstring).

## Version history
- v0 (``auv_mujoco/Posture-v0``, ``Position-v0``, ``Trajectory-v0``): initial release.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from auv_mujoco.tasks import environment
from auv_mujoco.tasks.eca_a9 import terms
from auv_mujoco.tasks.eca_a9.base import CONTROL_DT, START, STEADY_ROTOR, ECATask, Physics, make_physics
from auv_mujoco.tasks.eca_a9.paths import Path

__all__ = ["posture", "position", "trajectory", "Posture", "Position", "Trajectory", "Path", "Physics",
           "START", "STEADY_ROTOR", "POSTURE_S", "POSITION_S", "TRAJECTORY_S"]

POSTURE_S = 60.0  # s: posture episodes
POSITION_S = 90.0  # s: position episodes (60 m plus a half turn at 2 m/s needs ~55 s)
TRAJECTORY_S = 120.0  # s: trajectory episodes (the path markers cover this much of the path)


class Posture(ECATask):
    """Reach and hold a random (roll, pitch, yaw) while cruising at ``cruise_speed`` (2 m/s, the A9's 808 rad/s).

    Targets: roll and pitch uniform in +-0.3 rad (17 deg: 60 s at 2 m/s and this pitch change depth by 36 m,
    inside the 50 m to either boundary), yaw uniform; initial yaw uniform. Observation ``error_sin`` and
    ``error_cos`` of ``e = wrap(target - (roll, pitch, yaw))``. Terms: ``attitude = 1 - mean|e|/pi`` (a
    gradient at any error), ``precision = exp(-|e|^2 / 0.1^2)`` (0.1 rad = 6 deg: holding), ``speed =
    -min(|u - u_ref| / u_ref, 1)``; reward in [-10.3, 1]. ``progress = clip(progress_gain (|e|_1 before the step -
    |e|_1 after), -1, 1)`` rewards turning towards the target at any error; its weight is 0 by default (paper 000's
    reward as we read it), set ``weights={"progress": w}`` to use it (``docs/results/paper000.md``: the attitude
    term's slope, 0.053 per rad, is too weak a signal for DDPG's critic).
    """

    TERMS = {"attitude": (0.5, 0.0, 1.0), "precision": (0.5, 0.0, 1.0), "speed": (0.1, -1.0, 0.0),
             "progress": (0.0, -1.0, 1.0), **ECATask.TERMS}
    OBS_BOUNDS = {"error_sin": (-1.0, 1.0), "error_cos": (-1.0, 1.0), **ECATask.OBS_BOUNDS}

    def __init__(self, roll_range=0.3, pitch_range=0.3, cruise_speed=2.0, precision_scale=0.1, progress_gain=10.0,
                 **kwargs):
        super().__init__(**kwargs)
        self.roll_range, self.pitch_range, self.cruise_speed = roll_range, pitch_range, cruise_speed
        self.precision_scale, self.progress_gain = precision_scale, progress_gain  # progress_gain: 1/rad
        self._last_error_l1 = None

    def initialize_episode(self, physics):
        r = self.random
        self.target = np.array([r.uniform(-self.roll_range, self.roll_range),
                                r.uniform(-self.pitch_range, self.pitch_range), r.uniform(-math.pi, math.pi)])
        self._start(physics, START, r.uniform(-math.pi, math.pi))
        super().initialize_episode(physics)
        self._last_error_l1 = float(np.abs(self.error(physics)).sum())

    def error(self, physics):
        """``wrap(target - (roll, pitch, yaw))`` (rad)."""
        return terms.posture_error(physics.rotation()[None], self.target, np)[0]

    def _error_observations(self, physics):
        e = terms.posture_observation(self.error(physics)[None], np)[0]
        return {"error_sin": e[:3], "error_cos": e[3:]}

    def error_signals(self, physics):
        """Roll, pitch and yaw errors and their norm (rad)."""
        return {k: float(v[0]) for k, v in terms.posture_signals(self.error(physics)[None], np).items()}

    def _shaping(self, physics):
        e = self.error(physics)[None]
        hull = physics.hull()
        l1 = float(np.abs(e).sum())
        last, self._last_error_l1 = (l1 if self._last_error_l1 is None else self._last_error_l1), l1
        u = terms.to_body(hull.R, hull.vel)[:, 0]
        return {k: float(v[0]) for k, v in terms.posture_shaping(self, e, u, np.array([last]), np).items()}


class Position(ECATask):
    """Reach a random 3-D point: ``distance`` 30-60 m horizontally at a random bearing, +-15 m in depth (<= 27 deg
    of climb), initial yaw uniform. Success within ``success_radius`` = 2 m (one hull length: the A9 cannot
    hover, it passes through) ends the episode with ``success`` (weight 10).

    Observation ``target_direction`` (unit, body frame) and ``target_distance`` (m). Terms: ``approach =
    clip(v . d_hat / 2 m/s, -1, 1)`` (closing speed over cruise speed), ``heading = (1 + x_b . d_hat) / 2``,
    ``proximity = exp(-d / 5 m)``, ``roll = -|roll| / pi`` (our reading of the paper's motion control "based on
    posture control": steer pitch and yaw at the target, roll level); reward in [-10.8, 11].
    """

    TERMS = {"approach": (0.5, -1.0, 1.0), "heading": (0.25, 0.0, 1.0), "proximity": (0.25, 0.0, 1.0),
             "roll": (0.1, -1.0, 0.0), "success": (10.0, 0.0, 1.0), **ECATask.TERMS}
    ENDS_ON_SUCCESS = True
    OBS_BOUNDS = {"target_direction": (-1.0, 1.0), "target_distance": (0.0, 500.0), **ECATask.OBS_BOUNDS}

    def __init__(self, distance=(30.0, 60.0), depth_change=15.0, success_radius=2.0, approach_speed=2.0,
                 proximity_scale=5.0, **kwargs):
        super().__init__(**kwargs)
        self.distance, self.depth_change, self.success_radius = distance, depth_change, success_radius
        self.approach_speed, self.proximity_scale = approach_speed, proximity_scale

    def initialize_episode(self, physics):
        r = self.random
        d, bearing = r.uniform(*self.distance), r.uniform(-math.pi, math.pi)
        self.target = np.array(START) + [d * math.cos(bearing), d * math.sin(bearing),
                                         r.uniform(-self.depth_change, self.depth_change)]
        physics.set_target(self.target)
        self._start(physics, START, r.uniform(-math.pi, math.pi))
        super().initialize_episode(physics)

    def _relative(self, physics):
        n, d = terms.relative(physics.position()[None], self.target, np)
        return n, float(d[0])

    def _error_observations(self, physics):
        n, d = self._relative(physics)
        obs = terms.position_observation(physics.rotation()[None], n, np.array([d]), np)[0]
        return {"target_direction": obs[:3], "target_distance": obs[3]}

    def succeeded(self, physics):
        return self._relative(physics)[1] < self.success_radius

    def error_signals(self, physics):
        """Distance to the target (m)."""
        return {"position_error": self._relative(physics)[1]}

    def _shaping(self, physics):
        n, d = self._relative(physics)
        shaped = terms.position_shaping(self, physics.hull(), n, np.array([d]), np)
        return {k: float(v[0]) for k, v in shaped.items()}


class Trajectory(ECATask):
    """Follow a random :class:`Path` (kind uniform over ``path_kinds``) whose reference point moves along it at
    ``path_speed`` = 1.5 m/s (3/4 of cruise: thrust left to catch up after a lag). The vehicle starts within
    +-2 m (``initial_offset``) of the path start, heading along it (+-0.3 rad). Losing the reference by more
    than ``max_path_error`` = 20 m fails.

    Observation ``reference`` (reference point relative to CO, body frame, m), ``tangent`` and
    ``tangent_ahead`` (path direction there and ``lookahead`` = 10 m further, body frame). Terms: ``tracking =
    exp(-e / 2 m)``, ``progress = 1 - e / 20 m`` (a gradient out to the failure distance), ``alignment = (1 +
    x_b . t) / 2``, ``roll = -|roll| / pi``; reward in [-10.3, 1].
    """

    TERMS = {"tracking": (0.5, 0.0, 1.0), "progress": (0.25, 0.0, 1.0), "alignment": (0.25, 0.0, 1.0),
             "roll": (0.1, -1.0, 0.0), **ECATask.TERMS}
    OBS_BOUNDS = {"reference": (-50.0, 50.0), "tangent": (-1.0, 1.0), "tangent_ahead": (-1.0, 1.0),
                  **ECATask.OBS_BOUNDS}

    def __init__(self, path_kinds=Path.KINDS, path_speed=1.5, lookahead=10.0, tracking_scale=2.0,
                 max_path_error=20.0, initial_offset=2.0, **kwargs):
        super().__init__(**kwargs)
        self.path_kinds, self.path_speed, self.lookahead = tuple(path_kinds), path_speed, lookahead
        self.tracking_scale, self.max_path_error, self.initial_offset = tracking_scale, max_path_error, initial_offset
        self.path, self._ref = None, None

    def initialize_episode(self, physics):
        r = self.random
        self.path, self._ref = Path(r, START, self.path_kinds), None
        horizon = self.path_speed * TRAJECTORY_S
        physics.draw_path([self.path.point(s) for s in np.linspace(0.0, horizon, len(physics.path_sites))])
        physics.set_target(self.path.point(0.0))
        t = self.path.tangent(0.0)
        pos = np.array(START) + r.uniform(-self.initial_offset, self.initial_offset, 3)
        self._start(physics, pos, math.atan2(t[1], t[0]) + r.uniform(-0.3, 0.3), math.asin(t[2]))
        super().initialize_episode(physics)

    def reference(self, physics):
        """Reference arc length (m), point (m) and unit tangent, world frame, at the current time."""
        t = physics.time()
        if self._ref is None or self._ref[0] != t:  # several callers per step: evaluate the path once
            s = self.path_speed * t
            self._ref = (t, s, *self.path.frame(s))
        return self._ref[1:]

    def after_step(self, physics):
        physics.set_target(self.reference(physics)[1])
        mujoco.mj_kinematics(physics.model.ptr, physics.data.ptr)  # the marker renders where it is now

    def _one(self, physics):
        """This world's hull and reference point and tangent, as the terms read N worlds."""
        _, p, t = self.reference(physics)
        return physics.hull(), p[None], t[None]

    def _error_observations(self, physics):
        s, p, t = self.reference(physics)
        hull = physics.hull()
        obs = terms.trajectory_observation(hull.R, hull.pos, p[None], t[None],
                                           self.path.tangent(s + self.lookahead)[None], np)[0]
        return {"reference": obs[0:3], "tangent": obs[3:6], "tangent_ahead": obs[6:9]}

    def path_error(self, physics):
        hull, p, _ = self._one(physics)
        return float(terms.path_error(hull.pos, p, np)[0])

    def error_signals(self, physics):
        return {k: float(v[0]) for k, v in terms.trajectory_signals(*self._one(physics), np).items()}

    def _lost(self, physics):
        hull, p, _ = self._one(physics)
        return bool(terms.lost(hull.pos, p, self.max_path_error, np)[0])

    def _shaping(self, physics):
        return {k: float(v[0]) for k, v in terms.trajectory_shaping(self, *self._one(physics), np).items()}


# -- factories (named in tasks/registry.py) ----------------------------------------------------------------------------


def posture(time_limit=POSTURE_S, random=None, environment_kwargs=None, **task_kwargs):
    """Random attitude target, 60 s episodes."""
    task = Posture(random=random, **task_kwargs)
    return environment.make_environment(make_physics(target=False), task, time_limit, CONTROL_DT, environment_kwargs)


def position(time_limit=POSITION_S, random=None, environment_kwargs=None, **task_kwargs):
    """Random 3-D point, 90 s episodes."""
    task = Position(random=random, **task_kwargs)
    return environment.make_environment(make_physics(), task, time_limit, CONTROL_DT, environment_kwargs)


def trajectory(time_limit=TRAJECTORY_S, random=None, environment_kwargs=None, **task_kwargs):
    """Random path, 120 s episodes (180 m of path)."""
    task = Trajectory(random=random, **task_kwargs)
    return environment.make_environment(make_physics(path_sites=60), task, time_limit, CONTROL_DT, environment_kwargs)
