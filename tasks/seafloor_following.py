"""Seafloor following with the NPS AUV (paper 001): hold 10 m altitude above a curved seafloor, parallel to it.

Seafloor ``S(x) = 2 sin(0.0209 x + pi/2) - 40`` m (sea surface z = 0, z up) as a heightfield; the reference is
10 m above it with the pitch of the surface. The agent drives the stern planes (the paper's ``N_t``); the
propeller holds 1000 rpm (1.257 m/s, MSS's cruise; the paper only says "constant speed").

Observation (the paper's 10 values): ``dz = z_ref - z``, ``sin/cos dtheta`` (``dtheta = theta_ref - theta``),
``d(dtheta)/dt``, ``sin/cos theta_ref``, heave ``w``, pitch rate ``q``, ``sin/cos theta``; pitch bow-up positive,
``w`` and ``q`` in Fossen's FRD sign (w down, q bow-up) as the paper's MSS plant.

Reward (paper): ``-(c1 dz^2 + c2 dtheta^2 + c3 q^2 + c4 (N_t - N_{t-1})^2) + A + P + B``, ``A = 1`` when ``dz^2 <=
0.01``, ``P = 1`` when ``dtheta^2 <= 0.00524``, ``B = -10000`` and the episode ends on hitting the seafloor or
breaking the surface (the hull, radius 0.644 m, touches either). The paper leaves ``c1..c4`` open ("derived
empirically") and names the third term ``p``; in its 3-DOF longitudinal simulation the only rate is pitch, so we
read it as ``q``. Defaults ``c = (1, 10, 10, 10)`` weigh 1 m of altitude error like 0.32 rad of pitch error, a 0.32
rad/s pitch rate or a 0.32 rad plane jump; all are keyword arguments. Measured with DDPG (``paper001-ddpg``,
10-20 minute runs): with ``c1 = 0.1`` the agent learns to hold the surface's pitch and keeps a 1.2 m altitude
offset (there the altitude term costs 0.14 per step, a seventh of the pitch bonus); with ``c1 = 5`` or ``10`` the
training returns stayed at -1e4 to -1e6 per episode under the paper's exploration noise and the evaluations did
not improve; ``c1 = 1`` learned to track both (experiments/policies/paper001-ddpg-100-50-25-fast-s3). Per-step
reward lies in ``[-10000 - R_pen, 2]`` with ``R_pen = c1 32^2 + c2 pi^2 + c3 q_max^2 + c4 (2 delta_max)^2``
(|dz| <= 32 m before a termination, |q| <= 1 rad/s).
"""

from __future__ import annotations

import math

import numpy as np
from dm_control.mujoco import wrapper
from dm_control.utils import containers

from auv_mujoco.tasks import base, scenes

ALTITUDE = 10.0  # m
HULL_RADIUS = 0.6444  # m: the hull touches the seafloor (or breaks the surface) at this distance of CO
CRUISE_RPM = 1000.0
EPISODE_S = 600.0


def paper_seafloor(x):
    """``(S(x), dS/dx)`` of paper 001's seafloor."""
    return 2.0 * math.sin(0.0209 * x + math.pi / 2) - 40.0, 2.0 * 0.0209 * math.cos(0.0209 * x + math.pi / 2)


class RandomTerrain:
    """Smooth procedural seafloor per episode: the paper's mean depth plus three random sines (seeded)."""

    def __init__(self, random):
        self.amp = random.uniform(0.5, 2.5, 3)  # m
        self.k = 2 * math.pi / random.uniform(80.0, 400.0, 3)  # rad/m: wavelengths 80-400 m
        self.phase = random.uniform(0, 2 * math.pi, 3)

    def __call__(self, x):
        s = -40.0 + float(np.sum(self.amp * np.sin(self.k * x + self.phase)))
        return s, float(np.sum(self.amp * self.k * np.cos(self.k * x + self.phase)))


class Physics(base.AUVPhysics):
    """NPS AUV over a heightfield seafloor, with the seafloor function kept for exact references."""

    seafloor = staticmethod(paper_seafloor)

    def altitude_error(self) -> float:
        x, _, z = self.position()
        return self.seafloor(x)[0] + ALTITUDE - z

    def reference_pitch(self) -> float:
        return math.atan(self.seafloor(self.position()[0])[1])

    def altitude(self) -> float:
        x, _, z = self.position()
        return z - self.seafloor(x)[0]


