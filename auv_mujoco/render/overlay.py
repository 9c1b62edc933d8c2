"""``--overlay``: the sonar beams drawn into the 3-D scene and a HUD drawn onto the frame.

HUD lines: simulated time, depth, altitude (when the physics has ``altitude()``), speed through the water, each
hydrodynamic actuator's lagged state (control surfaces in deg, rotor speed in the model's unit) and the reward
(last control step and episode return).
"""

from __future__ import annotations

import math
from functools import lru_cache

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

#: Rotor-speed unit of each hydrodynamic model (``hydro/model`` in the MJCF).
ROTOR_UNITS = {"healey1993": "rpm", "uuvsim": "rad/s"}


def _model_text(model: mujoco.MjModel, name: str) -> str:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        return ""
    adr, size = model.text_adr[i], model.text_size[i]
    return bytes(model.text_data[adr:adr + size]).split(b"\0", 1)[0].decode()


class Sonar:
    """The model's multibeam sonar (``sonar/beam_*`` rangefinders), or ``None`` from :meth:`of` without one."""

    def __init__(self, reader):
        self.reader = reader

    @classmethod
    def of(cls, model: mujoco.MjModel, name: str = "sonar"):
        from auv_mujoco.sensors import Multibeam, MultibeamReader

        try:
            Multibeam.from_model(model, name)
        except ValueError:
            return None
        return cls(MultibeamReader(model, name=name))

    def draw(self, scene: mujoco.MjvScene, pose_data: mujoco.MjData, sensor_data: mujoco.MjData) -> int:
        """Beams from the mount in ``pose_data`` (the frame's poses) with the ranges of ``sensor_data`` (the last
        sonar reading, noise-free); returns the number of geoms added (0 when the scene is full)."""
        from auv_mujoco.sensors.draw import draw_beams

        origins, dirs = self.reader.rays(pose_data)
        ranges = sensor_data.sensordata[self.reader.sensor_adr]
        max_range = self.reader.max_range
        ranges = np.where(ranges < 0.0, max_range, np.minimum(ranges, max_range))
        try:
            return draw_beams(scene, origins, dirs, ranges, max_range, line_width=2.0)
        except ValueError:
            return 0


def actuator_labels(model: mujoco.MjModel, actuator_ids) -> list[tuple[str, float, str]]:
    """(name, scale, unit) per hydrodynamic actuator: hinge joints in deg, rotors in the model's unit."""
    rotor = ROTOR_UNITS.get(_model_text(model, "hydro/model"), "")
    out = []
    for a in actuator_ids:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, int(a)) or f"actuator {a}"
        hinge = (model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                 and model.jnt_type[model.actuator_trnid[a, 0]] == mujoco.mjtJoint.mjJNT_HINGE)
        out.append((name, math.degrees(1.0), "deg") if hinge else (name, 1.0, rotor))
    return out


def hud_lines(physics, t: float, reward: float | None, episode_return: float, labels, title: str = "") -> list[str]:
    """The HUD text for ``physics`` (an :class:`~auv_mujoco.tasks.base.AUVPhysics`) at simulated time ``t``."""
    lines = [title] if title else []
    lines += [f"t         {t:8.2f} s", f"depth     {physics.depth():8.2f} m"]
    if callable(getattr(physics, "altitude", None)):
        lines.append(f"altitude  {physics.altitude():8.2f} m")
    lines.append(f"speed     {physics.speed():8.2f} m/s")
    for (name, scale, unit), value in zip(labels, physics.actuator_states()):
        lines.append(f"{name[:9]:9s} {value * scale:8.1f} {unit}")
    lines.append("reward    " + ("       -" if reward is None else f"{reward:8.3f}"))
    lines.append(f"return    {episode_return:8.1f}")
    return lines


@lru_cache(maxsize=8)
def _font(size: int):
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError, ImportError):  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def draw_hud(frame: np.ndarray, lines, corner=(0.015, 0.02)) -> np.ndarray:
    """Draw ``lines`` in a darkened box at the top-left of ``frame`` (uint8 RGB, edited in place and returned)."""
    h, w = frame.shape[:2]
    font = _font(max(8, int(round(h / 34))))
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    x0, y0 = int(corner[0] * w), int(corner[1] * h)
    boxes = [draw.textbbox((0, 0), ln, font=font) for ln in lines]
    step = max(b[3] - b[1] for b in boxes) * 1.3 if boxes else 0
    pad = max(2, int(step * 0.35))
    x1 = min(w, x0 + max((b[2] for b in boxes), default=0) + 2 * pad)
    y1 = min(h, int(y0 + step * len(lines) + 2 * pad))
    region = np.asarray(img)[y0:y1, x0:x1].astype(np.uint16)
    img.paste(Image.fromarray((region * 2 // 5).astype(np.uint8)), (x0, y0))
    for i, ln in enumerate(lines):
        draw.text((x0 + pad, y0 + pad + i * step), ln, fill=(235, 245, 245), font=font)
    frame[...] = np.asarray(img)
    return frame
