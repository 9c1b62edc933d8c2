"""6-DOF posture, position and trajectory control of the X-rudder ECA A9 (paper 000, Fang et al. 2022).

World East-North-Up (z up, sea surface z = 0); episodes start at the paper's (0, 0, -50) m. The agent drives the
four fins and the thruster directly (the paper's 6-DOF setting), at a 0.1 s control step.

Actions: ``fin0..fin3`` in [-0.35, 0.35] rad: the UUV Simulator fin lift stalls at 10 deg angle of attack and is
constant beyond, so twice the stall angle covers stall plus 10 deg of local inflow (rotation, side-slip) and
wider deflections would only shrink the useful resolution. ``thruster`` in [0, 1500] rad/s (0-110 N, 3.7 m/s
steady): forward only, because the forward-speed damping model is only valid for u >= 0. Both are keyword
arguments (``fin_limit``, ``thrust_range``).

Observations (physical units, body FLU): the task's errors first (below), then ``gravity`` (world down in the
body frame: roll and pitch without singularity), ``velocity`` (u, v, w m/s), ``angular_velocity`` (p, q, r rad/s),
``depth`` (m), ``fins`` (lagged fin angles, rad) and ``rotor_speed`` (lagged, rad/s): the lag states are part of
the plant state.

Rewards: each term is ``weight * shaping`` with a bounded shaping (``TERMS`` lists weight and shaping range), so
the per-step reward lies in ``reward_bounds()``; tracking terms are non-negative so that ending an episode early
never pays. The paper gives no constants; defaults and why are in each task's docstring. Common terms:
``rates = -min(|omega|^2 / (1 rad/s)^2, 1)``, ``control = -mean((da / span)^2)`` (action change) and
``failure = -1`` (weight 10: ten steps of full reward; losing the rest of a non-negative return is the main
deterrent) when the episode fails: CO within a half hull length (0.99 m) of the surface or of the seafloor
(-100 m), more than ``region_radius`` = 300 m from the start horizontally (five times the farthest target,
beyond any 120 s path), or a task-specific loss.

Randomness only from the task's generator: initial attitude (``initial_tilt`` = 0.05 rad roll/pitch), speed
(``initial_speed`` 1-2 m/s, rotor at its steady value) and the targets or path.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.mujoco import wrapper
from dm_control.utils import containers

import auv_mujoco
from auv_mujoco.tasks import base, scenes

START = (0.0, 0.0, -50.0)  # m, paper 000
HALF_LENGTH = 0.99  # m: CO this close to the surface or the seafloor and the nose or tail touches it
SEAFLOOR_Z = -100.0  # m, the eca_a9 scene
STEADY_ROTOR = 404.0  # rad/s per m/s: thrust = drag gives rotor speed proportional to speed (808 at 2 m/s)
CONTROL_DT = 0.1  # s
TRAJECTORY_S = 120.0  # s: trajectory episodes (the path markers cover this much of the path)


def _rot_z(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Path:
    """A random 3-D path from ``origin`` parameterised by arc length ``s`` (m): :meth:`point`, :meth:`tangent`.

    Kinds (local frame, then turned by a random yaw): ``line`` climbing at up to +-``max_slope`` rad; ``circle``
    of radius ``radius`` m; ``helix``: the circle climbing or diving at ``climb`` rad; ``lemniscate``: Gerono's
    figure eight ``(A sin t, A/2 sin 2t, H sin t)`` with ``A`` in ``size`` m and ``|H| <= height`` m, its arc
    length tabulated. Curvature radii >= 8 m (0.21 A for the figure eight): the A9 turns on 10 m at 0.05 rad of
    yaw fin, 3 m at 0.17 rad, so the paths leave authority for depth and disturbances.
    """

    KINDS = ("line", "circle", "helix", "lemniscate")

    def __init__(self, random, origin=START, kinds=KINDS, max_slope=0.15, radius=(20.0, 40.0),
                 climb=(0.05, 0.15), size=(40.0, 60.0), height=5.0):
        self.kind = kinds[random.randint(len(kinds))]
        self.origin = np.asarray(origin, dtype=float)
        self.R = _rot_z(random.uniform(-math.pi, math.pi))
        self.turn = 1.0 if random.uniform() < 0.5 else -1.0
        if self.kind == "line":
            g = random.uniform(-max_slope, max_slope)
            self._dir = np.array([math.cos(g), 0.0, math.sin(g)])
        elif self.kind in ("circle", "helix"):
            self.radius = random.uniform(*radius)
            self.climb = random.choice((-1.0, 1.0)) * random.uniform(*climb) if self.kind == "helix" else 0.0
        else:
            self.A, self.H = random.uniform(*size), random.uniform(-height, height)
            t = np.linspace(0.0, 2 * math.pi, 4001)
            speed = np.linalg.norm(self._lemniscate(t)[1], axis=0)
            self._t = t
            self._s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])

    def _lemniscate(self, t):
        A, H, k = self.A, self.H, self.turn
        p = np.array([A * np.sin(t), k * A / 2 * np.sin(2 * t), H * np.sin(t)])
        return p, np.array([A * np.cos(t), k * A * np.cos(2 * t), H * np.cos(t)])

    def _local(self, s):
        if self.kind == "line":
            return s * self._dir, self._dir
        if self.kind == "lemniscate":
            p, d = self._lemniscate(float(np.interp(s % self._s[-1], self._s, self._t)))
            return p, d / np.linalg.norm(d)
        r, cg, sg = self.radius, math.cos(self.climb), math.sin(self.climb)
        th = s * cg / r
        return (np.array([r * math.sin(th), self.turn * r * (1 - math.cos(th)), s * sg]),
                np.array([cg * math.cos(th), self.turn * cg * math.sin(th), sg]))

    def frame(self, s):
        """World point (m) and unit tangent at arc length ``s``."""
        p, d = self._local(s)
        return self.origin + self.R @ p, self.R @ d

    def point(self, s):
        return self.frame(s)[0]

    def tangent(self, s):
        return self.frame(s)[1]


class Physics(base.AUVPhysics):
    """ECA A9 scene plus the visual-only mocap ``target`` and ``path*`` sites (no collision, no mass)."""

    @classmethod
    def from_model(cls, model, current=None):
        physics = super().from_model(model, current)
        m = physics.model.ptr
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "target")
        physics._mocap = int(m.body_mocapid[body]) if body >= 0 else None
        physics.path_sites = [i for i in range(m.nsite) if m.site(i).name.startswith("path")]
        return physics

    def set_target(self, pos):
        if self._mocap is not None:
            self.data.mocap_pos[self._mocap] = pos

    def draw_path(self, points):
        self.model.site_pos[self.path_sites] = points


class _ECATask(base.AUVTask):
    """Shared actions, observations, failures and common reward terms (module docstring)."""

    ACTUATED = ("fin0", "fin1", "fin2", "fin3", "thruster")
    OBS_BOUNDS = {"gravity": (-1.0, 1.0), "velocity": (-5.0, 5.0), "angular_velocity": (-10.0, 10.0),
                  "depth": (0.0, 100.0), "fins": (-1.3963, 1.3963), "rotor_speed": (-1500.0, 1500.0)}
    #: term -> (weight, shaping lower bound, shaping upper bound); subclasses put theirs first.
    TERMS = {"rates": (0.1, -1.0, 0.0), "control": (0.1, -1.0, 0.0), "failure": (10.0, -1.0, 0.0)}
    ENDS_ON_SUCCESS = False  #: the task has a success event (``succeeded``), reported as the ``success`` flag

    def __init__(self, fin_limit=0.35, thrust_range=(0.0, 1500.0), initial_speed=(1.0, 2.0), initial_tilt=0.05,
                 region_radius=300.0, weights=None, random=None):
        super().__init__(random=random, action_limits=[(-fin_limit, fin_limit)] * 4 + [tuple(thrust_range)])
        self.initial_speed, self.initial_tilt, self.region_radius = initial_speed, initial_tilt, region_radius
        self.weights = {k: float((weights or {}).get(k, w)) for k, (w, _, _) in self.TERMS.items()}
        self.target = None

    def _start(self, physics, pos, yaw, pitch=0.0):
        u = self.random.uniform(*self.initial_speed)
        roll, dpitch = self.random.uniform(-self.initial_tilt, self.initial_tilt, 2)
        scenes.place_vehicle(physics, pos, roll, pitch + dpitch, yaw, u, act={"thruster": STEADY_ROTOR * u})

    def features(self, physics):
        R, nu, act = physics.data.xmat[physics.hydro.body_id], physics.body_velocity(), physics.actuator_states()
        return {**self._errors(physics), "gravity": -R[6:9], "velocity": nu[:3], "angular_velocity": nu[3:],
                "depth": physics.depth(), "fins": act[:4], "rotor_speed": act[4]}

    def failed(self, physics) -> bool:
        x, y, z = physics.data.xpos[physics.hydro.body_id]
        return bool(z > -HALF_LENGTH or z < SEAFLOOR_Z + HALF_LENGTH or x * x + y * y > self.region_radius ** 2
                    or self._lost(physics))

    def _lost(self, physics):
        return False

    def succeeded(self, physics) -> bool:
        return False

    def signals(self, physics):
        """Per-step flags for evaluation (``failure``, and ``success`` where the task ends on one) plus each task's
        errors."""
        flags = {"success": float(self.succeeded(physics))} if self.ENDS_ON_SUCCESS else {}
        return {**flags, "failure": float(self.failed(physics)), **self.error_signals(physics)}

    def error_signals(self, physics) -> dict:  # pragma: no cover - every task defines its errors
        raise NotImplementedError

    def termination(self, physics):
        return 0.0 if self.failed(physics) or self.succeeded(physics) else None

    def reward_terms(self, physics):
        if physics.diverged:  # no finite state to judge: a failure
            shaped = dict.fromkeys(self.TERMS, 0.0)
            shaped["failure"] = -1.0
        else:
            shaped = self._shaping(physics)
            w = physics.body_velocity()[3:]
            shaped["rates"] = -min(float(w @ w), 1.0)
            shaped["control"] = 0.0
            if self.last_action is not None:
                span = self._spec.maximum - self._spec.minimum
                shaped["control"] = -float(np.mean(((self.last_action - self.previous_action) / span) ** 2))
            shaped["failure"] = -1.0 if self.failed(physics) else 0.0
        return {k: self.weights[k] * shaped[k] for k in self.TERMS}

    def reward_bounds(self, physics=None):
        """(lowest, highest) per-step reward."""
        return (sum(self.weights[k] * lo for k, (_, lo, _) in self.TERMS.items()),
                sum(self.weights[k] * hi for k, (_, _, hi) in self.TERMS.items()))


class Posture(_ECATask):
    """Reach and hold a random (roll, pitch, yaw) while cruising at ``cruise_speed`` (2 m/s, the A9's 808 rad/s).

    Targets: roll and pitch uniform in +-0.3 rad (17 deg: 60 s at 2 m/s and this pitch change depth by 36 m,
    inside the 50 m to either boundary), yaw uniform; initial yaw uniform. Observation ``error_sin`` and
    ``error_cos`` of ``e = wrap(target - (roll, pitch, yaw))``. Terms: ``attitude = 1 - mean|e|/pi`` (a
    gradient at any error), ``precision = exp(-|e|^2 / 0.1^2)`` (0.1 rad = 6 deg: holding), ``speed =
    -min(|u - u_ref| / u_ref, 1)``; reward in [-10.3, 1].
    """

    TERMS = {"attitude": (0.5, 0.0, 1.0), "precision": (0.5, 0.0, 1.0), "speed": (0.1, -1.0, 0.0),
             **_ECATask.TERMS}
    OBS_BOUNDS = {"error_sin": (-1.0, 1.0), "error_cos": (-1.0, 1.0), **_ECATask.OBS_BOUNDS}

    def __init__(self, roll_range=0.3, pitch_range=0.3, cruise_speed=2.0, precision_scale=0.1, **kwargs):
        super().__init__(**kwargs)
        self.roll_range, self.pitch_range, self.cruise_speed = roll_range, pitch_range, cruise_speed
        self.precision_scale = precision_scale

    def initialize_episode(self, physics):
        r = self.random
        self.target = np.array([r.uniform(-self.roll_range, self.roll_range),
                                r.uniform(-self.pitch_range, self.pitch_range), r.uniform(-math.pi, math.pi)])
        self._start(physics, START, r.uniform(-math.pi, math.pi))
        super().initialize_episode(physics)

    def error(self, physics):
        return (self.target - np.array(physics.euler()) + math.pi) % (2 * math.pi) - math.pi

    def _errors(self, physics):
        e = self.error(physics)
        return {"error_sin": np.sin(e), "error_cos": np.cos(e)}

    def error_signals(self, physics):
        """Roll, pitch and yaw errors and their norm (rad)."""
        e = self.error(physics)
        return {"roll_error": float(e[0]), "pitch_error": float(e[1]), "yaw_error": float(e[2]),
                "attitude_error": float(np.linalg.norm(e))}

    def _shaping(self, physics):
        e = self.error(physics)
        u = physics.body_velocity()[0]
        return {"attitude": 1.0 - float(np.mean(np.abs(e))) / math.pi,
                "precision": math.exp(-float(e @ e) / self.precision_scale ** 2),
                "speed": -min(abs(u - self.cruise_speed) / self.cruise_speed, 1.0)}


class Position(_ECATask):
    """Reach a random 3-D point: ``distance`` 30-60 m horizontally at a random bearing, +-15 m in depth (<= 27 deg
    of climb), initial yaw uniform. Success within ``success_radius`` = 2 m (one hull length: the A9 cannot
    hover, it passes through) ends the episode with ``success`` (weight 10).

    Observation ``target_direction`` (unit, body frame) and ``target_distance`` (m). Terms: ``approach =
    clip(v . d_hat / 2 m/s, -1, 1)`` (closing speed over cruise speed), ``heading = (1 + x_b . d_hat) / 2``,
    ``proximity = exp(-d / 5 m)``, ``roll = -|roll| / pi`` (our reading of the paper's motion control "based on
    posture control": steer pitch and yaw at the target, roll level); reward in [-10.8, 11].
    """

    TERMS = {"approach": (0.5, -1.0, 1.0), "heading": (0.25, 0.0, 1.0), "proximity": (0.25, 0.0, 1.0),
             "roll": (0.1, -1.0, 0.0), "success": (10.0, 0.0, 1.0), **_ECATask.TERMS}
    ENDS_ON_SUCCESS = True
    OBS_BOUNDS = {"target_direction": (-1.0, 1.0), "target_distance": (0.0, 500.0), **_ECATask.OBS_BOUNDS}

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
        delta = self.target - physics.data.xpos[physics.hydro.body_id]
        d = float(np.linalg.norm(delta))
        return delta / max(d, 1e-9), d

    def _errors(self, physics):
        n, d = self._relative(physics)
        return {"target_direction": physics.rotation().T @ n, "target_distance": d}

    def succeeded(self, physics):
        return self._relative(physics)[1] < self.success_radius

    def error_signals(self, physics):
        """Distance to the target (m)."""
        return {"position_error": self._relative(physics)[1]}

    def _shaping(self, physics):
        n, d = self._relative(physics)
        v = physics.data.qvel[physics.hydro.dof:physics.hydro.dof + 3]
        return {"approach": float(np.clip(v @ n / self.approach_speed, -1.0, 1.0)),
                "heading": 0.5 * (1.0 + float(physics.rotation()[:, 0] @ n)),
                "proximity": math.exp(-d / self.proximity_scale), "roll": -abs(physics.euler()[0]) / math.pi,
                "success": 1.0 if d < self.success_radius else 0.0}


class Trajectory(_ECATask):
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
             "roll": (0.1, -1.0, 0.0), **_ECATask.TERMS}
    OBS_BOUNDS = {"reference": (-50.0, 50.0), "tangent": (-1.0, 1.0), "tangent_ahead": (-1.0, 1.0),
                  **_ECATask.OBS_BOUNDS}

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
        t = physics.data.time
        if self._ref is None or self._ref[0] != t:  # several callers per step: evaluate the path once
            s = self.path_speed * t
            self._ref = (t, s, *self.path.frame(s))
        return self._ref[1:]

    def after_step(self, physics):
        physics.set_target(self.reference(physics)[1])
        mujoco.mj_kinematics(physics.model.ptr, physics.data.ptr)  # the marker renders where it is now

    def _errors(self, physics):
        s, p, t = self.reference(physics)
        RT = physics.rotation().T
        return {"reference": RT @ (p - physics.data.xpos[physics.hydro.body_id]), "tangent": RT @ t,
                "tangent_ahead": RT @ self.path.tangent(s + self.lookahead)}

    def path_error(self, physics):
        return float(np.linalg.norm(self.reference(physics)[1] - physics.data.xpos[physics.hydro.body_id]))

    def error_signals(self, physics):
        """Distance to the moving reference point (m) and the heading error to the path tangent (rad)."""
        _, _, tangent = self.reference(physics)
        cos = float(np.clip(physics.rotation()[:, 0] @ tangent, -1.0, 1.0))
        return {"path_error": self.path_error(physics), "heading_error": math.acos(cos)}

    def _lost(self, physics):
        return self.path_error(physics) > self.max_path_error

    def _shaping(self, physics):
        _, p, t = self.reference(physics)
        e = float(np.linalg.norm(p - physics.data.xpos[physics.hydro.body_id]))
        return {"tracking": math.exp(-e / self.tracking_scale), "progress": max(0.0, 1.0 - e / self.max_path_error),
                "alignment": 0.5 * (1.0 + float(physics.rotation()[:, 0] @ t)),
                "roll": -abs(physics.euler()[0]) / math.pi}


# -- factories ------------------------------------------------------------------------------------------
SUITE = containers.TaggedTasks()


def _physics(target=True, path_sites=0) -> Physics:
    """The eca_a9 scene with a translucent target sphere (mocap) and ``path_sites`` path markers."""
    spec = auv_mujoco.load_spec("eca_a9")
    if target:
        body = spec.worldbody.add_body(name="target", mocap=True, pos=list(START))
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.3, 0, 0], contype=0, conaffinity=0, density=0,
                      group=2, rgba=[1.0, 0.35, 0.1, 0.6])
    for k in range(path_sites):
        spec.worldbody.add_site(name=f"path{k}", size=[0.12, 0, 0], group=2, rgba=[1.0, 1.0, 1.0, 0.5])
    return Physics.from_model(wrapper.MjModel(spec.compile()))


@SUITE.add("posture")
def posture(time_limit=60.0, random=None, environment_kwargs=None, **task_kwargs):
    """Random attitude target, 60 s episodes."""
    task = Posture(random=random, **task_kwargs)
    return base.make_environment(_physics(target=False), task, time_limit, CONTROL_DT, environment_kwargs)


@SUITE.add("position")
def position(time_limit=90.0, random=None, environment_kwargs=None, **task_kwargs):
    """Random 3-D point, 90 s episodes (60 m plus a half turn at 2 m/s needs ~55 s)."""
    task = Position(random=random, **task_kwargs)
    return base.make_environment(_physics(), task, time_limit, CONTROL_DT, environment_kwargs)


@SUITE.add("trajectory")
def trajectory(time_limit=TRAJECTORY_S, random=None, environment_kwargs=None, **task_kwargs):
    """Random path, 120 s episodes (180 m of path)."""
    task = Trajectory(random=random, **task_kwargs)
    return base.make_environment(_physics(path_sites=60), task, time_limit, CONTROL_DT, environment_kwargs)