class SeafloorFollowing(base.AUVTask):
    """Paper 001's task; see the module docstring for every constant.

    ``depth_offset`` (m) and ``pitch_offset`` (rad, default 5 deg): half-widths of the uniform initial offsets.
    """

    ACTUATED = ("stern_planes",)
    OBS_BOUNDS = {"dz": (-50.0, 50.0), "dtheta_rate": (-3.0, 3.0), "w": (-5.0, 5.0), "q": (-3.0, 3.0),
                  **{k: (-1.0, 1.0) for k in ("sin_dtheta", "cos_dtheta", "sin_theta_ref", "cos_theta_ref",
                                              "sin_theta", "cos_theta")}}

    def __init__(self, c=(1.0, 10.0, 10.0, 10.0), depth_offset=2.0, pitch_offset=0.0872665,
                 terrain=False, random=None):
        super().__init__(random=random)
        self.c = tuple(float(v) for v in c)
        self.depth_offset, self.pitch_offset, self.terrain = depth_offset, pitch_offset, terrain

    def fixed_controls(self, physics):
        return {"propeller": CRUISE_RPM, "rudder": 0.0, "bow_plane_port": 0.0, "bow_plane_starboard": 0.0}

    def initialize_episode(self, physics):
        if self.terrain:
            physics.seafloor = RandomTerrain(self.random)
            scenes.set_heightfield(physics, "seafloor", physics.seafloor)
        s, slope = physics.seafloor(0.0)
        z0 = s + ALTITUDE + self.random.uniform(-self.depth_offset, self.depth_offset)
        pitch0 = math.atan(slope) + self.random.uniform(-self.pitch_offset, self.pitch_offset)
        scenes.place_vehicle(physics, (0.0, 0.0, z0), pitch=pitch0, speed=1.2566,
                             act={"propeller": CRUISE_RPM})
        self._prev_dtheta = None
        super().initialize_episode(physics)

    def _errors(self, physics):
        _, theta, _ = physics.euler()
        theta_ref = physics.reference_pitch()
        return physics.altitude_error(), base.wrap_angle(theta_ref - theta), theta, theta_ref

    def features(self, physics):
        dz, dtheta, theta, theta_ref = self._errors(physics)
        nu = physics.body_velocity()
        q_up = -nu[4]  # FLU q is about port: bow-up rate is -q
        # d(dtheta)/dt = dtheta_ref/dt - q_up; the reference changes as the vehicle moves along the slope.
        x = physics.position()[0]
        u_x = physics.data.qvel[physics.hydro.dof]
        dref = (math.atan(physics.seafloor(x + 0.5)[1]) - math.atan(physics.seafloor(x - 0.5)[1])) * u_x
        return {"dz": dz, "sin_dtheta": math.sin(dtheta), "cos_dtheta": math.cos(dtheta),
                "dtheta_rate": dref - q_up, "sin_theta_ref": math.sin(theta_ref), "cos_theta_ref": math.cos(theta_ref),
                "w": -nu[2], "q": q_up, "sin_theta": math.sin(theta), "cos_theta": math.cos(theta)}

    def reward_terms(self, physics):
        dz, dtheta, _, _ = self._errors(physics)
        q = physics.body_velocity()[4]
        n = self.last_action[0] if self.last_action is not None else 0.0
        n_prev = self.previous_action[0] if self.previous_action is not None else n
        c1, c2, c3, c4 = self.c
        return {"altitude": -c1 * dz * dz, "pitch": -c2 * dtheta * dtheta, "pitch_rate": -c3 * q * q,
                "control_change": -c4 * (n - n_prev) ** 2,
                "altitude_bonus": 1.0 if dz * dz <= 0.01 else 0.0,
                "pitch_bonus": 1.0 if dtheta * dtheta <= 0.00524 else 0.0,
                "crash": -10000.0 if self._crashed(physics) else 0.0}

    def signals(self, physics):
        dz, dtheta, _, _ = self._errors(physics)
        return {"altitude_error": dz, "pitch_error": dtheta, "crash": float(self._crashed(physics))}

    def reward_bounds(self, physics):
        c1, c2, c3, c4 = self.c
        dmax = float(physics.model.actuator_ctrlrange[self._ids(physics)[0], 1])
        return -10000.0 - (c1 * 32.0**2 + c2 * math.pi**2 + c3 * 1.0 + c4 * (2 * dmax) ** 2), 2.0

    def _crashed(self, physics):
        return physics.altitude() <= HULL_RADIUS or physics.position()[2] >= -HULL_RADIUS

    def termination(self, physics):
        return 0.0 if self._crashed(physics) else None


# -- factories ------------------------------------------------------------------------------------------
SUITE = containers.TaggedTasks()


def _physics(terrain: bool) -> Physics:
    model = scenes.seafloor_spec("nps_auv", z_range=(-50.0, -30.0)).compile()
    physics = Physics.from_model(wrapper.MjModel(model))
    if not terrain:
        scenes.set_heightfield(physics, "seafloor", paper_seafloor)
    return physics


@SUITE.add("paper")
def paper(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """Paper 001: 600 s episodes at a 1 s control step."""
    task = SeafloorFollowing(random=random, **task_kwargs)
    return base.make_environment(_physics(False), task, time_limit, 1.0, environment_kwargs)


@SUITE.add("fast")
def fast(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """The paper's task at a 0.1 s control step."""
    task = SeafloorFollowing(random=random, **task_kwargs)
    return base.make_environment(_physics(False), task, time_limit, 0.1, environment_kwargs)


@SUITE.add("terrain")
def terrain(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """A new random seafloor every episode (seeded), 1 s control step: generalisation."""
    task = SeafloorFollowing(random=random, terrain=True, **task_kwargs)
    return base.make_environment(_physics(True), task, time_limit, 1.0, environment_kwargs)
