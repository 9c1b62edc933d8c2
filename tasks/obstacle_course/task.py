"""3-D obstacle course with the ECA A9 and a multibeam sonar (paper 002: PPO path planning among spheres).

## Description
Reach a target 400 m away through a field of spheres, seen by a 15 x 15 bow sonar, in an ocean current. World z up
(surface z = 0), body FLU, angles in rad unless stated. The scene (:mod:`auv_mujoco.tasks.obstacle_course.scene`):
``n_obstacles`` fixed spheres (10, Table VI) of radius uniform in ``radius`` (2-8 m, 1-4 hull lengths) centred on
the start-target segment (uniform along it) plus a lateral offset uniform in a disc of radius ``spread`` (15 m, so a
few of them block the straight line); each keeps ``gap`` (3 m) to the others, ``start_clearance`` (20 m, half the
sonar range) to the start, ``target_radius + target_clearance`` (5 + 5 m) to the target and stays submerged; a
candidate is redrawn up to ``max_attempts`` times. Variants: ``paper``, ``dense`` (30 spheres), ``current``.

## Action space (Table IV)
| index | name | unit | range |
|---|---|---|---|
| 0 | ``thrust`` | N | [0, 32] (``thrust_max``) |
| 1 | ``rudder`` | rad | [-30, 30] deg (``fin_max``, Table VI); > 0 turns the bow to port (r > 0) |
| 2 | ``elevator`` | rad | [-30, 30] deg (``fin_max``); > 0 pitches the bow up |

Rudder and elevator go through the X-tail mix (:func:`auv_mujoco.vehicles.eca_fins`) and every fin is clipped to
+-30 deg; the thrust sets the rotor speed (``T = k w|w|``). Deviation: the paper's 0-14 N cannot reach its 2 m/s
maximum speed on this plant (surge damping 8|u|u N: 14 N gives 1.32 m/s); 32 N (808 rad/s) gives exactly 2.0 m/s.

## Observation space (Table III, 72 values)
| name | size | unit | meaning |
|---|---|---|---|
| ``velocity`` | 3 | m/s | (u, v, w), body FLU, relative to the water |
| ``angular_velocity`` | 3 | rad/s | (p, q, r), body FLU |
| ``angle_errors`` | 2 | rad | target azimuth - yaw (+ = target to port), target elevation - pitch (+ = above the bow) |
| ``sonar`` | 8 x 8 | - | the 15 x 15 range image normalised (Eq. 5, 1 = touching), max-pooled |

The velocities are relative to the water: no seafloor is in DVL range, so a DVL tracks the water.

A sonar cell whose beams echo nothing within range reads exactly 0 (Eq. 5: nothing within ``max_range``), with or
without sonar noise (a miss has no range to perturb; noise on it would invent echoes), so cells that never see a
sphere stay constant along an episode. dm_control's check for constant observation elements finds them: over its 2
random episodes (seed 0, up to 1000 steps) 33 (``paper``), 22 (``dense``) and 30 (``current``) of the 64 cells,
mostly the lower rows and the outer columns, which look away from the spheres laid along the course. They are
excluded from that check as misses (each such element must be 0), not as dead cells: each cell sees a sphere
that fills its beams.

## Rewards (Eqs. 6-10, Table VI)
| term | value |
|---|---|
| ``obstacle`` | ``r1 sum(w R')`` over the 225 beams (Eq. 7 weights), ``r1`` = -0.5 |
| ``speed`` | ``r2 min(|v - v_cruise| / v_max, 1)``, ``r2`` = -0.08, ``v`` the speed through the water |
| ``distance`` | ``r3 clip((d_last - d_new) / (v_cruise dt), -1, 1)``, ``r3`` = 1 |
| ``target`` | +100 on reaching the target (CO within ``target_radius``) |
| ``collision`` | -100 on touching a sphere, or when the simulation diverges (every other term 0) |

The speed clip, only active above 3.5 m/s, bounds the term. Progress *toward* the target is positive (the paper's
``d_new - d_last`` would reward moving away). The hull is a capsule of radius 0.115 m around the axis +-0.875 m,
which contains the 1.98 m hull ellipsoid; the fin tips, up to 9 cm outside it, are neglected. ``info`` holds every
term as ``reward/<term>``.

## Starting state
At ``(0, 0, -50)`` m, level, at the cruise speed 1.5 m/s (``v_cruise``) through the water with the propeller
already at cruise, heading toward the target's azimuth plus a uniform offset of up to ``heading_offset`` (default
30 deg, so the agent must turn onto the line first). The target lies ``target_distance`` (400 m, Table VI) away,
azimuth uniform, elevation uniform in ``+-target_elevation`` (0.1 rad: target depth 10-90 m).

Ocean current (paper: speed and direction normally distributed, redrawn each reset): per episode a horizontal mean of
speed ~ N(``current_speed``, ``current_speed_std``) (clipped at 0) and world azimuth ~ N(0, pi/2) (the course is
uniform, so every relative direction occurs), plus a horizontal Gauss-Markov part (``current_sigma``, ``current_mu``
= 0.05 1/s: a 20 s correlation time). Paper: 0.2 +- 0.05 m/s, sigma 0.05 m/s; ``current`` variant: 0.5 +- 0.1 m/s,
sigma 0.2 m/s (a third of the cruise speed). Layout, target, current and sonar noise all come from ``self.random``.

## Episode end
The target reached, a collision, a return below ``min_reward`` (-500), a distance beyond ``max_distance`` (default
target distance + 100 m) or the time limit, 400 s (the paper's 4000-step limit, Fig. 8).

## Arguments
``tasks.load("obstacle_course", variant, task_kwargs)``: ``time_limit`` (s), ``random`` (seed), ``n_obstacles``,
``sonar`` (a :class:`~auv_mujoco.sensors.Multibeam` or a mapping of its fields) and the :class:`ObstacleCourse`
keyword arguments named above (``target_distance``, ``target_elevation``, ``heading_offset``, ``radius``,
``spread``, ``gap``, ``start_clearance``, ``target_radius``, ``target_clearance``, ``max_distance``, ``min_reward``,
``r1``, ``r2``, ``r3``, ``v_cruise``, ``v_max``, ``dt`` (control step, 0.1 s), ``thrust_max``, ``fin_max``,
``current_speed``, ``current_speed_std``, ``current_sigma``, ``current_mu``, ``max_attempts``).

## Version history
- v0 (``auv_mujoco/ObstacleCourse-v0``, ``ObstacleCourseDense-v0``, ``ObstacleCourseCurrent-v0``): initial release.
"""

