"""The obstacle course of paper 002 (:mod:`auv_mujoco.tasks.obstacle_course.task`): the ECA A9 with its bow sonar among
spheres re-laid every episode, the target site, and the hull clearance."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.mujoco import wrapper

import auv_mujoco
from auv_mujoco import hydro
from auv_mujoco.sensors import Multibeam, MultibeamReader, add_multibeam, beam_influence
from auv_mujoco.sensors.imaging import ImagingSonar, ImagingSonarReader, add_imaging_sonar
from auv_mujoco.sensors.sonar_scenes import OBSTACLE_RGBA
from auv_mujoco.tasks import base
from auv_mujoco.tasks.obstacle_course import terms
from auv_mujoco.tasks.obstacle_course.terms import HULL_HALF_AXIS, HULL_RADIUS  # noqa: F401 - named here too

START = (0.0, 0.0, -50.0)  # m, world


def layout_obstacles(random, n, start, target, radius=(2.0, 8.0), spread=15.0, gap=3.0, start_clearance=20.0,
                     target_keepout=10.0, max_attempts=1000):
    """Sphere centres (n, 3) and radii (n,) (m, world) between ``start`` and ``target``, without overlaps (the
    :mod:`auv_mujoco.tasks.obstacle_course.task` reference gives the rules). ``random``: a ``numpy.random.RandomState``.
    Raises ``ValueError`` when one sphere finds no valid place in ``max_attempts`` draws."""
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
        has_imaging = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "fls_fan") >= 0
        physics.imaging = ImagingSonarReader(m) if has_imaging else None  # the task's ``imaging`` option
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
        c, r = self.obstacles()
        return float(terms.clearance(self.position()[None], self.rotation()[None, :, 0], c[None], r[None], np)[0])


def beam_weights(physics):
    """Eq. 7 weights (xi = 0.05) of the physics' sonar, the maximum angles being its half fields of view."""
    s = physics.sonar.sonar
    return beam_influence(s.azimuths, s.elevations, s.fov_horizontal / 2, s.fov_vertical / 2)


def make_physics(n_obstacles: int, sonar: Multibeam | dict | str | None, imaging=None) -> Physics:
    """``imaging``: None (no imaging sonar), True (the default :class:`ImagingSonar`) or a mapping of its fields."""
    spec = auv_mujoco.load_spec("eca_a9")
    spec.delete(spec.geom("seafloor"))  # the paper's course has spheres only; the plane also costs ray casts
    add_multibeam(spec, Multibeam.of(sonar))
    if imaging:
        add_imaging_sonar(spec, ImagingSonar(**(imaging if isinstance(imaging, dict) else {})))
    for i in range(n_obstacles):  # placeholders far above the surface, re-laid every episode; rays only, no contacts
        spec.worldbody.add_geom(name=f"obstacle_{i:02d}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.0, 0, 0],
                                pos=[0.0, 0.0, 1e4 + 3.0 * i], contype=0, conaffinity=0, rgba=OBSTACLE_RGBA)
    spec.worldbody.add_site(name="target", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.0, 0, 0],
                            rgba=[0.1, 0.8, 0.2, 0.4])
    return Physics.from_model(wrapper.MjModel(hydro.compile_spec(spec)))
