"""Draw sonar beams into a MuJoCo scene before rendering: rays as lines, echoes as small spheres.

Usage (also for videos, frame by frame)::

    renderer.update_scene(data, camera)
    draw_beams(renderer.scene, *reader.rays(data), reader.ranges(data), reader.max_range)
    frame = renderer.render()
"""

from __future__ import annotations

import os
import platform

import mujoco
import numpy as np

HIT_RGBA = (1.0, 0.25, 0.1, 1.0)
RAY_RGBA = (1.0, 0.9, 0.2, 0.5)
MISS_RGBA = (0.4, 0.8, 1.0, 0.15)


def draw_beams(scene: mujoco.MjvScene, origins, directions, ranges, max_range: float, hit_radius: float = 0.15,
               line_width: float = 1.5, show_misses: bool = True, hit_rgba=HIT_RGBA, ray_rgba=RAY_RGBA,
               miss_rgba=MISS_RGBA) -> int:
    """Append one line per beam (origin to echo, or to ``max_range`` for a miss) and a sphere of ``hit_radius``
    (m) at each echo to ``scene``; origins and directions (n, 3) world, ranges (n,) or image (m). Returns the
    number of geoms added; raises ``ValueError`` if the scene has no room for them."""
    o = np.asarray(origins, float).reshape(-1, 3)
    d = np.asarray(directions, float).reshape(-1, 3)
    r = np.asarray(ranges, float).ravel()
    if not (len(o) == len(d) == len(r)):
        raise ValueError(f"origins, directions and ranges differ in length: {len(o)}, {len(d)}, {len(r)}")
    hit = r < max_range
    n = int(hit.sum()) + int(hit.sum() if not show_misses else len(r))
    if scene.ngeom + n > scene.maxgeom:
        raise ValueError(f"the scene has room for {scene.maxgeom - scene.ngeom} more geoms, the beams need {n}")
    ends = o + r[:, None] * d
    eye = np.eye(3).ravel()
    start = scene.ngeom
    for i in range(len(r)):
        if not hit[i] and not show_misses:
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), eye,
                            np.asarray(ray_rgba if hit[i] else miss_rgba, np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, line_width, o[i], ends[i])
        scene.ngeom += 1
        if hit[i]:
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, hit_radius), ends[i], eye,
                                np.asarray(hit_rgba, np.float32))
            scene.ngeom += 1
    return scene.ngeom - start


class _EglRenderer:
    """Offscreen rendering on an EGL context: the subset of ``mujoco.Renderer`` that the sonar pictures use."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int, max_geom: int = 10000):
        from mujoco.egl import GLContext

        self._model = model
        self._gl = GLContext(width, height)
        self._gl.make_current()
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._opt, self._pert = mujoco.MjvOption(), mujoco.MjvPerturb()
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)

    def update_scene(self, data: mujoco.MjData, camera) -> None:
        mujoco.mjv_updateScene(self._model, data, self._opt, self._pert, camera, mujoco.mjtCatBit.mjCAT_ALL,
                               self.scene)

    def render(self) -> np.ndarray:
        self._gl.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._con)
        rgb = np.empty((self._rect.height, self._rect.width, 3), np.uint8)
        mujoco.mjr_readPixels(rgb, None, self._rect, self._con)
        return rgb[::-1]

    def close(self) -> None:
        self._con.free()
        self._gl.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int):
    """``mujoco.Renderer(model, height, width)``, or an equivalent on EGL where MuJoCo picked GLFW on a Linux
    without a display: MuJoCo chooses its GL backend from ``MUJOCO_GL`` once, at ``import mujoco``, before any
    code of this package can set the variable."""
    backend = getattr(getattr(mujoco, "GLContext", None), "__module__", "")
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if platform.system() == "Linux" and not display and backend.endswith("glfw"):
        return _EglRenderer(model, height, width)
    return mujoco.Renderer(model, height, width)
