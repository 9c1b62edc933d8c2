"""3-D obstacle course with the ECA A9 and a multibeam sonar (paper 002: PPO path planning among spheres).

World z up (surface z = 0), body FLU, angles in rad unless stated. The vehicle starts at ``(0, 0, -50)`` m, level,
at the cruise speed 1.5 m/s with the propeller already at cruise, heading toward the target's azimuth plus a
uniform offset of up to ``heading_offset`` (default 30 deg, so the agent must turn onto the line first). The
target lies ``target_distance`` (400 m, Table VI) away, azimuth uniform, elevation uniform in
``+-target_elevation`` (0.1 rad: target depth 10-90 m). ``n_obstacles`` fixed spheres (10, Table VI) of radius
uniform in ``radius`` (2-8 m, 1-4 hull lengths) are centred on the start-target segment (uniform along it) plus a
lateral offset uniform in a disc of radius ``spread`` (15 m, so a few of them block the straight line); each keeps
``gap`` (3 m) to the others, ``start_clearance`` (20 m, half the sonar range) to the start, ``target_radius +
target_clearance`` (5 + 5 m) to the target and stays submerged; a candidate is redrawn up to ``max_attempts`` times.

Actions (Table IV): thrust in [0, 32] N, rudder and elevator in +-30 deg (Table VI). Deviation: the paper's 0-14 N
cannot reach its 2 m/s maximum speed on this plant (surge damping 8|u|u N: 14 N gives 1.32 m/s); 32 N (808 rad/s)
gives exactly 2.0 m/s. ``rudder > 0`` turns the bow to port (r > 0), ``elevator > 0`` pitches it up; both go
through the X-tail mix (:func:`auv_mujoco.validation.eca_fins`) and every fin is clipped to +-30 deg.

Observation (Table III): ``velocity`` (u, v, w) and ``angular_velocity`` (p, q, r), body FLU, relative to the
water (no seafloor is in DVL range, so a DVL tracks the water); ``angle_errors``: target azimuth minus yaw (+ =
target to port) and target elevation minus pitch (+ = target above the bow); ``sonar``: the 15 x 15 range image
normalised (Eq. 5, 1 = touching) and max-pooled to 8 x 8. 72 values.

Reward (Eqs. 6-10, Table VI): ``obstacle = r1 sum(w R')`` over the 225 beams (Eq. 7 weights), ``speed = r2
min(|v - v_cruise| / v_max, 1)`` (v: speed through water; the clip, only active above 3.5 m/s, bounds it),
``distance = r3 clip((d_last - d_new) / (v_cruise dt), -1, 1)``: progress *toward* the target is positive (the
paper's ``d_new - d_last`` would reward moving away); ``target = +100`` on reaching it (CO within ``target_radius``),
``collision = -100`` on touching a sphere (hull: capsule of radius 0.115 m around the axis +-0.875 m, which contains
the 1.98 m hull ellipsoid; the fin tips, up to 9 cm outside it, are neglected). The episode ends on the target,
a collision, a return below ``min_reward`` (-500), a distance beyond ``max_distance`` (default target distance +
100 m) or the time limit, 400 s (the paper's 4000-step limit, Fig. 8).

Ocean current (paper: speed and direction normally distributed, redrawn each reset): per episode a horizontal mean of
speed ~ N(``current_speed``, ``current_speed_std``) (clipped at 0) and world azimuth ~ N(0, pi/2) (the course is
uniform, so every relative direction occurs), plus a horizontal Gauss-Markov part (``current_sigma``, ``current_mu``
= 0.05 1/s: a 20 s correlation time). Paper: 0.2 +- 0.05 m/s, sigma 0.05 m/s; ``current`` variant: 0.5 +- 0.1 m/s,
sigma 0.2 m/s (a third of the cruise speed). Layout, target, current and sonar noise all come from ``self.random``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.mujoco import wrapper
from dm_control.utils import containers
from dm_env import specs

import auv_mujoco
from auv_mujoco.hydro import OceanCurrent
from auv_mujoco.sensors import (
    Multibeam,
    MultibeamReader,
    add_multibeam,
    beam_influence,
    max_pool,
    normalise,
    pooled_size,
)
from auv_mujoco.sensors.scenes import OBSTACLE_RGBA
from auv_mujoco.tasks import base, scenes
from auv_mujoco.validation import eca_fins

START = (0.0, 0.0, -50.0)  # m, world
HULL_RADIUS, HULL_HALF_AXIS = 0.115, 0.99 - 0.115  # m: capsule containing the hull ellipsoid 0.99 x 0.115
EPISODE_S = 400.0
FIN_MAX = math.radians(30.0)  # rudder, elevator and each fin (Table VI)


def layout_obstacles(random, n, start, target, radius=(2.0, 8.0), spread=15.0, gap=3.0, start_clearance=20.0,
                     target_keepout=10.0, max_attempts=1000):
    """Sphere centres (n, 3) and radii (n,) (m, world) between ``start`` and ``target``, without overlaps (see the
    module docstring). ``random``: a ``numpy.random.RandomState``. Raises ``ValueError`` when one sphere finds no
    valid place in ``max_attempts`` draws."""
    start, target = np.asarray(start, float), np.asarray(target, float)
    axis = (target - start) / np.linalg.norm(target - start)
    e1 = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    centres, radii = np.zeros((n, 3)), np.zeros(n)
    for i in range(n):
        for _ in range(max_attempts):
            r = random.uniform(*radius)
            rho, phi = spread * math.sqrt(random.uniform()), random.uniform(0.0, 2 * math.pi)
            c = start + random.uniform() * (target - start) + rho * (math.cos(phi) * e1 + math.sin(phi) * e2)
            if (np.linalg.norm(c - start) >= r + start_clearance and np.linalg.norm(c - target) >= r + target_keepout
                    and c[2] + r < 0.0 and np.all(np.linalg.norm(centres[:i] - c, axis=1) >= radii[:i] + r + gap)):
                centres[i], radii[i] = c, r
                break
        else:
            raise ValueError(f"could not place obstacle {i + 1} of {n} in {max_attempts} attempts (radius {radius} m, "
                             f"spread {spread} m, gap {gap} m): ask for fewer or smaller obstacles")
    return centres, radii


class Physics(base.AUVPhysics):
    """ECA A9 with the bow sonar, N obstacle spheres (re-laid per episode without recompiling) and a target site."""

    @classmethod
    def from_model(cls, model, current=None):
        physics = super().from_model(model, current)
        m = physics.model.ptr
        physics.obstacle_ids = np.array([g for g in range(m.ngeom) if m.geom(g).name.startswith("obstacle_")])
        physics.target_id = m.site("target").id
        physics.sonar = MultibeamReader(m)
        return physics

    def set_obstacles(self, centres, radii):
        """Move and resize the spheres; the bounding radius and box are what MuJoCo's ray culling reads."""
        m, g = self.model.ptr, self.obstacle_ids
        m.geom_pos[g], m.geom_size[g, 0], m.geom_rbound[g] = centres, radii, radii
        m.geom_aabb[g, :3], m.geom_aabb[g, 3:] = 0.0, np.asarray(radii)[:, None]

    def obstacles(self):
        g = self.obstacle_ids
        return self.model.geom_pos[g].copy(), self.model.geom_size[g, 0].copy()

    def set_target(self, pos, radius):
        self.model.site_pos[self.target_id], self.model.site_size[self.target_id, 0] = pos, radius

    def target(self):
        return self.model.site_pos[self.target_id].copy()

    def target_distance(self):
        return float(np.linalg.norm(self.target() - self.position()))

    def clearance(self):
        """Smallest distance (m) between the hull capsule and a sphere surface; <= 0 is a collision."""
        ax = self.rotation()[:, 0]
        c, r = self.obstacles()
        if r.size == 0:
            return math.inf
        rel = c - self.position()
        s = np.clip(rel @ ax, -HULL_HALF_AXIS, HULL_HALF_AXIS)
        return float(np.min(np.linalg.norm(rel - s[:, None] * ax, axis=1) - r)) - HULL_RADIUS


