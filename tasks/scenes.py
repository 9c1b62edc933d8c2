"""Scene building for tasks: vehicle scenes edited through ``mujoco.MjSpec`` (seafloor heightfields,
obstacles), and state placement helpers."""

from __future__ import annotations

import mujoco
import numpy as np

import auv_mujoco
from auv_mujoco.hydro.model.fossen import attitude_quaternion
from auv_mujoco.sensors.sonar_scenes import add_heightfield


def seafloor_spec(vehicle: str, x_range=(-50.0, 850.0), y_half=30.0, z_range=(-50.0, -30.0), dx=1.0,
                  rigid_body_form: str | None = None):
    """The vehicle's scene with its flat seafloor replaced by a heightfield ``seafloor``.

    The heightfield spans ``x_range`` x ``[-y_half, y_half]`` with ``dx`` m spacing along x (the terrain
    varies along track) and elevations in ``z_range``; its samples are written by :func:`set_heightfield`.
    ``rigid_body_form``: as in :func:`auv_mujoco.vehicles.load_spec`.
    """
    spec = auv_mujoco.load_spec(vehicle, rigid_body_form=rigid_body_form)
    spec.delete(spec.geom("seafloor"))
    nx = int(round((x_range[1] - x_range[0]) / dx)) + 1
    add_heightfield(spec, np.full((7, nx), 0.5 * (z_range[0] + z_range[1])), ((x_range[1] - x_range[0]) / 2, y_half),
                    centre=((x_range[0] + x_range[1]) / 2, 0.0), name="seafloor", z_range=z_range)
    return spec


def set_heightfield(physics, name: str, surface) -> None:
    """Sample ``surface(x) -> (z, slope)`` into the heightfield ``name`` (rows along y, columns along x)."""
    m = physics.model.ptr
    hid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_HFIELD, name)
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
    nrow, ncol = m.hfield_nrow[hid], m.hfield_ncol[hid]
    rx, _, rz, _ = m.hfield_size[hid]
    x0, _, z0 = m.geom_pos[gid]
    xs = x0 + np.linspace(-rx, rx, ncol)
    z = np.array([surface(x)[0] for x in xs])
    h = (z - z0) / rz
    if h.min() < 0 or h.max() > 1:
        raise ValueError(f"terrain leaves the heightfield's elevation range [{z0}, {z0 + rz}] m")
    adr = m.hfield_adr[hid]
    m.hfield_data[adr:adr + nrow * ncol] = np.tile(h, nrow).astype(np.float32)


def place_vehicle(physics, pos, roll=0.0, pitch=0.0, yaw=0.0, speed=0.0, act=None, drift=None) -> None:
    """Put the hull at ``pos`` with ZYX attitude (pitch bow-up), moving ahead at ``speed`` m/s.

    ``act`` maps actuator names to initial lag states (e.g. the propeller already at cruise); ``drift`` (world, m/s)
    is added to the hull's velocity (e.g. the current, for a start at ``speed`` through the water).
    """
    m, d = physics.model.ptr, physics.data.ptr
    h = physics.hydro
    jnt = m.body_jntadr[h.body_id]
    qadr = m.jnt_qposadr[jnt]
    quat = np.array(attitude_quaternion(roll, pitch, yaw))
    d.qpos[qadr:qadr + 3] = pos
    d.qpos[qadr + 3:qadr + 7] = quat
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    d.qvel[h.dof:h.dof + 3] = R.reshape(3, 3) @ np.array([speed, 0.0, 0.0])
    if drift is not None:
        d.qvel[h.dof:h.dof + 3] += drift
    d.qvel[h.dof + 3:h.dof + 6] = 0.0
    for name, value in (act or {}).items():
        a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        d.act[m.actuator_actadr[a]] = value
        d.ctrl[a] = value
    mujoco.mj_forward(m, d)
