"""Videos of episodes, true to simulated time, whatever the control step.

Frame ``k`` of an episode shows the state at exactly ``t0 + k / fps`` (``t0``: the reset). The control loop is the
task's own (``AUVEnv.step`` -> dm_control ``Environment.step``), but the physics advances one substep at a time
(the physics' own ``step(1)``, so every substep is what ``step(n)`` does); whenever a substep passes frame times,
those frames are rendered from a pose-only copy of the state interpolated between the two substeps
(``mj_differentiatePos`` / ``mj_integratePos``, exact at substep times). The HUD reads the physics at the end of
that substep (at most one physics step, ``dt``, after the frame time). Rendering never writes to the physics'
``MjData``, so a filmed episode is bit-identical to the same episode without a camera.

Frame ``j`` of the video is shown at ``j / fps``: episodes follow each other, each from its own ``t = 0``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import mujoco
import numpy as np

from auv_mujoco import outputs
from auv_mujoco.render import camera as camera_mod
from auv_mujoco.render import overlay as overlay_mod
from auv_mujoco.render.backend import OffscreenRenderer
from auv_mujoco.render.snow import MarineSnow
from auv_mujoco.render.writers import check_out, is_frame, open_writer


class Recorder:
    """Renders frames of ``env`` (an :class:`~auv_mujoco.tasks.gym_env.AUVEnv`) at ``fps`` into ``sink(frame)``
    while :meth:`attached`; see the module docstring for the timing."""

    def __init__(self, env, renderer: OffscreenRenderer, camera, fps: float, sink, overlay: bool = False,
                 title: str = "", max_frames: int | None = None, snow: MarineSnow | None = None):
        self.env, self.renderer, self.camera, self.fps, self.sink = env, renderer, camera, float(fps), sink
        self.overlay, self.title, self.max_frames, self.snow = overlay, title, max_frames, snow
        ph = env.physics
        self.model, self.data = ph.model.ptr, ph.data.ptr
        self._pose = mujoco.MjData(self.model)
        self._dq = np.zeros(self.model.nv)
        self._sonar = overlay_mod.Sonar.of(self.model) if overlay else None
        self._labels = overlay_mod.actuator_labels(self.model, ph.hydro.actuator_ids) if overlay else []
        self.count = 0  # frames written
        self.t0, self.k, self.reward, self.episode_return = 0.0, 0, None, 0.0

    @property
    def full(self) -> bool:
        return self.max_frames is not None and self.count >= self.max_frames

    @property
    def next_time(self) -> float:
        return self.t0 + self.k / self.fps

    # -- physics hook -------------------------------------------------------------------------------------------
    def attach(self) -> None:
        """Step the physics substep by substep, rendering on the way (until :meth:`detach`)."""
        self.env.physics.step = self._step

    def detach(self) -> None:
        self.env.physics.__dict__.pop("step", None)

    def _step(self, nstep: int = 1) -> None:
        physics, step = self.env.physics, type(self.env.physics).step
        d = self.data
        for _ in range(nstep):
            q0, t_prev = d.qpos.copy(), d.time
            step(physics, 1)
            while not self.full and self.next_time <= d.time + 1e-9:
                span = d.time - t_prev
                alpha = (self.next_time - t_prev) / span if span > 0 else 1.0
                self._frame(q0, min(1.0, max(0.0, alpha)))

    # -- episodes -----------------------------------------------------------------------------------------------
    def begin_episode(self) -> None:
        """Call after the reset: frame 0 of the episode, at the reset state (heightfields uploaded again: a task
        may draw a new terrain per episode)."""
        self.t0, self.k, self.reward, self.episode_return = float(self.data.time), 0, None, 0.0
        self.camera.reset()
        if self.model.nhfield:
            self.renderer.upload_hfields()
        if not self.full:
            self._frame(self.data.qpos.copy(), 1.0)

    def add_reward(self, reward: float) -> None:
        """The reward of the control step just taken (for the HUD)."""
        self.reward = float(reward)
        self.episode_return += float(reward)

    # -- one frame ----------------------------------------------------------------------------------------------
    def _pose_at(self, q0, alpha):
        """The pose data at ``q0 + alpha (q_now - q0)`` (on the configuration manifold)."""
        m, d, p = self.model, self.data, self._pose
        q1 = d.qpos if np.all(np.isfinite(d.qpos)) else q0
        p.qpos[:] = q0
        if alpha > 0.0:
            mujoco.mj_differentiatePos(m, self._dq, 1.0, q0, q1)
            mujoco.mj_integratePos(m, p.qpos, self._dq, alpha)
        if m.nmocap:
            p.mocap_pos[:], p.mocap_quat[:] = d.mocap_pos, d.mocap_quat
        p.time = self.next_time
        mujoco.mj_kinematics(m, p)
        mujoco.mj_comPos(m, p)
        mujoco.mj_camlight(m, p)
        return p

    def _frame(self, q0, alpha) -> None:
        ph = self.env.physics
        pose = self._pose_at(q0, alpha)
        dof = ph.hydro.dof
        cam = self.camera.update(pose, self.data.qvel[dof:dof + 3], 1.0 / self.fps)
        self.renderer.update(pose, cam)
        if self.snow is not None:
            self.snow.advance(ph.hydro.current.velocity, 1.0 / self.fps)
            self.snow.draw(self.renderer.scene, pose.xpos[ph.hydro.body_id])
        if self._sonar is not None:
            self._sonar.draw(self.renderer.scene, pose, self.data)
        frame = self.renderer.render()
        if self.overlay:
            lines = overlay_mod.hud_lines(ph, self.next_time - self.t0, self.reward, self.episode_return,
                                          self._labels, self.title)
            overlay_mod.draw_hud(frame, lines)
            if getattr(ph, "imaging", None) is not None:  # the scan of the last control step, noise-free
                overlay_mod.draw_imaging(frame, ph.imaging.image(self.data), ph.imaging.sonar.fov_horizontal)
        self.sink(frame)
        self.k += 1
        self.count += 1


def _film(env, pol, rec: Recorder, seed: int, episodes: int | None) -> list[dict]:
    """Episodes until ``rec`` is full (``episodes`` None) or ``episodes`` of them; one summary row each."""
    rows = []
    while (episodes is None and not rec.full) or (episodes is not None and len(rows) < episodes):
        s = seed + len(rows)
        flat, _ = env.reset(seed=s)
        reset = getattr(pol, "reset", None)
        if reset is not None:
            reset()
        first = rec.count
        rec.begin_episode()
        done = terminated = False
        while not done and not rec.full:
            flat, reward, terminated, truncated, _ = env.step(pol(flat))
            rec.add_reward(reward)
            done = terminated or truncated
        rows.append(dict(seed=s, frames=rec.count - first, sim_time_s=float(env.physics.data.time - rec.t0),
                         episode_return=rec.episode_return, terminated=bool(terminated), ended=bool(done)))
    return rows


def render_video(env, policy, out="video.mp4", *, seconds: float | None = None, episodes: int | None = None,
                 seed: int = 0, camera: str = "chase", width: int = 1280, height: int = 720, fps: float = 30.0,
                 overlay: bool = False, quality: float = 7.0, samples: int | None = 0, snow: bool = True,
                 progress: bool = False, title: str | None = None) -> dict:
    """Film ``policy`` on ``env`` into ``out`` (video file, ``.gif`` or ``folder/`` of PNGs).

    ``env``: an :class:`~auv_mujoco.tasks.gym_env.AUVEnv` (or a Gymnasium wrapper of one: its ``unwrapped`` is
    filmed); the caller owns it, and it is left open. ``policy``: a callable ``policy(flat_obs) -> action in
    [-1, 1]``, with an optional ``reset()`` (called after each reset) and ``name`` (for the title and the summary),
    as :func:`auv_mujoco.train.policy.load_policy` returns. The command line (:mod:`auv_mujoco.render.cli`)
    resolves task and policy names.

    ``seconds``: exactly ``round(seconds * fps)`` frames, starting episodes with seeds ``seed, seed + 1, ...`` as
    earlier ones end; ``episodes``: that many whole episodes. Neither: 20 s. ``camera``: see
    :mod:`auv_mujoco.render.camera`. ``quality``: imageio-ffmpeg's 1-10. ``samples``: MSAA samples per pixel, 0 by
    default (the model's 4 cost about 2.5x on llvmpipe; None: the model's). ``snow``: marine snow specks
    (:mod:`auv_mujoco.render.snow`). ``title``: the HUD's title (default: task and policy name). Returns a summary:
    frames, duration, per-episode seed / simulated time / return / frames, GL backend, wall time and frames per
    second. ``out`` is written atomically: until the last frame is written, a previous ``out`` stays as it was (and
    stays so when filming fails). Raises :class:`~auv_mujoco.render.backend.GLBackendError` when no GL backend works
    (before ``out`` is written), ValueError on bad settings.
    """
    from auv_mujoco.render.backend import check

    if seconds is not None and episodes is not None:
        raise ValueError("give seconds or episodes, not both")
    if seconds is None and episodes is None:
        seconds = 20.0
    if not 0 < fps < math.inf or width <= 0 or height <= 0:
        raise ValueError(f"fps, width and height must be positive (fps finite), got {fps}, {width}, {height}")
    if (seconds is not None and not 0 < seconds < math.inf) or (episodes is not None and episodes < 1):
        raise ValueError(f"seconds must be > 0 and finite and episodes >= 1, got {seconds}, {episodes}")
    max_frames = int(round(seconds * fps)) if seconds is not None else None
    if max_frames == 0:
        raise ValueError(f"{seconds} s at {fps:g} fps is no frame: give at least {0.5 / fps:.3g} s")
    env = getattr(env, "unwrapped", env)
    task = f"{env.domain}/{env.task_name}"
    name = str(getattr(policy, "name", getattr(policy, "__name__", type(policy).__name__)))
    folder = check_out(out)
    check()
    writer = renderer = rec = bar = None
    # Into a temporary beside ``out``, which replaces it once the whole video is written: a policy or a step that
    # fails half-way (a NaN action) leaves the previous video as it was.
    with outputs.atomic(out, folder=folder, prune=is_frame if folder else None) as tmp:
        try:
            ph = env.physics
            cam = camera_mod.make_camera(ph.model.ptr, camera, ph.hydro.body_id)
            writer = open_writer(tmp, fps, width, height, quality)
            renderer = OffscreenRenderer(ph.model.ptr, width, height, samples)
            backend = renderer.backend
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=max_frames, unit="frame", desc=Path(str(out)).name)

            def sink(frame):
                writer.append(frame)
                if bar is not None:
                    bar.update(1)

            field = MarineSnow.for_camera(camera_mod.ChaseCamera(ph.model.ptr, ph.hydro.body_id).cam.distance, seed)
            rec = Recorder(env, renderer, cam, fps, sink, overlay,
                           f"{task}  {Path(name).name}" if title is None else title, max_frames,
                           field if snow else None)
            rec.attach()
            wall = time.perf_counter()
            rows = _film(env, policy, rec, seed, episodes)
            wall = time.perf_counter() - wall
        finally:
            for closer in (rec and rec.detach, bar and bar.close, writer and writer.close,
                           renderer and renderer.close):
                if closer:
                    closer()
    return dict(out=str(out), task=task, policy=name, frames=rec.count, fps=float(fps),
                duration_s=rec.count / float(fps), width=width, height=height, camera=camera, backend=backend,
                episodes=rows, wall_s=wall, render_fps=rec.count / wall if wall > 0 else float("nan"))
