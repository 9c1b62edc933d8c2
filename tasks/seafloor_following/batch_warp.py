"""Paper 001's seafloor following on batched torch tensors, for the MuJoCo Warp backend: the terms of
:mod:`~auv_mujoco.tasks.seafloor_following.terms` (observation, reward terms, crash, start pose) on ``(nworld,)``
tensors, the start drawn on the device from the env's generator. The ``terrain`` variant
(:class:`BatchedSeafloorTerrain`) draws its episodes on the host with the CPU task and gives each world its own
seafloor function; MuJoCo Warp shares one heightfield between worlds, so there the heightfield takes no contacts and
the crash (the hull within its radius of the seafloor) is the task's own test, made at each control step as on the
CPU. The two differ once a hull touches the seafloor between control steps: the CPU's heightfield pushes it back (and
the episode may go on), here it passes and the episode ends.
"""

from __future__ import annotations

import mujoco
import torch

from auv_mujoco.hydro.model.fossen import attitude_quaternion, quaternion_rotation
from auv_mujoco.tasks.hull import Hull
from auv_mujoco.tasks.seafloor_following import terms
from auv_mujoco.tasks.seafloor_following.task import SeafloorFollowing
from auv_mujoco.tasks.seafloor_following.terms import (
    CRITERION_FRACTION,
    CRITERION_WINDOW_S,
    CRUISE_RPM,
    EPISODE_S,
    FIXED_CONTROLS,
    OBS_NAMES,
    START_SPEED,
    paper_seafloor,
)
from auv_mujoco.tasks.warp_episodes import HostEpisodes


def seafloor(x: torch.Tensor):
    """``(S(x), dS/dx)`` of paper 001's seafloor, batched."""
    return paper_seafloor(x, torch)