def _beam_weights(physics):
    """Eq. 7 weights (xi = 0.05) of the physics' sonar, the maximum angles being its half fields of view."""
    s = physics.sonar.sonar
    return beam_influence(s.azimuths, s.elevations, s.fov_horizontal / 2, s.fov_vertical / 2)


class ObstacleCourse(base.AUVTask):
    """Paper 002's path-planning task; every constant is documented in the module docstring."""

    ACTUATED = ("fin0", "fin1", "fin2", "fin3", "thruster")
    OBS_BOUNDS = {"velocity": (-4.0, 4.0), "angular_velocity": (-math.pi, math.pi),
                  "angle_errors": (-math.pi, math.pi), "sonar": (0.0, 1.0)}
    #: Observations that can stay constant over a short random rollout: nothing may be in sonar range.
    SPARSE_OBSERVATIONS = ("sonar",)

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
        self.current = (current_speed, current_speed_std, current_sigma, current_mu)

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
        self._k_rotor = float(physics.model.ptr.numeric("hydro/rotor_constant").data[0])
        self._w = _beam_weights(physics)
        az, el = rnd.uniform(-math.pi, math.pi), rnd.uniform(-self.target_elevation, self.target_elevation)
        start = np.array(START)
        target = start + self.target_distance * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                                                          math.sin(el)])
        physics.set_obstacles(*layout_obstacles(rnd, len(physics.obstacle_ids), start, target, **self.layout))
        physics.set_target(target, self.target_radius)
        speed, speed_std, sigma, mu = self.current
        c_speed, c_dir = max(0.0, rnd.normal(speed, speed_std)), rnd.normal(0.0, math.pi / 2)
        current_rng, self._sonar_rng = (np.random.default_rng(rnd.randint(2**31)) for _ in range(2))
        # Physics.reset's mj_forward has already set the plugin's clock back to t = 0: the new current's Gauss-Markov
        # state is drawn once, here, however long the previous episode ran.
        physics.hydro.current = OceanCurrent(mean=(c_speed * math.cos(c_dir), c_speed * math.sin(c_dir), 0.0),
                                             sigma=(sigma, sigma, 0.0), mu=mu, rng=current_rng)
        yaw = az + rnd.uniform(-self.heading_offset, self.heading_offset)
        w0 = math.sqrt(8.0 * self.v_cruise**2 / self._k_rotor)  # steady rotor speed: thrust = surge damping 8|u|u
        scenes.place_vehicle(physics, start, yaw=yaw, speed=self.v_cruise, act={"thruster": w0})
        dof = physics.hydro.dof
        physics.data.qvel[dof:dof + 3] += physics.hydro.current.velocity  # cruise through the water: steady start
        physics.forward()
        self.episode_return, self._d_now = 0.0, physics.target_distance()
        super().initialize_episode(physics)  # dm_control's calls after_step: the first scan

    def after_step(self, physics):
        """Sense once per control step (call it after constructing a state): sonar, target distance, clearance."""
        if physics.diverged:  # non-finite state: keep the last readings, the episode is ending
            return
        self._d_last, self._d_now = self._d_now, physics.target_distance()
        self._clearance = physics.clearance()
        self._normalised = normalise(physics.sonar.ranges(physics.data.ptr, self._sonar_rng), physics.sonar.max_range)

    def observation_spec(self, physics):
        """Known before the first reset (the sonar image is sensed in episodes only)."""
        shapes = dict(velocity=(3,), angular_velocity=(3,), angle_errors=(2,),
                      sonar=tuple(pooled_size(n) for n in physics.sonar.shape))
        return {k: specs.Array(v, np.float64, name=k) for k, v in shapes.items()}

    @staticmethod
    def angle_errors(physics):
        """(target azimuth - yaw, target elevation - pitch), rad: + = target to port, above the bow."""
        _, pitch, yaw = physics.euler()
        dx, dy, dz = physics.target() - physics.position()
        return base.wrap_angle(math.atan2(dy, dx) - yaw), math.atan2(dz, math.hypot(dx, dy)) - pitch

    def features(self, physics):
        nu = physics.relative_velocity()
        return {"velocity": nu[:3], "angular_velocity": nu[3:], "angle_errors": self.angle_errors(physics),
                "sonar": max_pool(self._normalised)}

    def signals(self, physics):
        """Distance to the target and hull clearance to the nearest sphere (m), angle errors (rad), and the flags
        ``success`` (target reached) and ``collision``."""
        e_h, e_v = self.angle_errors(physics)
        return {"target_distance": self._d_now, "clearance": self._clearance, "heading_error": e_h,
                "elevation_error": e_v, "success": float(self._d_now <= self.target_radius),
                "collision": float(self._clearance <= 0.0)}

    # -- reward and termination -------------------------------------------------------------------------------
    def reward_terms(self, physics):
        if physics.diverged:
            return dict.fromkeys(("obstacle", "speed", "distance", "target", "collision"), 0.0)
        progress = (self._d_last - self._d_now) / (self.v_cruise * self.dt)
        return {"obstacle": self.r1 * float(np.sum(self._w * self._normalised)),
                "speed": self.r2 * min(abs(physics.speed() - self.v_cruise) / self.v_max, 1.0),
                "distance": self.r3 * float(np.clip(progress, -1.0, 1.0)),
                "target": 100.0 if self._d_now <= self.target_radius else 0.0,
                "collision": -100.0 if self._clearance <= 0.0 else 0.0}

    def get_reward(self, physics):
        reward = super().get_reward(physics)
        self.episode_return += reward
        return reward

    def reward_bounds(self, physics):
        """Per-step bounds; the +100 and -100 terms exclude each other (no sphere reaches into the target zone)."""
        w = float(_beam_weights(physics).sum())
        lo = min(0.0, self.r1) * w + min(0.0, self.r2) - abs(self.r3) - 100.0
        return lo, max(0.0, self.r1) * w + max(0.0, self.r2) + abs(self.r3) + 100.0

    def termination(self, physics):
        done = (self._d_now <= self.target_radius or self._clearance <= 0.0
                or self.episode_return < self.min_reward or self._d_now > self.max_distance)
        return 0.0 if done else None


