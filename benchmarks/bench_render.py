"""Video rendering speed on the CPU renderer (EGL on Mesa llvmpipe): frames per second at 640 x 480 and 1280 x 720.

    python benchmarks/bench_render.py [--seconds 6] [--samples 0 4] [--overlay]

Per size and MSAA setting, two figures (median of ``--repeat`` runs):

* ``video``: the whole ``auv-mujoco render`` pipeline, ``render_video`` on seafloor_following/paper with the PID
  baseline into an MP4 (physics substeps, pose interpolation, chase camera, GL render and read-back, HUD with
  ``--overlay``, H.264 encoding in the ffmpeg child process): frames written / wall time;
* ``render``: ``OffscreenRenderer.update`` + ``render`` alone on a fixed state, with its CPU time per frame (this
  process, llvmpipe's threads included), which depends less on what else the machine runs.

The machine's load average is printed with the table: on a shared machine the figures fall with the load.
Target: at least 10 frames/s at 640 x 480 (``video``, default settings: no MSAA).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import auv_mujoco  # noqa: F401 - sets MUJOCO_GL=egl before mujoco is imported
from auv_mujoco.render.backend import OffscreenRenderer
from auv_mujoco.render.camera import ChaseCamera
from auv_mujoco.render.video import render_video

SIZES = ((640, 480), (1280, 720))
TASK = "seafloor_following/paper"


def gl_renderer_name() -> str:
    from auv_mujoco.tasks.gym_env import AUVEnv

    env = AUVEnv("seafloor_following", "paper")
    r = OffscreenRenderer(env.physics.model.ptr, 64, 64)
    try:
        from OpenGL import GL

        r.gl.context.make_current()
        name = GL.glGetString(GL.GL_RENDERER).decode()
    except Exception as exc:  # noqa: BLE001 - informative only
        name = f"unknown ({type(exc).__name__})"
    backend = r.backend
    r.close()
    env.close()
    return f"{backend}: {name}"


def render_only(width: int, height: int, samples: int, n: int = 40) -> tuple[float, float]:
    """(frames/s, CPU ms per frame of this process: llvmpipe's threads included) of update + render."""
    from auv_mujoco.tasks.gym_env import AUVEnv

    env = AUVEnv("seafloor_following", "paper")
    env.reset(seed=0)
    ph = env.physics
    r = OffscreenRenderer(ph.model.ptr, width, height, samples)
    cam = ChaseCamera(ph.model.ptr, ph.hydro.body_id)
    d = ph.data.ptr
    r.update(d, cam.update(d, np.zeros(3), 1 / 30))
    r.render()
    t, cpu = time.perf_counter(), time.process_time()
    for _ in range(n):
        r.update(d, cam.update(d, np.zeros(3), 1 / 30))
        r.render()
    fps, cpu_ms = n / (time.perf_counter() - t), (time.process_time() - cpu) / n * 1e3
    r.close()
    env.close()
    return fps, cpu_ms


def video_fps(width: int, height: int, samples: int, seconds: float, overlay: bool) -> float:
    from auv_mujoco.tasks import resolve
    from auv_mujoco.tasks.gym_env import AUVEnv
    from auv_mujoco.train.policy import load_policy

    env = AUVEnv(*resolve(TASK))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            s = render_video(env, load_policy("pid", env), Path(tmp) / "bench.mp4", seconds=seconds, width=width,
                             height=height, samples=samples, overlay=overlay)
    finally:
        env.close()
    return s["render_fps"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=6.0, help="simulated seconds per video run (30 fps)")
    ap.add_argument("--samples", type=int, nargs="+", default=[0, 4], help="MSAA settings to time")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--overlay", action="store_true", help="time the video with the HUD")
    args = ap.parse_args(argv)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, {gl_renderer_name()}")
    print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"\n| size | MSAA | video frames/s ({TASK}, pid{', HUD' if args.overlay else ''}) | render-only frames/s "
          "| render-only CPU ms/frame |")
    print("|---|---|---|---|---|")
    for w, h in SIZES:
        for samples in args.samples:
            video = statistics.median(video_fps(w, h, samples, args.seconds, args.overlay) for _ in range(args.repeat))
            runs = [render_only(w, h, samples) for _ in range(args.repeat)]
            only, cpu = statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)
            print(f"| {w} x {h} | {samples} | {video:.1f} | {only:.1f} | {cpu:.0f} |", flush=True)
    print(f"\nload average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
