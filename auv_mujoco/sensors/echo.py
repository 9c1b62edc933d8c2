"""The multibeam's echo model: what a real sonar does to the ideal ranges of its beams, from seeded draws.

Per beam, from the range ``r`` (m) of its nearest ray and the cosine ``c = |dir . normal|`` of that ray's incidence
on the surface it hit (MuJoCo's rangefinder gives both; ``c = 1`` where the model asks for no incidence):

* **detection**: the echo is heard with probability ``P_d = (1 - dropout) c^k exp(-attenuation r)``
  (``k`` = ``incidence_exponent``: Lambert's law of seabed backscatter, intensity ~ cos^2, at ``k = 2``; the
  exponential is the two-way absorption, as OceanSim's ``exp(-0.1 d)``); a beam that hears none reads ``max_range``;
* **range noise**: a heard echo reads ``r (1 + range_noise xi) + range_sigma xi``, ``xi ~ N(0, 1)``: a standard
  deviation ``sigma(r) = range_sigma + range_noise r`` (m);
* **multipath**: a beam that hears no direct echo hears, with probability ``multipath``, the ghost of its hit point
  reflected off the horizontal plane at world height ``multipath_plane`` (m; the sea surface at 0, or a seabed): the
  two-leg range ``(r + |P - O'|) / 2`` of the hit point ``P`` and the sonar's mirror image ``O'``, with the same noise
  (none for a point beyond the plane, which bounds the water);
* **clutter**: each beam, with probability ``clutter_rate / n_beams``, also hears a false echo at a range uniform in
  ``[0, max_range)``, and reads the nearer of the two (a sonar reports the first return): ``clutter_rate`` false
  echoes per scan on average;
* **quantisation**: every reading rounded to a multiple of ``range_resolution`` (m), at most ``max_range``.

Readings are clipped to ``[0, max_range]``. The draws of a scan come from the env's generator in a fixed order
(:func:`draw`): the normal deviates and the detection uniforms of every beam, then, with clutter, two uniforms per
beam, then, with multipath, one; a seed gives the same scan, and with only ``range_noise`` and ``dropout`` set the
readings are bit for bit those of the sonar before this model (``tests/test_echo.py``).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from auv_mujoco.sensors.limits import finite

#: The echo model's own fields of :class:`~auv_mujoco.sensors.multibeam.Multibeam` (beside ``range_noise`` and
#: ``dropout``), stored in a model as the numeric ``<name>_echo`` when any is set; units in :data:`UNITS`.
FIELDS = ("range_sigma", "incidence_exponent", "attenuation", "clutter_rate", "range_resolution", "multipath",
          "multipath_plane")
UNITS = {"range_sigma": "m", "incidence_exponent": "dimensionless", "attenuation": "1/m",
         "clutter_rate": "false echoes per scan", "range_resolution": "m", "multipath": "probability",
         "multipath_plane": "m (world z)"}

#: Named settings of every noise field. "typical": Stonefish's multibeam range noise (sigma = 0.1 m), Lambert's law
#: (k = 2), a commercial multibeam's 5 cm range resolution; its absorption (a third of the echoes lost at 40 m) and
#: clutter (one false echo a scan) are ours. "harsh": OceanSim's absorption exp(-0.1 d) and 0.2 multiplicative
#: noise scale (here 2 % of range), a steeper incidence loss, 5 % dropout, ten false echoes a scan, 20 cm bins.
PRESETS = {
    "ideal": dict(range_noise=0.0, dropout=0.0, range_sigma=0.0, incidence_exponent=0.0, attenuation=0.0,
                  clutter_rate=0.0, range_resolution=0.0, multipath=0.0),
    "typical": dict(range_noise=0.002, dropout=0.0, range_sigma=0.1, incidence_exponent=2.0, attenuation=0.01,
                    clutter_rate=1.0, range_resolution=0.05, multipath=0.0),
    "harsh": dict(range_noise=0.02, dropout=0.05, range_sigma=0.2, incidence_exponent=4.0, attenuation=0.1,
                  clutter_rate=10.0, range_resolution=0.2, multipath=0.0),
}
#: what each rangefinder reports, by MuJoCo's ``mjtRayDataField`` (in that order), and its size
RAY_FIELDS = (("DIST", 1), ("DIR", 3), ("ORIGIN", 3), ("POINT", 3), ("NORMAL", 3))


def check(sonar) -> None:
    """ValueError naming the first echo field of ``sonar`` out of its range."""
    finite("range_sigma (m)", sonar.range_sigma, 0.0, math.inf, high_open=True)
    finite("incidence_exponent", sonar.incidence_exponent, 0.0, 100.0)
    finite("attenuation (1/m)", sonar.attenuation, 0.0, math.inf, high_open=True)
    n_beams = sonar.n_horizontal * sonar.n_vertical
    finite(f"clutter_rate (false echoes per scan, at most one a beam: {n_beams})", sonar.clutter_rate, 0.0,
           float(n_beams))
    finite("range_resolution (m)", sonar.range_resolution, 0.0, sonar.max_range, high_open=True)
    finite("multipath (probability)", sonar.multipath, 0.0, 1.0)
    finite("multipath_plane (m, world z)", sonar.multipath_plane, -1e6, 1e6)


def preset(name: str) -> dict:
    """The noise fields of preset ``name``; ValueError listing the presets."""
    if name not in PRESETS:
        raise ValueError(f"unknown sonar preset {name!r}; presets: {', '.join(PRESETS)}")
    return dict(PRESETS[name])


def values(sonar) -> list[float]:
    return [float(getattr(sonar, f)) for f in FIELDS]


def stored(model, numeric: str) -> list[float]:
    """The echo fields a compiled model stores in ``numeric`` (all 0 where it has none); ValueError for a wrong size."""
    import mujoco

    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, numeric)
    if i < 0:
        return [0.0] * len(FIELDS)
    terms = [float(x) for x in model.numeric(i).data]
    if len(terms) != len(FIELDS):
        raise ValueError(f"numeric '{numeric}' holds {len(terms)} values, expected {len(FIELDS)} ({', '.join(FIELDS)})")
    return terms


@functools.lru_cache(maxsize=64)  # a Multibeam is frozen: these read every scan, so once per description
def is_set(sonar) -> bool:
    """Whether any echo field is set (the model then stores them)."""
    return any(values(sonar))


@functools.lru_cache(maxsize=64)
def is_noisy(sonar) -> bool:
    """Whether readings need draws at all."""
    return sonar.range_noise > 0.0 or sonar.dropout > 0.0 or is_set(sonar)


def needs_incidence(sonar) -> bool:
    """Whether the rangefinders must report the ray's direction and the surface normal."""
    return sonar.incidence_exponent > 0.0


