"""Videos of AUV episodes, headless: ``render_video`` (MP4, GIF, PNG frames), the smooth chase camera, the sonar /
HUD overlay and the GL backend selection (EGL, OSMesa fallback). Command line: ``auv-mujoco render``."""

from auv_mujoco.render.backend import GLBackendError, OffscreenRenderer
from auv_mujoco.render.camera import ChaseCamera, FixedCamera, make_camera
from auv_mujoco.render.video import Recorder, render_video

__all__ = ["render_video", "Recorder", "OffscreenRenderer", "GLBackendError", "ChaseCamera", "FixedCamera",
           "make_camera"]
