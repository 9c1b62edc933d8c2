"""Seafloor following with the NPS AUV (paper 001): hold 10 m altitude above a curved seafloor, parallel to it.

## Description
Seafloor ``S(x) = 2 sin(0.0209 x + pi/2) - 40`` m (sea surface z = 0, z up) as a heightfield; the reference is
10 m above it with the pitch of the surface. The agent drives the stern planes (the paper's ``N_t``); the
propeller holds 1000 rpm (1.257 m/s, MSS's cruise; the paper only says "constant speed"), rudder and bow planes
stay at 0. Variants: ``paper`` (1 s control step), ``fast`` (0.1 s), ``terrain`` (1 s, a new random seafloor every
episode: the paper's mean depth plus three sines of 0.5-2.5 m amplitude and 80-400 m wavelength, seeded), and
``paper_mss`` (``paper`` on MSS's rigid-body form, the plant paper 001 was built on).

Plant: the NPS AUV in the ``standard`` rigid-body form (MuJoCo's Newton-Euler terms) in ``paper``, ``fast`` and
``terrain``; ``paper_mss`` uses MSS ``npsauv.m``'s form, whose heave Coriolis term has the other sign
(``models/nps_auv/README.md``, "Rigid-body form": a plane step pitches 11 % less and dives 14 % less there).

## Action space
| index | name | unit | range |
|---|---|---|---|
| 0 | ``stern_planes`` | rad | [-0.349066, 0.349066] (the model's ctrlrange, 20 deg) |

## Observation space (the paper's 10 values)
| name | unit | meaning |
|---|---|---|
| ``dz`` | m | ``z_ref - z`` |
| ``sin_dtheta``, ``cos_dtheta`` | - | of ``dtheta = theta_ref - theta`` |
| ``dtheta_rate`` | rad/s | ``d(dtheta)/dt`` |
| ``sin_theta_ref``, ``cos_theta_ref`` | - | of the reference pitch |
| ``w`` | m/s | heave |
| ``q`` | rad/s | pitch rate |
| ``sin_theta``, ``cos_theta`` | - | of the pitch |

Pitch is bow-up positive; ``w`` and ``q`` are in Fossen's FRD sign (w down, q bow-up) as the paper's MSS plant.

## Rewards (paper)
``-(c1 dz^2 + c2 dtheta^2 + c3 q^2 + c4 (N_t - N_{t-1})^2) + A + P + B``, one ``info`` term (``reward/<term>``)
each:

| term | value |
|---|---|
| ``altitude`` | ``-c1 dz^2`` |
| ``pitch`` | ``-c2 dtheta^2`` |
| ``pitch_rate`` | ``-c3 q^2`` |
| ``control_change`` | ``-c4 (N_t - N_{t-1})^2`` |
| ``altitude_bonus`` (A) | 1 when ``dz^2 <= 0.01`` |
| ``pitch_bonus`` (P) | 1 when ``dtheta^2 <= 0.00524`` |
| ``crash`` (B) | -10000 on hitting the seafloor or breaking the surface, or on a diverged step (all else 0) |

The paper leaves ``c1..c4`` open ("derived empirically") and names the third term ``p``; in its 3-DOF longitudinal
simulation the only rate is pitch, so we read it as ``q``. Defaults ``c = (1, 10, 10, 10)`` weigh 1 m of altitude
error like 0.32 rad of pitch error, a 0.32 rad/s pitch rate or a 0.32 rad plane jump (how ``c1`` was chosen:
``docs/tuning.md``). Per-step reward lies in ``[-10000 - R_pen, 2]`` with ``R_pen = c1 32^2 + c2 pi^2 + c3
q_max^2 + c4 (2 delta_max)^2`` (|dz| <= 32 m before a termination, |q| <= 1 rad/s).

## Starting state
At x = 0, ``S(0) + 10`` m plus a uniform offset of ``+-depth_offset`` (2 m), pitched along the surface plus a
uniform ``+-pitch_offset`` (5 deg), moving ahead at 1.2566 m/s with the propeller at cruise.

## Episode end
A crash (the hull, radius 0.644 m, touches the seafloor or breaks the surface) or the time limit, 600 s.
Success criterion (ours, :func:`paper001_criterion`, :meth:`SeafloorFollowing.criterion`): within 0.1 m and 4 deg
of the reference (the paper's bonus bands) for at least 90 % of the last 300 s; a crashed episode scores 0.

## Arguments
``tasks.load("seafloor_following", variant, task_kwargs)``: ``time_limit`` (s), ``random`` (seed), ``c`` (c1..c4),
``depth_offset`` (m), ``pitch_offset`` (rad), ``terrain`` (a random seafloor per episode).

## Version history
- v0 (``auv_mujoco/SeafloorFollowing-v0``, ``SeafloorFollowingFast-v0``, ``SeafloorFollowingTerrain-v0``): initial
  release; ``SeafloorFollowingMSS-v0`` (``paper_mss``) added with the MSS rigid-body form.
"""