@functools.lru_cache(maxsize=64)
def ray_fields(sonar) -> tuple[str, ...]:
    """The ``mjtRayDataField`` names each ray of ``sonar`` reports (the distance alone without incidence or
    multipath: the released model)."""
    want = {"DIST"} | ({"DIR", "NORMAL"} if needs_incidence(sonar) else set()) | \
        ({"DIR", "ORIGIN"} if sonar.multipath > 0.0 else set())
    return tuple(name for name, _ in RAY_FIELDS if name in want)


@functools.lru_cache(maxsize=64)
def ray_offsets(sonar) -> dict[str, int]:
    """Each reported field's offset after a ray's sensor address, and ``"dim"``, the sensor's dimension (do not
    edit: cached)."""
    out, at, fields = {}, 0, ray_fields(sonar)
    for name, size in RAY_FIELDS:
        if name in fields:
            out[name], at = at, at + size
    out["dim"] = at
    return out


class Draws(NamedTuple):
    """One scan's draws, arrays of the range image's shape (None where the model needs none)."""

    normal: np.ndarray
    detect: np.ndarray
    clutter: np.ndarray | None = None
    clutter_range: np.ndarray | None = None
    ghost: np.ndarray | None = None


class Echoes(NamedTuple):
    """What the model reads of a scan, each of the range image's shape: every beam's nearest range (misses at
    ``max_range``), the cosine of its incidence (None without), its multipath ghost's range (None without)."""

    ranges: object
    cosines: object = None
    ghosts: object = None


