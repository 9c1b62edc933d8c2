"""Marine snow: small specks suspended in the water, drifting with the ocean current (decoration only).

Behind a chase camera that keeps the vehicle still in the frame, open water without a visible seafloor would show no
motion at all; the specks, fixed in the water, show the vehicle's motion through it (and the current). They tile a
cube of side ``cell`` around the camera's look-at point periodically (a world-fixed random field), and shrink to
nothing towards the cube's faces, so none pops in or out. They are drawn into the scene only, never into the model.
"""

from __future__ import annotations

import mujoco
import numpy as np

RGBA = np.array([0.72, 0.78, 0.74, 1.0], np.float32)


class MarineSnow:
    """``n`` specks of radius ``radius`` (m) in a periodic cube of side ``cell`` (m), from a seeded generator."""

    def __init__(self, cell: float, n: int = 300, radius: float | None = None, seed: int = 0):
        if not cell > 0 or n < 0:
            raise ValueError(f"cell must be > 0 m and n >= 0, got {cell}, {n}")
        self.cell, self.n = float(cell), int(n)
        self.radius = self.cell / 1200.0 if radius is None else float(radius)
        self._u = np.random.default_rng(seed).uniform(0.0, self.cell, (self.n, 3))
        self.drift = np.zeros(3)

    @classmethod
    def for_camera(cls, distance: float, seed: int = 0) -> MarineSnow:
        """A field scaled to a chase camera ``distance`` (m) from the vehicle: a cube of 4 distances."""
        return cls(4.0 * distance, seed=seed)

    def advance(self, current_velocity, dt: float) -> None:
        """Drift with the water (world velocity, m/s) for ``dt`` s."""
        self.drift += np.asarray(current_velocity, float) * dt

    def draw(self, scene: mujoco.MjvScene, centre) -> int:
        """Append the specks around ``centre`` (world) to ``scene`` (after ``mjv_updateScene``: specks closer than
        ``cell / 5`` to its camera fade out); returns the number added (fewer if the scene is full)."""
        c = np.asarray(centre, float)
        half, near = 0.5 * self.cell, 0.2 * self.cell
        d = np.mod(self._u + self.drift - c, self.cell) - half  # offsets from the centre, in [-half, half)
        eye = np.asarray(scene.camera[0].pos, float)
        to_eye = np.linalg.norm(c + d - eye, axis=1)
        size = (self.radius * np.clip(1.0 - (np.abs(d).max(axis=1) / half) ** 2, 0.0, 1.0)
                * np.clip(2.0 * to_eye / near - 1.0, 0.0, 1.0))
        keep = np.flatnonzero(size > 0.05 * self.radius)[: max(0, scene.maxgeom - scene.ngeom)]
        sizes, pos = np.repeat(size[keep, None], 3, axis=1), c + d[keep]
        mat, box = np.eye(3).ravel(), mujoco.mjtGeom.mjGEOM_BOX
        for j in range(len(keep)):
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], box, sizes[j], pos[j], mat, RGBA)
            scene.ngeom += 1
        return len(keep)