from __future__ import annotations

import math

import numpy as np
from dm_env import specs

from auv_mujoco.hydro import OceanCurrent
from auv_mujoco.sensors import echo, pooled_size, processing
from auv_mujoco.tasks import base, environment, scenes
from auv_mujoco.tasks.obstacle_course import terms
from auv_mujoco.tasks.obstacle_course.scene import START, Physics, beam_weights, layout_obstacles, make_physics
from auv_mujoco.tasks.obstacle_course.terms import COLLISION, EPISODE_S, FIN_MAX, TARGET, TERMS  # noqa: F401
from auv_mujoco.vehicles import eca_fins

__all__ = ["paper", "dense", "current", "ObstacleCourse", "Physics", "layout_obstacles", "START",
           "EPISODE_S", "FIN_MAX"]


class ObstacleCourse(base.AUVTask):
    """Paper 002's path-planning task; every constant is documented in the module docstring."""

    ACTUATED = ("fin0", "fin1", "fin2", "fin3", "thruster")
    OBS_BOUNDS = {"velocity": (-4.0, 4.0), "angular_velocity": (-math.pi, math.pi),
                  "angle_errors": (-math.pi, math.pi), "sonar": (0.0, 1.0), "imaging": (0.0, math.inf)}
    #: Observations that can stay constant over a random rollout: sonar cells that see nothing read 0 (a miss).
    SPARSE_OBSERVATIONS = ("sonar", "imaging")

    def __init__(self, target_distance=400.0, target_elevation=0.1, heading_offset=math.pi / 6, radius=(2.0, 8.0),
                 spread=15.0, gap=3.0, start_clearance=20.0, target_radius=5.0, target_clearance=5.0,
                 max_distance=None, min_reward=-500.0, r1=-0.5, r2=-0.08, r3=1.0, v_cruise=1.5, v_max=2.0, dt=0.1,
                 thrust_max=32.0, fin_max=FIN_MAX, current_speed=0.2, current_speed_std=0.05,
                 current_sigma=0.05, current_mu=0.05, max_attempts=1000, random=None):
        super().__init__(random=random)
        self.target_distance, self.target_elevation = target_distance, target_elevation
        self.heading_offset, self.target_radius = heading_offset, target_radius
        self.layout = dict(radius=radius, spread=spread, gap=gap, start_clearance=start_clearance,
                           target_keepout=target_radius + target_clearance, max_attempts=max_attempts)
        self.max_distance = target_distance + 100.0 if max_distance is None else max_distance
        self.min_reward, self.r1, self.r2, self.r3 = min_reward, r1, r2, r3
        self.v_cruise, self.v_max, self.dt = v_cruise, v_max, dt
        self.thrust_max, self.fin_max = thrust_max, fin_max
        #: per-episode current: mean speed (m/s) and its std, Gauss-Markov sigma (m/s) and mu (1/s)
        self.current_distribution = (current_speed, current_speed_std, current_sigma, current_mu)

    # -- actions: thrust (N), rudder (rad, + bow to port), elevator (rad, + bow up) -----------------------------
    def action_spec(self, physics):
        return specs.BoundedArray((3,), float, [0.0, -self.fin_max, -self.fin_max],
                                  [self.thrust_max, self.fin_max, self.fin_max], name="thrust\trudder\televator")

    def map_action(self, action, physics):
        thrust, rudder, elevator = action
        fins = np.clip(eca_fins(0.0, -elevator, rudder), -self.fin_max, self.fin_max)  # + pitch mix = bow down
        return np.append(fins, math.sqrt(thrust / self._k_rotor))  # T = k w|w|, w >= 0

    # -- episodes ---------------------------------------------------------------------------------------------
    def initialize_episode(self, physics):
        rnd = self.random
        self._k_rotor = physics.hydro.plant.rotor_constant  # N s^2: T = k w|w|
        self._w = beam_weights(physics)
        az, el = rnd.uniform(-math.pi, math.pi), rnd.uniform(-self.target_elevation, self.target_elevation)
        start = np.array(START)
        target = start + self.target_distance * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                                                          math.sin(el)])
        physics.set_obstacles(*layout_obstacles(rnd, len(physics.obstacle_ids), start, target, **self.layout))
        physics.set_target(target, self.target_radius)
        speed, speed_std, sigma, mu = self.current_distribution
        c_speed, c_dir = max(0.0, rnd.normal(speed, speed_std)), rnd.normal(0.0, math.pi / 2)
        current_rng, self._sonar_rng = (np.random.default_rng(rnd.randint(2**31)) for _ in range(2))
        # Physics.reset's mj_forward has already set the plugin's clock back to t = 0: the new current's Gauss-Markov
        # state is drawn once, here, however long the previous episode ran.
        physics.hydro.current = OceanCurrent(mean=(c_speed * math.cos(c_dir), c_speed * math.sin(c_dir), 0.0),
                                             sigma=(sigma, sigma, 0.0), mu=mu, rng=current_rng)
        yaw = az + rnd.uniform(-self.heading_offset, self.heading_offset)
        w0 = math.sqrt(8.0 * self.v_cruise**2 / self._k_rotor)  # steady rotor speed: thrust = surge damping 8|u|u
        scenes.place_vehicle(physics, start, yaw=yaw, speed=self.v_cruise, act={"thruster": w0},
                             drift=physics.hydro.current.velocity)  # cruise through the water: a steady start
        self.episode_return, self._d_now = 0.0, physics.target_distance()
        super().initialize_episode(physics)  # dm_control's calls after_step: the first scan

    def after_step(self, physics):
        """Sense once per control step (call it after constructing a state): sonar, target distance, clearance."""
        if physics.diverged:  # non-finite state: keep the last readings, the episode is ending
            return
        self._d_last, self._d_now = self._d_now, physics.target_distance()
        self._clearance = physics.clearance()
        self._normalised = sense(physics.sonar, physics.data.sensordata[None], [self._sonar_rng])[0]
        if physics.imaging is not None:  # drawn after the multibeam's scan, from the same generator
            self._image = physics.imaging.image(physics.data.ptr, self._sonar_rng)

    def observation_spec(self, physics):
        """Known before the first reset (the sonar image is sensed in episodes only)."""
        shapes = dict(velocity=(3,), angular_velocity=(3,), angle_errors=(2,),
                      sonar=tuple(pooled_size(n) for n in physics.sonar.shape))
        if physics.imaging is not None:
            shapes["imaging"] = physics.imaging.shape
        return {k: specs.Array(v, np.float64, name=k) for k, v in shapes.items()}

    @staticmethod
    def angle_errors(physics):
        """(target azimuth - yaw, target elevation - pitch), rad: + = target to port, above the bow."""
        e_h, e_v = terms.angle_errors(physics.position()[None], physics.rotation()[None], physics.target()[None], np)
        return float(e_h[0]), float(e_v[0])

    def _nu_r(self, physics):
        d, dof = physics.data, physics.hydro.dof
        current = np.asarray(physics.hydro.current.velocity)[None]
        return terms.relative_velocity(physics.rotation()[None], d.qvel[None, dof:dof + 3], current)

    def features(self, physics):
        nu_r = self._nu_r(physics)
        omega = physics.data.qvel[physics.hydro.dof + 3:physics.hydro.dof + 6]
        out = {"velocity": nu_r[0], "angular_velocity": omega.copy(), "angle_errors": self.angle_errors(physics),
               "sonar": processing.pooled(self._normalised, np)}
        if physics.imaging is not None:
            out["imaging"] = self._image.copy()
        return out

    def signals(self, physics):
        """Distance to the target and hull clearance to the nearest sphere (m), angle errors (rad), and the flags
        ``success`` (target reached) and ``collision``."""
        e_h, e_v = self.angle_errors(physics)
        return {"target_distance": self._d_now, "clearance": self._clearance, "heading_error": e_h,
                "elevation_error": e_v, "success": float(self._d_now <= self.target_radius),
                "collision": float(self._clearance <= 0.0)}

    # -- reward and termination -------------------------------------------------------------------------------
    def reward_terms(self, physics):
        speed = np.linalg.norm(self._nu_r(physics), axis=-1)
        one = terms.reward_terms(self, self._w, self._normalised[None], speed, np.array([self._d_last]),
                                 np.array([self._d_now]), np.array([self._clearance]), np)
        return {k: float(v[0]) for k, v in one.items()}

    def diverged_terms(self):
        return terms.diverged_terms()

    def get_reward(self, physics):
        reward = super().get_reward(physics)
        self.episode_return += reward
        return reward

    def reward_bounds(self, physics):
        """Per-step bounds; the +100 and -100 terms exclude each other (no sphere reaches into the target zone)."""
        w = float(beam_weights(physics).sum())
        lo = min(0.0, self.r1) * w + min(0.0, self.r2) - abs(self.r3) + COLLISION
        return lo, max(0.0, self.r1) * w + max(0.0, self.r2) + abs(self.r3) + TARGET

    def termination(self, physics):
        done = terms.ended(self, np.array([self._d_now]), np.array([self._clearance]),
                           np.array([self.episode_return]))[0]
        return 0.0 if done else None