def draw(sonar, rng: np.random.Generator, shape) -> Draws:
    """The draws of one scan of ``shape`` from ``rng`` (see the module docstring for their order)."""
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"sonar '{sonar.name}' has noise; pass a numpy.random.Generator, got {rng!r}")
    normal, detect = rng.standard_normal(shape), rng.random(shape)
    clutter = (rng.random(shape), rng.random(shape)) if sonar.clutter_rate > 0.0 else (None, None)
    return Draws(normal, detect, *clutter, rng.random(shape) if sonar.multipath > 0.0 else None)


def stack(draws) -> Draws:
    """The draws of several worlds' scans as one batch (leading axis: the world)."""
    if len(draws) == 1:  # one env's scan: views (np.stack costs microseconds a field, on every control step)
        return Draws(*(None if a is None else a[None] for a in draws[0]))
    return Draws(*(None if parts[0] is None else np.stack(parts) for parts in zip(*draws)))


def _clip(x, low, high, xp):
    """``xp.clip``; numpy's is a slow Python wrapper for arrays this small, minimum and maximum are not."""
    if xp is not np:
        return xp.clip(x, low, high)
    x = x if low is None else np.maximum(x, low)
    return x if high is None else np.minimum(x, high)


def _rint(x, xp):
    """Round half to even, as ``xp.round``; numpy's ``round`` is a Python wrapper of ``rint`` (microseconds a call)."""
    return np.rint(x) if xp is np else xp.round(x)


def _arange(n: int, like, xp):
    """``arange(n)`` on the device of ``like`` (numpy's arange has none)."""
    return xp.arange(n) if xp is np else xp.arange(n, device=like.device)


def nearest(raw, max_range: float, xp):
    """Each beam's nearest echo among its rays: ``raw`` (..., rays) rangefinder distances (a miss reads -1), numpy or
    torch (``xp``) -> ranges (...) in ``[0, max_range]``, misses at ``max_range``."""
    return _clip(xp.amin(xp.where(raw < 0, math.inf, raw), axis=-1), None, max_range, xp)


def nearest_ray(raw, xp):
    """Which ray of each beam gave :func:`nearest` 's echo (...), from the same ``raw`` (numpy or torch)."""
    return xp.argmin(xp.where(raw < 0, math.inf, raw), axis=-1)


def _vector_fields(sonar) -> list[str]:
    """The vector fields :func:`read` gathers of each ray, in the order of :func:`vector_index`."""
    return [f for f in ("DIR", "NORMAL", "ORIGIN") if f in ray_offsets(sonar)]


def vector_index(sonar, ray_adr, xp):
    """The sensor addresses of the vectors :func:`read` gathers, (beams, rays, 3 per field: DIR, NORMAL, ORIGIN as
    reported), numpy or torch like ``ray_adr``; None where the model reads none. Computed once per reader."""
    if not (needs_incidence(sonar) or sonar.multipath > 0.0):
        return None
    at = ray_offsets(sonar)
    return xp.concat([ray_adr[..., None] + (at[f] + k) for f in _vector_fields(sonar) for k in range(3)],
                     axis=-1)