class BatchedSeafloorFollowing:
    """The task on the hulls' state (see :class:`~auv_mujoco.tasks.warp_env.WarpVectorEnv` for the interface)."""

    ACTUATED = SeafloorFollowing.ACTUATED
    OBS_NAMES = OBS_NAMES
    OBS_BOUNDS = SeafloorFollowing.OBS_BOUNDS
    FIXED_CONTROLS = FIXED_CONTROLS
    START_ACT = {"propeller": CRUISE_RPM}
    EPISODE_S = EPISODE_S
    BATCHED_FIELDS = ()  # one seafloor for every world
    CRITERION_WINDOW_S, CRITERION_FRACTION = CRITERION_WINDOW_S, CRITERION_FRACTION

    def __init__(self, num_envs: int, c=(1.0, 10.0, 10.0, 10.0), depth_offset=2.0, pitch_offset=0.0872665):
        self.c = tuple(float(v) for v in c)
        self.depth_offset, self.pitch_offset = float(depth_offset), float(pitch_offset)
        self.cpu_kwargs = dict(c=self.c, depth_offset=self.depth_offset, pitch_offset=self.pitch_offset)

    # -- the env's interface ----------------------------------------------------------------------------------
    def prepare(self, env, plain) -> None:
        """Read what the batch needs from the CPU environment and its plain model (nothing here)."""

    def bind(self, venv) -> None:
        self.env = venv
        n = venv.num_envs
        self._start_act = [(int(venv.hydro.mjm.actuator_actadr[a]), v)
                           for a, v in zip(venv.actuator_ids(self.START_ACT), self.START_ACT.values())]
        self._window = min(venv.max_steps, int(round(CRITERION_WINDOW_S / venv.control_dt)) + 1)
        self._in_band = torch.zeros(n, dtype=torch.int64, device=venv.device)

    def obs_bounds(self):
        return tuple(zip(*(self.OBS_BOUNDS[n] for n in self.OBS_NAMES)))

    def seed(self, seed) -> None:
        """Start states come from the env's torch generator (seeded by the env)."""

    def restart(self, mask: torch.Tensor) -> None:
        env = self.env
        uniform = torch.rand((env.num_envs, 2), generator=env.generator, device=env.device) * 2 - 1
        pos, quat, vel = self.start(uniform)
        m = mask[:, None]
        env.qpos[:, env.pos_slice] = torch.where(m, pos, env.qpos[:, env.pos_slice])
        env.qpos[:, env.quat_slice] = torch.where(m, quat, env.qpos[:, env.quat_slice])
        env.qvel[:, env.vel_slice] = torch.where(m, vel, env.qvel[:, env.vel_slice])
        for adr, value in self._start_act:
            env.act[:, adr] = torch.where(mask, value, env.act[:, adr])
        self._in_band[:] = torch.where(mask, 0, self._in_band)

    def after_set_state(self) -> None:
        pass

    def map_action(self, physical: torch.Tensor) -> torch.Tensor:
        return physical

    def before_step(self) -> None:
        pass

    def observation(self) -> torch.Tensor:
        return self.features(*self.env.hull())

    def after_step(self, physical, previous, steps, max_steps, diverged):
        """``(terms, crashed, signals)`` after a control step; ``signals(truncated, terminated)``: our criterion of
        the episodes that ended (the fraction of the last 300 s within the bands; 0 for a crash)."""
        hull = self._hull()
        dz, dtheta, _, _ = terms.errors(hull, self.seafloor, torch)  # once per step, for the terms and the criterion
        counted = steps > max_steps - self._window
        self._in_band += (counted & terms.in_bands(dz, dtheta)).to(self._in_band.dtype)
        crashed = terms.crashed(hull, self.seafloor)

        def signals(truncated, terminated):
            fraction = torch.where(truncated, self._in_band / self._window, 0.0)
            return {"criterion_fraction": fraction, "success": fraction >= CRITERION_FRACTION}

        reward = terms.reward_terms(dz, dtheta, hull.omega[:, 1], physical[:, 0], previous[:, 0], self.c, crashed)
        return reward, crashed, signals

    # -- the task's terms, on this engine's state ------------------------------------------------------------------
    def seafloor(self, x: torch.Tensor):
        """``(S(x), dS/dx)`` under every world (N,): paper 001's seafloor."""
        return seafloor(x)

    def _hull(self) -> Hull:
        pos, quat, vel, omega = self.env.hull()
        return Hull(pos, quaternion_rotation(quat, torch), vel, omega)

    def features(self, pos, quat, vel, omega) -> torch.Tensor:
        """(N, 10) in :attr:`OBS_NAMES` order (unclipped)."""
        return terms.observation(Hull(pos, quaternion_rotation(quat, torch), vel, omega), self.seafloor, torch)

    def start(self, uniform: torch.Tensor):
        """Start states ``(pos, quat, vel)`` from uniform draws (N, 2) in [-1, 1]: depth and pitch offsets."""
        z0, pitch = terms.start_pose(seafloor, self.depth_offset * uniform[:, 0], self.pitch_offset * uniform[:, 1],
                                     torch)
        zero = torch.zeros_like(z0)
        quat = torch.stack(attitude_quaternion(zero, pitch, zero, torch), -1)
        pos = torch.stack([zero, zero, z0], -1)
        vel = START_SPEED * quaternion_rotation(quat, torch)[:, :, 0]
        return pos, quat, vel


class BatchedSeafloorTerrain(HostEpisodes, BatchedSeafloorFollowing):
    """The ``terrain`` variant: a new random seafloor per episode (three sines, :class:`RandomTerrain`), each
    world's drawn with its start by the CPU task."""

    FIELDS = {"amp": (3,), "k": (3,), "phase": (3,)}

    def __init__(self, num_envs: int, **task_kwargs):
        BatchedSeafloorFollowing.__init__(self, num_envs, **task_kwargs)

    def prepare(self, env, plain) -> None:
        hfield = plain.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD
        plain.geom_contype[hfield] = plain.geom_conaffinity[hfield] = 0  # shared by every world: not this one's

    def bind(self, venv) -> None:
        HostEpisodes.bind(self, venv)
        BatchedSeafloorFollowing.bind(self, venv)

    def read(self, cpu_env) -> dict:
        t = cpu_env.physics.seafloor
        return {"amp": t.amp, "k": t.k, "phase": t.phase}

    def started(self, mask) -> None:
        self._in_band[:] = torch.where(mask, 0, self._in_band)

    def seafloor(self, x: torch.Tensor):
        return terms.sines_seafloor(x, self.live["amp"], self.live["k"], self.live["phase"], torch)