# -- factories ------------------------------------------------------------------------------------------
SUITE = containers.TaggedTasks()


def _physics(n_obstacles: int, sonar: Multibeam | None) -> Physics:
    spec = auv_mujoco.load_spec("eca_a9")
    spec.delete(spec.geom("seafloor"))  # the paper's course has spheres only; the plane also costs ray casts
    add_multibeam(spec, sonar or Multibeam())
    for i in range(n_obstacles):  # placeholders far above the surface, re-laid every episode; rays only, no contacts
        spec.worldbody.add_geom(name=f"obstacle_{i:02d}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.0, 0, 0],
                                pos=[0.0, 0.0, 1e4 + 3.0 * i], contype=0, conaffinity=0, rgba=OBSTACLE_RGBA)
    spec.worldbody.add_site(name="target", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.0, 0, 0],
                            rgba=[0.1, 0.8, 0.2, 0.4])
    return Physics.from_model(wrapper.MjModel(spec.compile()))


def _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs):
    task = ObstacleCourse(random=random, **task_kwargs)
    return base.make_environment(_physics(n_obstacles, sonar), task, time_limit, task.dt, environment_kwargs)


@SUITE.add("paper")
def paper(time_limit=EPISODE_S, random=None, environment_kwargs=None, n_obstacles=10, sonar=None, **task_kwargs):
    """Paper 002: 10 spheres, 400 m, weak current, 0.1 s control step. ``sonar``: a :class:`Multibeam`."""
    return _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs)


@SUITE.add("dense")
def dense(time_limit=EPISODE_S, random=None, environment_kwargs=None, n_obstacles=30, sonar=None, **task_kwargs):
    """The paper's course with 30 spheres."""
    return _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs)


@SUITE.add("current")
def current(time_limit=EPISODE_S, random=None, environment_kwargs=None, n_obstacles=10, sonar=None, **task_kwargs):
    """The paper's course in a strong Gauss-Markov current: 0.5 +- 0.1 m/s mean, sigma 0.2 m/s, 20 s correlation."""
    task_kwargs = dict(dict(current_speed=0.5, current_speed_std=0.1, current_sigma=0.2, current_mu=0.05),
                       **task_kwargs)
    return _environment(n_obstacles, time_limit, random, environment_kwargs, sonar, task_kwargs)