def read(sonar, sensordata, ray_adr, shape, xp, index=None) -> Echoes:
    """The :class:`Echoes` of worlds' ``sensordata`` (N, nsensordata), numpy or torch; ``ray_adr`` (beams, rays): the
    rays' sensor addresses, ``index`` their :func:`vector_index` (computed here when not given). Reads each beam's
    nearest ray: its incidence ``|dir . normal|`` (0 for a miss) and the two-leg range of its ghost off the multipath
    plane."""
    raw = sensordata[:, ray_adr]
    ranges = nearest(raw, sonar.max_range, xp)
    cosines = ghosts = None
    if needs_incidence(sonar) or sonar.multipath > 0.0:
        index = vector_index(sonar, ray_adr, xp) if index is None else index
        names = _vector_fields(sonar)
        vectors = sensordata[:, index]  # (N, beams, rays, 3 per field): one gather, on the data's device
        if ray_adr.shape[1] > 1:  # each beam's nearest ray (the axis alone: it)
            n, beams = sensordata.shape[0], ray_adr.shape[0]
            rows, cols = _arange(n, sensordata, xp)[:, None], _arange(beams, sensordata, xp)[None]
            vectors = vectors[rows, cols, nearest_ray(raw, xp)]
        else:
            vectors = vectors[:, :, 0]
        field = {f: vectors[..., 3 * i:3 * i + 3] for i, f in enumerate(names)}  # (N, beams, 3) each
        if needs_incidence(sonar):
            cosines = xp.abs(xp.einsum("...i,...i->...", field["DIR"], field["NORMAL"])).reshape(-1, *shape)
        if sonar.multipath > 0.0:
            (oz, (dx, dy, dz)) = field["ORIGIN"][..., 2], (field["DIR"][..., k] for k in range(3))
            r, zp = ranges, sonar.multipath_plane
            mirror_z = 2.0 * zp - oz  # the sonar's image in the plane
            leg = xp.sqrt((r * dx) ** 2 + (r * dy) ** 2 + (oz + r * dz - mirror_z) ** 2)
            near_side = (oz + r * dz - zp) * (oz - zp) > 0  # the plane bounds the water: no path to a point beyond
            ghosts = xp.where((r < sonar.max_range) & near_side, 0.5 * (r + leg), sonar.max_range).reshape(-1, *shape)
    return Echoes(ranges.reshape(-1, *shape), cosines, ghosts)


def apply(sonar, e: Echoes, d: Draws, xp=np):
    """The readings (m) of a scan's :class:`Echoes` ``e`` on its draws ``d``, all of one shape (any leading axes); see
    the module docstring."""
    m, ranges, cosines = sonar.max_range, e.ranges, e.cosines
    gain = 1.0
    if sonar.incidence_exponent > 0.0:
        gain = _clip(cosines, None, 1.0, xp) ** sonar.incidence_exponent  # |dir . normal| >= 0 already
    if sonar.attenuation > 0.0:
        gain = gain * xp.exp(-sonar.attenuation * ranges)
    # the chance of no echo, written so that gain 1 gives exactly ``dropout`` (the sonar before this model)
    lost = d.detect < sonar.dropout + (1.0 - sonar.dropout) * (1.0 - gain)
    heard = ranges * (1.0 + sonar.range_noise * d.normal)
    if sonar.range_sigma > 0.0:
        heard = heard + sonar.range_sigma * d.normal
    out = xp.where(lost, m, _clip(xp.where(ranges < m, heard, m), 0.0, m, xp))
    if sonar.multipath > 0.0:  # a lost direct echo may come back the long way, off the plane, with the same noise
        ghost = e.ghosts * (1.0 + sonar.range_noise * d.normal) + sonar.range_sigma * d.normal
        heard_ghost = lost & (ranges < m) & (d.ghost < sonar.multipath) & (e.ghosts < m)
        out = xp.where(heard_ghost, _clip(ghost, 0.0, m, xp), out)
    if sonar.clutter_rate > 0.0:
        n_beams = sonar.n_horizontal * sonar.n_vertical
        out = xp.where(d.clutter < sonar.clutter_rate / n_beams, xp.minimum(out, d.clutter_range * m), out)
    if sonar.range_resolution > 0.0:  # out >= 0 here, so are its multiples
        out = _clip(_rint(out / sonar.range_resolution, xp) * sonar.range_resolution, None, m, xp)
    return out
