"""Classical baselines, run through the same evaluation as trained agents: ``--policy pid|zero|random``.

Each controller maps the task's observation dict (dm_control) to a physical action. Per-domain PID
controllers are registered in :data:`PID`; their gains are documented on each class, their tuning in
``docs/tuning.md``.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mujoco.hydro.model.fossen import wrap_angle
from auv_mujoco.sensors import Multibeam
from auv_mujoco.tasks.eca_a9.base import STEADY_ROTOR
from auv_mujoco.vehicles import eca_fins


class SeafloorPID:
    """Altitude / pitch cascade for seafloor following (NPS AUV, stern planes).

    Outer loop, PI on the altitude error: ``theta_c = clip(k_z dz + k_i int dz, +-0.3 rad)`` (integral clamped at
    +-20 m s against wind-up). Inner loop on the pitch error to the surface slope plus that command, with rate
    damping: ``delta = -(k_t (dtheta + theta_c) + k_d d(dtheta)/dt)`` (a negative stern-plane angle pitches the
    bow up). Gains k_z = 0.3 rad/m, k_i = 0.02 rad/(m s), k_t = 2, k_d = 4 s (their tuning: ``docs/tuning.md``).
    """

    def __init__(self, control_dt, k_z=0.3, k_i=0.02, k_theta=2.0, k_d=4.0, theta_max=0.3, i_max=20.0):
        self.dt, self.k_z, self.k_i, self.k_theta, self.k_d = control_dt, k_z, k_i, k_theta, k_d
        self.theta_max, self.i_max = theta_max, i_max
        self.reset()

    def reset(self):
        self.integral = 0.0

    def __call__(self, obs):
        dz = obs["dz"][0]
        self.integral = float(np.clip(self.integral + dz * self.dt, -self.i_max, self.i_max))
        theta_c = float(np.clip(self.k_z * dz + self.k_i * self.integral, -self.theta_max, self.theta_max))
        dtheta = math.atan2(obs["sin_dtheta"][0], obs["cos_dtheta"][0])
        return np.array([-(self.k_theta * (dtheta + theta_c) + self.k_d * obs["dtheta_rate"][0])])


class ObstacleCoursePID:
    """Line-of-sight pilot with a sonar avoidance rule for the obstacle course (ECA A9, paper 002).

    Action ``[thrust N, rudder rad, elevator rad]``. Heading: PD on the target azimuth error, ``rudder = k_h e_h -
    k_r r``; depth: PD on the target elevation error, ``elevator = k_v e_v + k_q q`` (FLU q > 0 pitches the bow
    down, so +q damps a bow-up command). No integral: the errors are re-aimed at the target every step (pure
    pursuit), so a steady offset (0.02 rad in elevation at cruise) only bends the path slightly.
    Avoidance: when an echo of the pooled sonar image lies in the corridor ahead (closer than ``lookahead`` =
    24 m along the bow axis and ``corridor`` = 8 m across it, taking the cell's beam nearest the bow), full rudder
    ``rudder_max`` toward the emptier half of the image (column 0 is port).

    Gains k_h = 0.5, k_r = 0.5 s, k_v = 0.3, k_q = 0.5 s, rudder clipped to +-0.3 rad, elevator to +-0.1 rad:
    the hand-set pilot of ``tests/test_task_obstacle_course.py`` with two changes, thrust ``thrust`` = 32 N (the
    action maximum: 2.0 m/s through the water, the paper's v_max) and the corridor rule. Their tuning and held-out
    results: ``docs/tuning.md``.
    """

    def __init__(self, control_dt, thrust=32.0, k_h=0.5, k_r=0.5, k_v=0.3, k_q=0.5, rudder_max=0.3,
                 elevator_max=0.1, corridor=8.0, lookahead=24.0, sonar=None):
        self.dt, self.thrust, self.k_h, self.k_r, self.k_v, self.k_q = control_dt, thrust, k_h, k_r, k_v, k_q
        self.rudder_max, self.elevator_max = rudder_max, elevator_max
        self.corridor, self.lookahead = corridor, lookahead
        sonar = sonar or Multibeam()
        self.max_range = sonar.max_range
        # off-axis angle of the beam nearest the bow in each pooled cell: the cell's closest echo may lie on it
        cos_az = [np.cos(np.radians(np.abs(sonar.azimuths[k:k + 2]).min())) for k in range(0, sonar.n_horizontal, 2)]
        cos_el = [np.cos(np.radians(np.abs(sonar.elevations[k:k + 2]).min())) for k in range(0, sonar.n_vertical, 2)]
        self.cos_off = np.outer(cos_el, cos_az)
        self.sin_off = np.sqrt(1.0 - self.cos_off ** 2)

    def reset(self):
        pass

    def blocked(self, img):
        """Whether an echo lies in the corridor ahead: closer than ``lookahead`` along the bow axis and than
        ``corridor`` across it."""
        r = self.max_range * (1.0 - img)
        return bool(np.any((r * self.cos_off < self.lookahead) & (r * self.sin_off < self.corridor)))

    def __call__(self, obs):
        e_h, e_v = obs["angle_errors"]
        _, q, r = obs["angular_velocity"]
        img = obs["sonar"]  # row 0 top, column 0 port; 1 = touching
        rudder = self.k_h * e_h - self.k_r * r
        elevator = self.k_v * e_v + self.k_q * q
        if self.blocked(img):
            half = img.shape[1] // 2
            rudder = -self.rudder_max if img[:, :half].sum() > img[:, half:].sum() else self.rudder_max
        return np.array([self.thrust, np.clip(rudder, -self.rudder_max, self.rudder_max),
                         np.clip(elevator, -self.elevator_max, self.elevator_max)])


def _line_of_sight(gravity, direction):
    """Roll, pitch and the (pitch, yaw) errors that point the bow along ``direction`` (body frame), from the
    world-down vector ``gravity`` (body frame): the direction is expressed in the yaw-aligned level frame."""
    up = -np.asarray(gravity, dtype=float)
    fwd = np.array([1.0, 0.0, 0.0]) - up[0] * up  # body x projected on the horizontal
    fwd /= max(np.linalg.norm(fwd), 1e-9)
    x, y, z = fwd @ direction, np.cross(up, fwd) @ direction, up @ direction
    pitch = math.asin(float(np.clip(up[0], -1.0, 1.0)))
    roll = math.atan2(up[1], up[2])
    return roll, pitch, math.atan2(z, math.hypot(x, y)) - pitch, math.atan2(y, x)


class ECA9PID:
    """Attitude PID through the X-tail mix plus a speed loop, for the ECA A9 posture, position and trajectory tasks.

    The task is read from the observation keys: ``error_sin``/``error_cos`` (posture: hold the target attitude at
    ``cruise`` = 2 m/s), ``target_direction`` (position: line of sight to the target at ``cruise``),
    ``reference``/``tangent`` (trajectory: line of sight to a carrot ``carrot`` = 6 m ahead of the moving
    reference point along the path tangent, at ``path_speed + k_along * along`` m/s, ``along`` the reference's
    lead along the tangent). Line of sight: level roll and the pitch / yaw that point the bow at the point, from
    the ``gravity`` observation (no Euler angles are observed).

    Errors e = wrap(ref - (roll, pitch, yaw)) give ``roll = -(k_roll e_r + i_roll I_r - d_roll p)``, ``pitch =
    -(k_pitch e_p + i_pitch I_p + d_pitch q)``, ``yaw = k_yaw e_y + i_yaw I_y - d_yaw r`` (mix signs: +roll rolls
    to port, +pitch pitches the bow down, +yaw turns counter-clockwise; the bow-up rate is -q in FLU), clipped
    to +-0.1, +-0.15, +-0.15 rad, then each fin to +-0.35 rad. I integrates e while |e| < ``i_band`` = 0.2 rad
    on that axis, each term clamped at ``i_max`` = 0.05 rad of fin. Rotor ``404 u_ref + k_u (u_ref - u)`` rad/s
    (404 rad/s per m/s is the steady value), in [0, 1500].

    Gains: the PD of ``tests/test_task_eca_a9_control.py`` (k_roll 0.4, d_roll 0.05 s, k_pitch 0.3, d_pitch
    0.3 s, k_yaw 0.3, d_yaw 0.3 s, k_u 400 rad/m, k_along 0.3 1/s) plus integrals i_roll 0.1, i_pitch 0.3,
    i_yaw 0.1 (1/s). Their tuning and held-out results: ``docs/tuning.md``.
    """

    def __init__(self, control_dt, k_roll=0.4, i_roll=0.1, d_roll=0.05, k_pitch=0.3, i_pitch=0.3, d_pitch=0.3,
                 k_yaw=0.3, i_yaw=0.1, d_yaw=0.3, i_max=0.05, i_band=0.2, k_u=400.0, cruise=2.0, path_speed=1.5,
                 k_along=0.3, carrot=6.0, fin_max=0.35):
        self.dt = control_dt
        self.k_roll, self.i_roll, self.d_roll, self.k_pitch, self.i_pitch, self.d_pitch = (
            k_roll, i_roll, d_roll, k_pitch, i_pitch, d_pitch)
        self.k_yaw, self.i_yaw, self.d_yaw, self.i_max, self.i_band = k_yaw, i_yaw, d_yaw, i_max, i_band
        self.k_u, self.cruise, self.path_speed, self.k_along, self.carrot = k_u, cruise, path_speed, k_along, carrot
        self.fin_max = fin_max
        self.reset()

    def reset(self):
        self.integral = np.zeros(3)  # roll, pitch, yaw: rad s

    def errors_and_speed(self, obs):
        """(roll, pitch, yaw) errors (rad) and the speed reference (m/s) of the task the observation belongs to."""
        if "error_sin" in obs:
            return np.arctan2(obs["error_sin"], obs["error_cos"]), self.cruise
        if "target_direction" in obs:
            roll, _, e_p, e_y = _line_of_sight(obs["gravity"], obs["target_direction"])
            return np.array([-roll, e_p, e_y]), self.cruise
        if "reference" in obs:
            ref, t = np.asarray(obs["reference"]), np.asarray(obs["tangent"])
            roll, _, e_p, e_y = _line_of_sight(obs["gravity"], ref + self.carrot * t)
            return np.array([-roll, e_p, e_y]), self.path_speed + self.k_along * float(t @ ref)
        raise ValueError(f"ECA9PID: observation keys {sorted(obs)} are none of posture (error_sin), position "
                         f"(target_direction) or trajectory (reference)")

    def __call__(self, obs):
        e, speed = self.errors_and_speed(obs)
        e = wrap_angle(np.asarray(e))
        u = obs["velocity"][0]
        p, q, r = obs["angular_velocity"]
        # integrate only near the target attitude: large manoeuvres would wind it up; the clamp bounds the fin share
        gain = np.array([self.i_roll, self.i_pitch, self.i_yaw])
        near = np.abs(e) < self.i_band
        self.integral = np.where(near, self.integral + e * self.dt, self.integral)
        lim = self.i_max / np.maximum(gain, 1e-12)
        self.integral = np.clip(self.integral, -lim, lim)
        i_r, i_p, i_y = gain * self.integral
        roll = np.clip(-(self.k_roll * e[0] + i_r - self.d_roll * p), -0.1, 0.1)
        pitch = np.clip(-(self.k_pitch * e[1] + i_p + self.d_pitch * q), -0.15, 0.15)
        yaw = np.clip(self.k_yaw * e[2] + i_y - self.d_yaw * r, -0.15, 0.15)
        fins = np.clip(eca_fins(roll, pitch, yaw), -self.fin_max, self.fin_max)
        return np.r_[fins, np.clip(STEADY_ROTOR * speed + self.k_u * (speed - u), 0.0, 1500.0)]


#: domain -> PID controller class.
PID = {"seafloor_following": SeafloorPID, "obstacle_course": ObstacleCoursePID, "eca_a9": ECA9PID}


class RandomPolicy:
    """Uniform random physical actions from a seeded generator."""

    def __init__(self, low, high, seed=0):
        self.low, self.high, self.rng = np.asarray(low), np.asarray(high), np.random.default_rng(seed)

    def reset(self):
        pass

    def __call__(self, obs):
        return self.rng.uniform(self.low, self.high)


class ZeroPolicy:
    """The action whose physical value is closest to zero (e.g. fins centred)."""

    def __init__(self, low, high):
        self.action = np.clip(0.0, np.asarray(low, dtype=float), np.asarray(high, dtype=float))

    def reset(self):
        pass

    def __call__(self, obs):
        return self.action


def make(name: str, domain: str, low, high, control_dt: float, seed=0):
    """A baseline policy by name; ValueError listing the valid ones."""
    if name == "zero":
        return ZeroPolicy(low, high)
    if name == "random":
        return RandomPolicy(low, high, seed)
    if name == "pid":
        if domain not in PID:
            raise ValueError(f"no PID baseline for domain '{domain}'; available: {', '.join(sorted(PID))}")
        return PID[domain](control_dt)
    raise ValueError(f"unknown policy '{name}'; valid: pid, zero, random, or a run directory")