from __future__ import annotations

import math

import numpy as np
from dm_control.mujoco import wrapper

from auv_mujoco import hydro
from auv_mujoco.tasks import base, environment, scenes
from auv_mujoco.tasks.hull import Hull  # noqa: F401 - named here too
from auv_mujoco.tasks.seafloor_following import terms
from auv_mujoco.tasks.seafloor_following.terms import (  # noqa: F401 - the task's constants, named here too
    ALTITUDE,
    CRASH,
    CRITERION_DZ,
    CRITERION_FRACTION,
    CRITERION_PITCH,
    CRITERION_WINDOW_S,
    CRUISE_RPM,
    EPISODE_S,
    FIXED_CONTROLS,
    HULL_RADIUS,
    OBS_NAMES,
    SEAFLOOR_K,
    START_SPEED,
    TERMS,
    paper_seafloor,
)


def seafloor_criterion(t, altitude_error, pitch_error, window_s=CRITERION_WINDOW_S):
    """Our criterion from paper 001's bands: fraction of the last ``window_s`` within them (:func:`terms.in_bands`:
    |dz| <= 0.1 m and |dtheta| <= 4 deg)."""
    t = np.asarray(t, dtype=float)
    last = t >= t[-1] - window_s
    return float(np.mean(terms.in_bands(np.asarray(altitude_error)[last], np.asarray(pitch_error)[last])))


def paper001_criterion(t, signals) -> dict:
    """``paper001_criterion_fraction`` (:func:`seafloor_criterion` of the ``altitude_error`` and ``pitch_error``
    signals) and ``success`` (fraction >= 0.9): our criterion, built on paper 001's bonus bands (the paper's stop
    rule, a 10-episode average reward of 5950, exceeds its own maximum return of 1200); an episode ended by a crash
    scores 0. ``{}`` for an empty episode or one without those signals."""
    if "altitude_error" in signals and "pitch_error" in signals and len(t):
        crashed = bool(np.any(np.asarray(signals.get("crash", [0.0])) > 0))
        fraction = 0.0 if crashed else seafloor_criterion(t, signals["altitude_error"], signals["pitch_error"])
        return {"paper001_criterion_fraction": fraction, "success": fraction >= CRITERION_FRACTION}
    return {}


class RandomTerrain:
    """Smooth procedural seafloor per episode: the paper's mean depth plus three random sines (seeded)."""

    def __init__(self, random):
        self.amp = random.uniform(0.5, 2.5, 3)  # m
        self.k = 2 * math.pi / random.uniform(80.0, 400.0, 3)  # rad/m: wavelengths 80-400 m
        self.phase = random.uniform(0, 2 * math.pi, 3)

    def __call__(self, x):
        return terms.sines_seafloor(np.asarray(x, dtype=float), self.amp, self.k, self.phase, np)


def _paper_seafloor(x):
    return paper_seafloor(x, np)


class Physics(base.AUVPhysics):
    """NPS AUV over a heightfield seafloor, with the seafloor function kept for exact references."""

    seafloor = staticmethod(_paper_seafloor)

    def altitude(self) -> float:
        x, _, z = self.position()
        return z - float(self.seafloor(x)[0])


