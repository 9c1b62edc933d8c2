"""Headless OpenGL for offscreen rendering: EGL by default, OSMesa as fallback, a clear error when neither works.

MuJoCo picks its GL platform once, from ``MUJOCO_GL``, when ``mujoco`` is first imported, and PyOpenGL binds its
platform (``PYOPENGL_PLATFORM``) once as well; a process cannot switch from EGL to OSMesa afterwards. So:

* in this process :func:`open_gl` tries MuJoCo's own choice (``MUJOCO_GL``), and EGL when MuJoCo picked GLFW on a
  Linux without a display (``mujoco`` imported before ``auv_mujoco`` set ``MUJOCO_GL=egl``);
* :func:`probe` tries a backend in a fresh Python process; the ``auv-mujoco render`` command re-runs itself with
  ``MUJOCO_GL=osmesa`` when EGL fails here and OSMesa works there;
* when nothing works, :class:`GLBackendError` (a ``RuntimeError``) names the system packages to install.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import mujoco
import numpy as np

#: Backends tried in a fresh process, in order, after the in-process attempt failed.
FALLBACKS = ("osmesa",)

PACKAGES = ("install the system packages for headless OpenGL - Debian/Ubuntu: `apt-get install libegl1 "
            "libgl1-mesa-dri` (EGL on Mesa llvmpipe, CPU) or `apt-get install libosmesa6` (OSMesa, used with "
            "MUJOCO_GL=osmesa); Fedora: `dnf install mesa-libEGL mesa-dri-drivers` or `mesa-libOSMesa`")


class GLBackendError(RuntimeError):
    """No OpenGL backend can create an offscreen context; the message says what was tried and what to install.

    ``errors``: one line per backend tried in this process; ``fallbacks``: (backend, reason) tried in fresh ones.
    """

    def __init__(self, errors, fallbacks=()):
        self.errors, self.fallbacks = list(errors), list(fallbacks)
        super().__init__(error_message(self.errors, self.fallbacks))


def _chosen_backend() -> str:
    """The platform MuJoCo bound at import: 'egl', 'osmesa', 'glfw', ... or 'missing' (its import failed)."""
    cls = getattr(mujoco, "GLContext", None)
    module = getattr(cls, "__module__", "") or ""
    if cls is None or cls.__name__ == "_MissingGLContext":
        return "missing"
    return module.rsplit(".", 1)[-1]


def _candidates() -> list[tuple[str, object]]:
    """(name, loader of a GLContext class) to try in this process, in order."""
    chosen = _chosen_backend()
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    out = []
    if chosen in ("egl", "osmesa", "cgl", "wgl") or (chosen == "glfw" and (display or platform.system() != "Linux")):
        out.append((chosen, lambda: mujoco.GLContext))
    elif platform.system() == "Linux" and os.environ.get("PYOPENGL_PLATFORM", "egl").lower() == "egl":
        def _egl():
            from mujoco.egl import GLContext

            return GLContext

        out.append(("egl", _egl))
    return out


class GL:
    """An offscreen GL context with MuJoCo's render context for ``model`` (``width`` x ``height`` at most)."""

    def __init__(self, name: str, context, mjr_context: mujoco.MjrContext):
        self.name, self.context, self.mjr = name, context, mjr_context

    def free(self) -> None:
        if self.mjr is not None:
            self.context.make_current()
            self.mjr.free()
            self.mjr = None
        if self.context is not None:
            self.context.free()
            self.context = None


def open_gl(model: mujoco.MjModel, width: int, height: int) -> GL:
    """Create the GL and MuJoCo render contexts; :class:`GLBackendError` when no in-process backend works."""
    errors = []
    for name, load in _candidates():
        ctx = None
        try:
            ctx = load()(width, height)
            ctx.make_current()
            mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, mjr)
            return GL(name, ctx, mjr)
        except Exception as exc:  # ImportError, RuntimeError, mujoco.FatalError, PyOpenGL errors: all mean "no"
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
            if ctx is not None:
                try:
                    ctx.free()
                except Exception:  # noqa: BLE001 - the context is unusable anyway
                    pass
    if not errors:
        errors.append(f"MuJoCo bound GL platform '{_chosen_backend()}' (MUJOCO_GL="
                      f"{os.environ.get('MUJOCO_GL', '')!r}), which cannot render without a display")
    raise GLBackendError(errors)