def sense(sonar, sensordata, rngs):
    """The normalised range images (N, V, H) of the worlds' ``sensordata`` (N, nsensordata): each beam's nearest echo,
    through the sonar's echo model (:mod:`auv_mujoco.sensors.echo`) on draws from the world's generator of ``rngs``
    where the sonar has noise, then Eq. 5."""
    s = sonar.sonar
    e = sonar.echoes(sensordata)
    ranges = e.ranges
    if echo.is_noisy(s):
        ranges = echo.apply(s, e, echo.stack([echo.draw(s, rng, sonar.shape) for rng in rngs]))
    return processing.normalised(ranges, s.max_range)


# -- factories (named in tasks/registry.py) ----------------------------------------------------------------------------


def _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs):
    imaging = task_kwargs.pop("imaging", None)
    task = ObstacleCourse(random=random, **task_kwargs)
    return environment.make_environment(make_physics(n_obstacles, sonar, imaging), task, time_limit, task.dt,
                                        environment_kwargs)


def paper(time_limit=EPISODE_S, random=None, environment_kwargs=None, n_obstacles=10, sonar=None, **task_kwargs):
    """Paper 002: 10 spheres, 400 m, weak current, 0.1 s control step. ``sonar``: a :class:`Multibeam`, a preset's
    name (``"typical"``) or a mapping of its fields (e.g. ``{"cone_rays": 7}``); ``imaging=True`` (or a mapping of
    :class:`~auv_mujoco.sensors.imaging.ImagingSonar` fields) adds the imaging sonar's frame to the observation."""
    return _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs)


def dense(time_limit=EPISODE_S, random=None, environment_kwargs=None, n_obstacles=30, sonar=None, **task_kwargs):
    """The paper's course with 30 spheres."""
    return _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs)


def current(time_limit=EPISODE_S, random=None, environment_kwargs=None, n_obstacles=10, sonar=None, **task_kwargs):
    """The paper's course in a strong Gauss-Markov current: 0.5 +- 0.1 m/s mean, sigma 0.2 m/s, 20 s correlation."""
    task_kwargs = dict(dict(current_speed=0.5, current_speed_std=0.1, current_sigma=0.2, current_mu=0.05),
                       **task_kwargs)
    return _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs)
