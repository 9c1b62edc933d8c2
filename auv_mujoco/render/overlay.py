"""``--overlay``: the sonar beams drawn into the 3-D scene, a HUD drawn onto the frame, and the imaging sonar's fan
inset where the task has one (``task_kwargs`` ``imaging``).

HUD lines: simulated time, depth, altitude (when the physics has ``altitude()``), speed through the water, each
hydrodynamic actuator's lagged state (control surfaces in deg, rotor speed in the model's unit) and the reward
(last control step and episode return).
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from auv_mujoco.hydro.model import params

#: Rotor-speed unit of each hydrodynamic model (``hydro_model`` in the MJCF).
ROTOR_UNITS = {"healey1993": "rpm", "uuvsim": "rad/s"}


class Sonar:
    """The model's multibeam sonar (``sonar_beam_*`` rangefinders), or ``None`` from :meth:`of` without one."""

    def __init__(self, reader):
        self.reader = reader

    @classmethod
    def of(cls, model: mujoco.MjModel, name: str = "sonar"):
        from auv_mujoco.sensors import Multibeam, MultibeamReader

        try:
            Multibeam.from_model(model, name)
        except params.ParameterError:
            raise  # a sonar saved with the old names: the rename error, not a silently missing overlay
        except ValueError:
            return None
        return cls(MultibeamReader(model, name=name))

    def draw(self, scene: mujoco.MjvScene, pose_data: mujoco.MjData, sensor_data: mujoco.MjData) -> int:
        """The beams that have an echo, as rays from the mount in ``pose_data`` (the frame's poses) to a dot at the
        echo, with the ranges of ``sensor_data`` (noise-free); misses are not drawn (225 rays to 40 m would hide the
        scene). Returns the number of geoms added (0 when the scene is full)."""
        from auv_mujoco.sensors.draw import draw_beams

        origins, dirs = self.reader.rays(pose_data)
        ranges = self.reader.echo_ranges(sensor_data).ravel()  # each beam's nearest echo (over its cone, if any)
        max_range = self.reader.max_range
        try:
            return draw_beams(scene, origins, dirs, ranges, max_range, line_width=2.0, show_misses=False)
        except ValueError:
            return 0


def actuator_labels(model: mujoco.MjModel, actuator_ids) -> list[tuple[str, float, str]]:
    """(name, scale, unit) per hydrodynamic actuator: hinge joints in deg, rotors in the model's unit."""
    rotor = ROTOR_UNITS.get(params.text(model, params.custom_name("model"), default=""), "")
    out = []
    for a in actuator_ids:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, int(a)) or f"actuator {a}"
        hinge = (model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                 and model.jnt_type[model.actuator_trnid[a, 0]] == mujoco.mjtJoint.mjJNT_HINGE)
        out.append((name, math.degrees(1.0), "deg") if hinge else (name, 1.0, rotor))
    return out


def hud_lines(physics, t: float, reward: float | None, episode_return: float, labels, title: str = "") -> list[str]:
    """The HUD text for ``physics`` (an :class:`~auv_mujoco.tasks.base.AUVPhysics`) at simulated time ``t``."""
    rows = [("t", f"{t:.2f}", "s"), ("depth", f"{physics.depth():.2f}", "m")]
    if callable(getattr(physics, "altitude", None)):
        rows.append(("altitude", f"{physics.altitude():.2f}", "m"))
    rows.append(("speed", f"{physics.speed():.2f}", "m/s"))
    states = physics.actuator_states()
    rows += [(name, f"{value * scale:.1f}", unit) for (name, scale, unit), value in zip(labels, states)]
    rows += [("reward", "-" if reward is None else f"{reward:.3f}", ""), ("return", f"{episode_return:.1f}", "")]
    wn, wv = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    return ([title] if title else []) + [f"{n:<{wn}} {v:>{wv}} {u}".rstrip() for n, v, u in rows]


class _Glyphs:
    """Monospaced glyph masks of one font size, rendered once and composed with numpy (a FreeType call per
    character and frame would cost several ms per HUD)."""

    def __init__(self, size: int):
        self.font = _font(size)
        asc, desc = self.font.getmetrics()
        self.height, self.step = asc + desc, int(round(1.2 * (asc + desc)))
        self.advance = self.font.getlength("M")
        self.width = int(np.ceil(self.advance)) + 1
        self._masks, self._lines = {}, {}

    def mask(self, ch: str) -> np.ndarray:
        m = self._masks.get(ch)
        if m is None:
            img = Image.new("L", (self.width, self.height))
            ImageDraw.Draw(img).text((0, 0), ch, fill=255, font=self.font)
            m = self._masks[ch] = np.asarray(img, np.float32) / 255.0
        return m

    def line_width(self, text: str) -> int:
        return int(np.ceil(self.advance * len(text))) + 1

    def line(self, text: str) -> np.ndarray:
        """Coverage (height, line_width) of one line of text; the last 512 lines are cached (most HUD lines
        repeat from frame to frame)."""
        m = self._lines.get(text)
        if m is None:
            m = np.zeros((self.height, self.line_width(text)), np.float32)
            for i, ch in enumerate(text):
                if ch != " ":
                    g = self.mask(ch)
                    cx = int(round(i * self.advance))
                    np.maximum(m[:, cx:cx + g.shape[1]], g[:, :m.shape[1] - cx], out=m[:, cx:cx + g.shape[1]])
            if len(self._lines) >= 512:
                self._lines.pop(next(iter(self._lines)))
            self._lines[text] = m
        return m

    def draw(self, alpha: np.ndarray, x: int, y: int, text: str) -> None:
        """Add ``text`` to the coverage image ``alpha`` (h, w) at (x, y), clipped to it."""
        m = self.line(text)
        hh, ww = min(m.shape[0], alpha.shape[0] - y), min(m.shape[1], alpha.shape[1] - x)
        if hh > 0 and ww > 0:
            np.maximum(alpha[y:y + hh, x:x + ww], m[:hh, :ww], out=alpha[y:y + hh, x:x + ww])