def error_message(errors, fallbacks_tried=()) -> str:
    """The one-paragraph error: what failed in this process, what failed in a fresh one, what to install."""
    text = "no OpenGL backend can render offscreen here (" + "; ".join(errors) + ")"
    for name, err in fallbacks_tried:
        text += f"; MUJOCO_GL={name} in a fresh process: {err}"
    return text + ". To fix: " + PACKAGES + "."


def check(width: int = 16, height: int = 16) -> str:
    """Name of the backend that works in this process (a context is created and freed); or GLBackendError."""
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    gl = open_gl(model, width, height)
    gl.free()
    return gl.name


_PROBE = """
import ctypes.util, os, sys
lib = {'egl': 'EGL', 'osmesa': 'OSMesa'}.get(os.environ.get('MUJOCO_GL', ''))
if lib and not ctypes.util.find_library(lib):
    sys.exit('lib' + lib + ' not found')
import mujoco
ctx = mujoco.GLContext(16, 16)
ctx.make_current()
con = mujoco.MjrContext(mujoco.MjModel.from_xml_string('<mujoco/>'), 150)
con.free(); ctx.free()
print('ok')
"""


def backend_env(name: str) -> dict:
    """The environment of a fresh process that uses backend ``name``."""
    env = dict(os.environ, MUJOCO_GL=name)
    if name in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = name
    else:
        env.pop("PYOPENGL_PLATFORM", None)
    return env


def probe(name: str, timeout: float = 120.0) -> str | None:
    """Try backend ``name`` in a fresh Python process: ``None`` when it renders, else the reason."""
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], env=backend_env(name), capture_output=True, text=True,
                             timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{type(exc).__name__}: {exc}"
    if res.returncode == 0 and res.stdout.strip().endswith("ok"):
        return None
    lines = [ln for ln in (res.stderr or res.stdout).strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {res.returncode}"


# The underwater look (fog on, MuJoCo's own rangefinder rays off) is the models', shared with dm_control's render.
from auv_mujoco.vehicles import PHYSICS_RENDER_FLAGS, RENDER_FLAGS, VIS_FLAGS_OFF  # noqa: E402, F401


class OffscreenRenderer:
    """Render a model's scene to RGB arrays with its own visual settings (fog, haze, headlight, textures),
    :data:`RENDER_FLAGS` on and :data:`VIS_FLAGS_OFF` off (the same pixels as dm_control's ``physics.render``
    with those settings).

    ``update(data, camera)`` builds the scene for a ``mujoco.MjvCamera``; extra geoms (sonar beams) may be appended
    to :attr:`scene` before ``render()``. ``samples``: MSAA samples (None: the model's ``offsamples``, 4 in the
    vehicle scenes). One renderer per video; ``close()`` frees the GL context.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, samples: int | None = None,
                 max_geom: int = 10000):
        # The offscreen buffer gets exactly the frame size (MSAA resolves and clears cover the whole buffer, so the
        # model's 1280 x 720 would cost a small video as much as a large one); the model's values are restored.
        vis, quality = model.vis.global_, model.vis.quality
        saved = vis.offwidth, vis.offheight, quality.offsamples
        vis.offwidth, vis.offheight = width, height
        if samples is not None:
            quality.offsamples = int(samples)
        try:
            self.gl = open_gl(model, width, height)
        finally:
            vis.offwidth, vis.offheight, quality.offsamples = saved
        self.model, self.width, self.height = model, width, height
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        for flag, on in RENDER_FLAGS.items():
            self.scene.flags[flag] = on
        self.option, self._pert = mujoco.MjvOption(), mujoco.MjvPerturb()
        for flag in VIS_FLAGS_OFF:
            self.option.flags[flag] = 0
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), np.uint8)

    @property
    def backend(self) -> str:
        return self.gl.name

    def update(self, data: mujoco.MjData, camera: mujoco.MjvCamera) -> None:
        mujoco.mjv_updateScene(self.model, data, self.option, self._pert, camera, mujoco.mjtCatBit.mjCAT_ALL,
                               self.scene)

    def upload_hfields(self) -> None:
        """Copy the model's heightfields to the GL context again (tasks that redraw the terrain per episode)."""
        self.gl.context.make_current()
        for h in range(self.model.nhfield):
            mujoco.mjr_uploadHField(self.model, self.gl.mjr, h)

    def render(self) -> np.ndarray:
        """The scene as a new (height, width, 3) uint8 array, top row first."""
        self.gl.context.make_current()
        mujoco.mjr_render(self._rect, self.scene, self.gl.mjr)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self.gl.mjr)
        return np.flipud(self._rgb).copy()

    def close(self) -> None:
        if self.gl is not None:
            self.gl.free()
            self.gl = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
