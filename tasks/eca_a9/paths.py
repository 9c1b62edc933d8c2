"""Random 3-D reference paths for the ECA A9 trajectory task (:mod:`auv_mujoco.tasks.eca_a9.task`)."""

from __future__ import annotations

import math

import numpy as np

from auv_mujoco.tasks.eca_a9.base import START


def _rot_z(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


TABLE_POINTS = 4001  # the figure eight's arc-length table: t on a uniform grid of [0, 2 pi]
LEMNISCATE_T = np.linspace(0.0, 2 * math.pi, TABLE_POINTS)
KINDS = ("line", "circle", "helix", "lemniscate")


class Path:
    """A random 3-D path from ``origin`` parameterised by arc length ``s`` (m): :meth:`point`, :meth:`tangent`.

    Kinds (local frame, then turned by a random yaw): ``line`` climbing at up to +-``max_slope`` rad; ``circle``
    of radius ``radius`` m; ``helix``: the circle climbing or diving at ``climb`` rad; ``lemniscate``: Gerono's
    figure eight ``(A sin t, A/2 sin 2t, H sin t)`` with ``A`` in ``size`` m and ``|H| <= height`` m, its arc
    length tabulated. Curvature radii >= 8 m (0.21 A for the figure eight): the A9 turns on 10 m at 0.05 rad of
    yaw fin, 3 m at 0.17 rad, so the paths leave authority for depth and disturbances.
    """

    KINDS, TABLE_POINTS = KINDS, TABLE_POINTS

    def __init__(self, random, origin=START, kinds=KINDS, max_slope=0.15, radius=(20.0, 40.0),
                 climb=(0.05, 0.15), size=(40.0, 60.0), height=5.0):
        self.kind = kinds[random.randint(len(kinds))]
        self.origin = np.asarray(origin, dtype=float)
        self.R = _rot_z(random.uniform(-math.pi, math.pi))
        self.turn = 1.0 if random.uniform() < 0.5 else -1.0
        self._one = None  # parameters() as one world's arrays, for path_frame
        if self.kind == "line":
            g = random.uniform(-max_slope, max_slope)
            self._dir = np.array([math.cos(g), 0.0, math.sin(g)])
        elif self.kind in ("circle", "helix"):
            self.radius = random.uniform(*radius)
            self.climb = random.choice((-1.0, 1.0)) * random.uniform(*climb) if self.kind == "helix" else 0.0
        else:
            self.A, self.H = random.uniform(*size), random.uniform(-height, height)
            t = LEMNISCATE_T
            speed = np.linalg.norm(self._lemniscate(t)[1], axis=-1)
            self._s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])

    def _lemniscate(self, t):
        return _lemniscate(self.A, self.H, self.turn, t, np)

    def frame(self, s):
        """World point (m) and unit tangent at arc length ``s``."""
        if self._one is None:
            self._one = {k: np.asarray(v, dtype=float)[None] for k, v in self.parameters().items()}
        p, d = path_frame(self._one, np.array([float(s)]), np)
        return p[0], d[0]

    def point(self, s):
        return self.frame(s)[0]

    def tangent(self, s):
        return self.frame(s)[1]

    def parameters(self) -> dict:
        """Every number :meth:`frame` reads, with the other kinds' entries neutral (a batch of paths of mixed kinds
        holds one array per entry): ``kind`` (index into :data:`KINDS`), ``origin``, ``R``, ``turn``, the line's
        ``dir``, the circle's and helix's ``radius`` and ``climb``, the figure eight's ``A``, ``H`` and ``s_table``
        (arc length at each point of the grid)."""
        return {"kind": self.KINDS.index(self.kind), "origin": self.origin, "R": self.R, "turn": self.turn,
                "dir": getattr(self, "_dir", np.zeros(3)), "radius": getattr(self, "radius", 1.0),
                "climb": getattr(self, "climb", 0.0), "A": getattr(self, "A", 0.0), "H": getattr(self, "H", 0.0),
                "s_table": getattr(self, "_s", np.zeros(self.TABLE_POINTS))}


def _lemniscate(A, H, turn, t, xp):
    """Gerono's figure eight at parameter ``t``: point and derivative d/dt, (..., 3) each."""
    p = xp.stack([A * xp.sin(t), turn * A / 2 * xp.sin(2 * t), H * xp.sin(t)], axis=-1)
    return p, xp.stack([A * xp.cos(t), turn * A * xp.cos(2 * t), H * xp.cos(t)], axis=-1)


def _figure_eight_parameter(s_table, grid, x, rows, xp):
    """The figure eight's ``t`` at arc lengths ``x`` (N,) of each world's table ``s_table`` (N, P) over ``grid``
    (P,), in the worlds ``rows`` (bool, N; others 0): ``np.interp``'s linear interpolation, its interval (the last
    table point at or below ``x``) and its formula, for every world at once."""
    if xp is np:  # numpy has no row-wise searchsorted: count the points at or below x
        k = np.clip((s_table <= x[:, None]).sum(-1), 1, s_table.shape[1] - 1)[:, None]
        s0, s1 = np.take_along_axis(s_table, k - 1, 1), np.take_along_axis(s_table, k, 1)
    else:
        k = xp.searchsorted(s_table, x[:, None], right=True).clamp(1, s_table.shape[1] - 1)
        s0, s1 = s_table.gather(1, k - 1), s_table.gather(1, k)
    t0, t1 = grid[k - 1], grid[k]
    span = xp.where(rows[:, None], s1 - s0, 1.0)  # another kind's table is all 0
    return xp.where(rows, ((t1 - t0) / span * (x[:, None] - s0) + t0)[:, 0], 0.0)


def path_frame(params: dict, s, xp, grid=LEMNISCATE_T):
    """World point (m) and unit tangent, (N, 3) each, of N paths at arc lengths ``s`` (N,): ``params`` holds each
    :meth:`Path.parameters` entry with a leading world axis (paths of mixed kinds); ``grid``: :data:`LEMNISCATE_T`
    as an array of ``xp``."""
    kind, turn = params["kind"], params["turn"]
    line, eight = kind == KINDS.index("line"), kind == KINDS.index("lemniscate")
    p_line, d_line = s[:, None] * params["dir"], params["dir"]
    r, g = params["radius"], params["climb"]
    cg, sg = xp.cos(g), xp.sin(g)
    th = s * cg / r
    p_circle = xp.stack([r * xp.sin(th), turn * r * (1 - xp.cos(th)), s * sg], axis=-1)
    d_circle = xp.stack([cg * xp.cos(th), turn * cg * xp.sin(th), sg], axis=-1)
    length = xp.where(eight, params["s_table"][:, -1], 1.0)  # another kind's table is all 0
    t = _figure_eight_parameter(params["s_table"], grid, xp.remainder(s, length), eight, xp)
    p_eight, d_eight = _lemniscate(params["A"], params["H"], turn, t, xp)
    d_eight = d_eight / xp.where(eight, xp.linalg.norm(d_eight, axis=-1), 1.0)[:, None]
    pick = lambda a, b, c: xp.where(line[:, None], a, xp.where(eight[:, None], c, b))  # noqa: E731
    p, d = pick(p_line, p_circle, p_eight), pick(d_line, d_circle, d_eight)
    R = params["R"]  # matmul: each world's product rounds as one 3 x 3 product does
    return params["origin"] + xp.matmul(R, p[:, :, None])[:, :, 0], xp.matmul(R, d[:, :, None])[:, :, 0]