@lru_cache(maxsize=8)
def _glyphs(size: int) -> _Glyphs:
    return _Glyphs(size)


@lru_cache(maxsize=8)
def _font(size: int):
    """DejaVu Sans Mono (shipped with matplotlib) at ``size`` px, else Pillow's default font."""
    try:
        import matplotlib

        path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSansMono.ttf"
        return ImageFont.truetype(str(path), size)
    except (ImportError, OSError):
        try:
            return ImageFont.load_default(size=size)
        except (TypeError, OSError, ImportError):  # Pillow without FreeType: the fixed bitmap font
            return ImageFont.load_default()


TEXT_RGB = np.array([235.0, 245.0, 245.0], np.float32)


def draw_hud(frame: np.ndarray, lines, corner=(0.015, 0.02)) -> np.ndarray:
    """Draw ``lines`` in a darkened box at the top-left of ``frame`` (uint8 RGB, edited in place and returned)."""
    h, w = frame.shape[:2]
    g = _glyphs(max(8, int(round(h / 40))))
    pad = max(2, g.step // 3)
    x0, y0 = int(corner[0] * w), int(corner[1] * h)
    x1 = min(w, x0 + max((g.line_width(ln) for ln in lines), default=0) + 2 * pad)
    y1 = min(h, y0 + g.step * len(lines) + 2 * pad)
    if x1 <= x0 or y1 <= y0:
        return frame
    alpha = np.zeros((y1 - y0, x1 - x0), np.float32)
    for i, ln in enumerate(lines):
        g.draw(alpha, pad, pad + i * g.step, ln)
    box = frame[y0:y1, x0:x1].astype(np.float32) * 0.4
    a = alpha[..., None]
    frame[y0:y1, x0:x1] = (box * (1.0 - a) + TEXT_RGB * a).astype(np.uint8)
    return frame


@lru_cache(maxsize=8)
def _fan_cells(n_bins: int, n_beams: int, fov_deg: float, width: int) -> tuple[np.ndarray, np.ndarray, int]:
    """For an inset ``width`` px wide showing a fan of ``fov_deg``: the cell (bin * n_beams + beam) under each pixel,
    -1 outside the fan, as a flat array, and the inset's height."""
    half = math.radians(fov_deg) / 2
    radius = width / (2 * math.sin(half)) if half < math.pi / 2 else width / 2
    height = int(math.ceil(radius))
    y, x = np.mgrid[0:height, 0:width]
    dx, dy = x + 0.5 - width / 2, height - (y + 0.5)  # the apex at the bottom centre, range upwards
    r, bearing = np.hypot(dx, dy) / radius, np.arctan2(-dx, dy)  # + bearing: port, to the left
    inside = (r < 1.0) & (np.abs(bearing) <= half)
    beam = np.clip(((half - bearing) / (2 * half) * n_beams).astype(int), 0, n_beams - 1)
    cell = np.where(inside, np.clip((r * n_bins).astype(int), 0, n_bins - 1) * n_beams + beam, -1)
    return cell.ravel(), inside.ravel(), height


def draw_imaging(frame: np.ndarray, image: np.ndarray, fov_deg: float, corner=(0.985, 0.98),
                 size: float = 0.3) -> np.ndarray:
    """The imaging sonar's frame ``image`` (n_bins, n_beams) as its fan, in decibels below its brightest cell (40 dB
    shown), inset at the bottom-right of ``frame`` (uint8 RGB, edited in place and returned)."""
    h, w = frame.shape[:2]
    width = max(16, int(size * w))
    cell, inside, height = _fan_cells(image.shape[0], image.shape[1], float(fov_deg), width)
    x1, y1 = int(corner[0] * w), int(corner[1] * h)
    x0, y0 = x1 - width, y1 - height
    if x0 < 0 or y0 < 0:
        return frame
    top = max(float(image.max()), 1e-12)
    level = np.clip(1.0 + np.log10(np.maximum(image.ravel(), top * 1e-4) / top) / 4.0, 0.0, 1.0)  # 0 at -40 dB
    v = np.where(inside, level[np.maximum(cell, 0)], 0.0)
    rgb = np.stack([v, 0.63 * v, 0.4 * v], -1).reshape(height, width, 3) * 255.0  # a copper ramp
    region = frame[y0:y1, x0:x1].astype(np.float32)
    a = inside.reshape(height, width, 1) * 0.85
    frame[y0:y1, x0:x1] = (region * (1.0 - a) + rgb * a).astype(np.uint8)
    return frame
