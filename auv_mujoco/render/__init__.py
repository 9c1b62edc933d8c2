"""Videos of AUV episodes, headless: ``render_video`` (MP4, GIF, PNG frames), the smooth chase camera, the sonar /
HUD overlay, marine snow and the GL backend selection (EGL, OSMesa fallback). Command line: ``auv-mujoco render``
(:mod:`auv_mujoco.render.cli`).

Names are imported on first use, so that registering the command line stays cheap.
"""

import importlib

_EXPORTS = {
    "render_video": "video", "Recorder": "video", "OffscreenRenderer": "backend", "GLBackendError": "backend",
    "ChaseCamera": "camera", "FixedCamera": "camera", "make_camera": "camera", "MarineSnow": "snow",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"auv_mujoco.render.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'auv_mujoco.render' has no attribute '{name}'")
