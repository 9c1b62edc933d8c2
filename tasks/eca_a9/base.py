"""The ECA A9 pieces shared by the posture, position and trajectory tasks (:mod:`auv_mujoco.tasks.eca_a9.task`):
the scene with its target and path markers, and the task base with the common actions, observations, failures and
reward terms."""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control.mujoco import wrapper

import auv_mujoco
from auv_mujoco import hydro
from auv_mujoco.tasks import base, scenes
from auv_mujoco.tasks.eca_a9 import corrections as fixes
from auv_mujoco.tasks.eca_a9 import terms
from auv_mujoco.tasks.eca_a9.terms import HALF_LENGTH, SEAFLOOR_Z  # noqa: F401 - named here too

START = (0.0, 0.0, -50.0)  # m, paper 000
STEADY_ROTOR = 404.0  # rad/s per m/s: thrust = drag gives rotor speed proportional to speed (808 at 2 m/s)
CONTROL_DT = 0.1  # s
FIN_LIMIT = 0.35  # rad: twice the fins' stall angle (tasks/eca_a9/task.py)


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


class ECATask(base.AUVTask):
    """Shared actions, observations, failures and common reward terms (the :mod:`auv_mujoco.tasks.eca_a9.task`
    reference)."""

    ACTUATED = ("fin0", "fin1", "fin2", "fin3", "thruster")
    OBS_BOUNDS = {"gravity": (-1.0, 1.0), "velocity": (-5.0, 5.0), "angular_velocity": (-10.0, 10.0),
                  "depth": (0.0, 100.0), "fins": (-1.3963, 1.3963), "rotor_speed": (-1500.0, 1500.0)}
    #: term -> (weight, shaping lower bound, shaping upper bound); subclasses put theirs first.
    TERMS = {"rates": (0.1, -1.0, 0.0), "control": (0.1, -1.0, 0.0), "failure": (10.0, -1.0, 0.0)}
    ENDS_ON_SUCCESS = False  #: the task has a success event (``succeeded``), reported as the ``success`` flag

    def __init__(self, fin_limit=None, thrust_range=(0.0, 1500.0), initial_speed=(1.0, 2.0), initial_tilt=0.05,
                 region_radius=300.0, weights=None, corrections=(), random=None):
        weights, fin_limit = fixes.apply(type(self).__name__.lower(), corrections, weights, fin_limit)
        unknown = sorted(set(weights) - set(self.TERMS))
        if unknown:
            raise ValueError(f"weights: unknown term(s) {', '.join(map(repr, unknown))} of the "
                             f"{type(self).__name__.lower()} task; its terms: {', '.join(self.TERMS)}")
        fin_limit = FIN_LIMIT if fin_limit is None else fin_limit
        super().__init__(random=random, action_limits=[(-fin_limit, fin_limit)] * 4 + [tuple(thrust_range)])
        self.initial_speed, self.initial_tilt, self.region_radius = initial_speed, initial_tilt, region_radius
        self.corrections = fixes.names(corrections)
        self.weights = {k: float(weights.get(k, w)) for k, (w, _, _) in self.TERMS.items()}
        self.target = None

    def _start(self, physics, pos, yaw, pitch=0.0):
        u = self.random.uniform(*self.initial_speed)
        roll, dpitch = self.random.uniform(-self.initial_tilt, self.initial_tilt, 2)
        scenes.place_vehicle(physics, pos, roll, pitch + dpitch, yaw, u, act={"thruster": STEADY_ROTOR * u})

    def features(self, physics):
        common = terms.common_observation(physics.hull(), physics.actuator_states()[None], np)[0]
        return {**self._error_observations(physics), "gravity": common[0:3], "velocity": common[3:6],
                "angular_velocity": common[6:9], "depth": common[9], "fins": common[10:14], "rotor_speed": common[14]}

    def _error_observations(self, physics) -> dict:  # pragma: no cover - every task defines its own
        """The task's own observations (its errors), placed first."""
        raise NotImplementedError

    def failed(self, physics) -> bool:
        return bool(terms.failed(physics.position()[None], self.region_radius)[0] or self._lost(physics))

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
        """The task's errors for evaluation (name -> float, physical units)."""
        raise NotImplementedError

    def termination(self, physics):
        return 0.0 if self.failed(physics) or self.succeeded(physics) else None

    def reward_terms(self, physics):
        shaped = self._shaping(physics)
        action = self.last_action if self.last_action is not None else np.zeros(len(self.ACTUATED))
        previous = self.previous_action if self.last_action is not None else action
        common = terms.common_shaping(physics.hull().omega, action[None], previous[None], self.span(physics),
                                      np.array([self.failed(physics)]), np)
        shaped.update((k, float(v[0])) for k, v in common.items())
        return terms.weighted(self.weights, shaped)

    def span(self, physics) -> np.ndarray:
        """The action's range, per control (rad, rad/s)."""
        if getattr(self, "_span", None) is None:
            spec = self.action_spec(physics)
            self._span = spec.maximum - spec.minimum
        return self._span

    def diverged_terms(self):
        return terms.diverged_terms(self.weights)

    def reward_bounds(self, physics=None):
        """(lowest, highest) per-step reward."""
        return (sum(self.weights[k] * lo for k, (_, lo, _) in self.TERMS.items()),
                sum(self.weights[k] * hi for k, (_, _, hi) in self.TERMS.items()))


def make_physics(target=True, path_sites=0) -> Physics:
    """The eca_a9 scene with a translucent target sphere (mocap) and ``path_sites`` path markers."""
    spec = auv_mujoco.load_spec("eca_a9")
    if target:
        body = spec.worldbody.add_body(name="target", mocap=True, pos=list(START))
        body.add_geom(name="target", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.3, 0, 0], contype=0, conaffinity=0,
                      density=0,
                      group=2, rgba=[1.0, 0.35, 0.1, 0.6])
    for k in range(path_sites):
        spec.worldbody.add_site(name=f"path{k}", size=[0.12, 0, 0], group=2, rgba=[1.0, 1.0, 1.0, 0.5])
    return Physics.from_model(wrapper.MjModel(hydro.compile_spec(spec)))