def _one(values) -> dict:
    """Terms or signals of one world as floats."""
    return {k: float(v[0]) for k, v in values.items()}


class SeafloorFollowing(base.AUVTask):
    """Paper 001's task; its MDP is :mod:`~auv_mujoco.tasks.seafloor_following.terms`, called here on one world.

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
        return dict(FIXED_CONTROLS)

    def initialize_episode(self, physics):
        if self.terrain:
            physics.seafloor = RandomTerrain(self.random)
            scenes.set_heightfield(physics, "seafloor", physics.seafloor)
        z0, pitch0 = terms.start_pose(physics.seafloor, self.random.uniform(-self.depth_offset, self.depth_offset),
                                      self.random.uniform(-self.pitch_offset, self.pitch_offset))
        scenes.place_vehicle(physics, (0.0, 0.0, float(z0)), pitch=pitch0, speed=START_SPEED,
                             act={"propeller": CRUISE_RPM})
        super().initialize_episode(physics)

    def features(self, physics):
        return dict(zip(OBS_NAMES, terms.observation(physics.hull(), physics.seafloor, np)[0]))

    def reward_terms(self, physics):
        hull = physics.hull()
        dz, dtheta, _, _ = terms.errors(hull, physics.seafloor, np)
        n = self.last_action[:1] if self.last_action is not None else np.zeros(1)
        n_prev = self.previous_action[:1] if self.previous_action is not None else n
        return _one(terms.reward_terms(dz, dtheta, hull.omega[:, 1], n, n_prev, self.c,
                                       terms.crashed(hull, physics.seafloor)))

    def diverged_terms(self):
        return terms.diverged_terms()

    def signals(self, physics):
        hull = physics.hull()
        dz, dtheta, _, _ = terms.errors(hull, physics.seafloor, np)
        return _one({"altitude_error": dz, "pitch_error": dtheta,
                     "crash": terms.crashed(hull, physics.seafloor) * 1.0})

    def criterion(self, t, signals):
        """Paper 001's: :func:`paper001_criterion`."""
        return paper001_criterion(t, signals)

    def reward_bounds(self, physics):
        c1, c2, c3, c4 = self.c
        dmax = float(physics.model.actuator_ctrlrange[self._ids(physics)[0], 1])
        return CRASH - (c1 * 32.0**2 + c2 * math.pi**2 + c3 * 1.0 + c4 * (2 * dmax) ** 2), 2.0

    def termination(self, physics):
        return 0.0 if terms.crashed(physics.hull(), physics.seafloor)[0] else None


# -- factories (named in tasks/registry.py) ----------------------------------------------------------------------------


def _physics(terrain: bool, rigid_body_form: str = "standard") -> Physics:
    model = hydro.compile_spec(scenes.seafloor_spec("nps_auv", z_range=(-50.0, -30.0),
                                                    rigid_body_form=rigid_body_form))
    physics = Physics.from_model(wrapper.MjModel(model))
    if not terrain:
        scenes.set_heightfield(physics, "seafloor", _paper_seafloor)
    return physics


def paper(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """Paper 001: 600 s episodes at a 1 s control step."""
    task = SeafloorFollowing(random=random, **task_kwargs)
    return environment.make_environment(_physics(False), task, time_limit, 1.0, environment_kwargs)


def fast(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """The paper's task at a 0.1 s control step."""
    task = SeafloorFollowing(random=random, **task_kwargs)
    return environment.make_environment(_physics(False), task, time_limit, 0.1, environment_kwargs)


def paper_mss(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """Paper 001 on MSS's rigid-body form (the plant the paper used): 600 s episodes at a 1 s control step."""
    task = SeafloorFollowing(random=random, **task_kwargs)
    return environment.make_environment(_physics(False, "mss"), task, time_limit, 1.0, environment_kwargs)


def terrain(time_limit=EPISODE_S, random=None, environment_kwargs=None, **task_kwargs):
    """A new random seafloor every episode (seeded), 1 s control step: generalisation."""
    task = SeafloorFollowing(random=random, terrain=True, **task_kwargs)
    return environment.make_environment(_physics(True), task, time_limit, 1.0, environment_kwargs)
