"""Mesh geometry of the AUV models: Myring (1976) hulls of revolution and tapered NACA 00xx fins, as watertight
trimesh solids (:mod:`auv_mujoco.meshes` builds the vehicles' meshes from them)."""

from __future__ import annotations

import math

import numpy as np
import trimesh


def _cosine(n: int) -> np.ndarray:
    """n+1 points on [0, 1], clustered at both ends."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(n + 1) / n))


def myring_profile(length, diameter, nose_length, tail_length, n=32,
                   nose_exponent=2.0, tail_angle_rad=0.3490658503988659):  # 20 deg
    """Myring (1976) hull profile; returns (x, r), x ascending tail -> nose.

    x = 0 is the midpoint of the overall length, nose toward +x.  ``n`` is
    the number of intervals in each of nose and tail; the end radii are 0.
    """
    a, c, D = nose_length, tail_length, diameter
    R = D / 2.0
    if a <= 0 or c <= 0 or a + c > length:
        raise ValueError("need 0 < nose, 0 < tail and nose + tail <= length")
    tan_t = math.tan(tail_angle_rad)
    if not 0.0 <= tan_t <= 1.5 * D / c:  # beyond this the tail bulges above R
        raise ValueError("tail angle out of range for this tail length")
    # Nose: half-cosine spacing, dense at the tip where dr/dx is infinite.
    xn = a * (1.0 - np.cos(0.5 * np.pi * np.arange(n + 1) / n))
    rn = R * np.clip(1.0 - ((xn - a) / a) ** 2, 0.0, None) ** (1.0 / nose_exponent)
    # Tail: full cosine spacing (smooth join, resolved tip cone).
    xt = c * _cosine(n)
    rt = (R - (1.5 * D / c**2 - tan_t / c) * xt**2
          + (D / c**3 - tan_t / c**2) * xt**3)
    mid = length - a - c
    # A cylinder is exact with two rings; a few more keep triangles from
    # becoming extreme slivers (spacing ~ length / n).
    m = max(1, int(round(mid * n / length)))
    # Joints belong to nose[-1] and tail[0]; the mid body adds interior rings.
    x_mid = 0.5 * length - a - mid * np.arange(1, m) / m
    x_tail = 0.5 * length - a - mid - xt[int(mid <= 0):]   # ends at -L/2
    x = np.concatenate([0.5 * length - xn, x_mid, x_tail])  # tip at +L/2
    r = np.concatenate([rn, np.full(len(x_mid), R), rt[int(mid <= 0):]])
    r[0] = r[-1] = 0.0
    return x[::-1].copy(), r[::-1].copy()


def hull_of_revolution(x, r, n_theta=48) -> trimesh.Trimesh:
    """Closed triangulated solid of revolution about the x axis.

    Stations with r > 0 become rings; each end gets an on-axis vertex (a pole
    where r = 0, a flat cap centre otherwise), so the mesh is watertight.
    """
    x, r = np.asarray(x, float), np.asarray(r, float)
    if np.any(np.diff(x) < 0):
        x, r = x[::-1], r[::-1]
    ring = r > 1e-12
    xs, rs = x[ring], r[ring]
    k, N = len(xs), int(n_theta)
    phi = 2.0 * np.pi * np.arange(N) / N
    verts = np.column_stack([np.repeat(xs, N), np.outer(rs, np.cos(phi)).ravel(),
                             np.outer(rs, np.sin(phi)).ravel()])
    verts = np.vstack([verts, [[x[0], 0, 0], [x[-1], 0, 0]]])
    p0, p1 = k * N, k * N + 1
    j, jn = np.arange(N), (np.arange(N) + 1) % N
    faces = []
    for i in range(k - 1):  # a-b-c, a-c-d gives outward normals (e_phi x e_x)
        a, b = i * N + j, i * N + jn
        c, d = (i + 1) * N + jn, (i + 1) * N + j
        faces += [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
    faces.append(np.column_stack([np.full(N, p0), jn, j]))               # -x end
    faces.append(np.column_stack([np.full(N, p1), (k - 1) * N + j, (k - 1) * N + jn]))
    return _checked(trimesh.Trimesh(verts, np.vstack(faces), process=False))


def naca00_half_thickness(s, thickness_ratio):
    """NACA 4-digit symmetric half-thickness / chord (closed trailing edge)."""
    s = np.asarray(s, float)
    return 5.0 * thickness_ratio * (0.2969 * np.sqrt(s) - 0.1260 * s - 0.3516 * s**2
                                    + 0.2843 * s**3 - 0.1036 * s**4)


def fin_mesh(root_chord, tip_chord, span, thickness_ratio=0.12, sweep=0.0,
             hinge_fraction=0.25, n_chord=24) -> trimesh.Trimesh:
    """Tapered NACA 00xx fin, watertight; hinge axis = local z axis.

    Frame: x chordwise (leading edge +x), y thickness, z span (root z = 0).
    Every section has its ``hinge_fraction`` chord point on the line
    x = -z*tan(sweep), so with sweep = 0 the hinge is the z axis at the same
    chord fraction root to tip; the root leading edge is at
    x = hinge_fraction*root_chord.
    """
    s = _cosine(n_chord)                       # dense at leading/trailing edge
    yt = naca00_half_thickness(s, thickness_ratio)
    m = n_chord
    # Ring: upper surface LE -> TE, then lower TE -> LE (LE, TE shared).
    ring_s = np.concatenate([s, s[-2:0:-1]])
    ring_y = np.concatenate([yt, -yt[-2:0:-1]])
    verts = []
    for z in (0.0, span):  # linear taper and sweep: a ruled surface, 2 sections
        chord = root_chord + (tip_chord - root_chord) * z / span
        le = hinge_fraction * chord - z * math.tan(sweep)
        verts.append(np.column_stack([le - ring_s * chord, ring_y * chord,
                                      np.full(2 * m, z)]))
    verts = np.vstack(verts)
    M = 2 * m
    j, jn = np.arange(M), (np.arange(M) + 1) % M
    faces = [np.column_stack([j, jn, M + jn]), np.column_stack([j, M + jn, M + j])]
    cap = []  # strip triangulation between upper and lower surface points
    for i in range(m):
        u0, u1, l0, l1 = i, i + 1, (M - i) % M, M - (i + 1)
        if i + 1 < m:
            cap.append((u0, u1, l1))
        if i > 0:
            cap.append((u0, l1, l0))
    cap = np.array(cap)
    faces += [cap[:, ::-1], cap + M]           # root faces -z, tip faces +z
    return _checked(trimesh.Trimesh(verts, np.vstack(faces), process=False))


def _checked(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Fail loudly on a broken mesh rather than ship it to MuJoCo."""
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise RuntimeError("mesh is not a closed, outward-oriented solid")
    return mesh


def fin_area(root_chord, tip_chord, span, **_):
    """Planform area of a trapezoidal fin."""
    return 0.5 * (root_chord + tip_chord) * span
