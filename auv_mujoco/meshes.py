"""Hull and fin meshes for the MuJoCo AUV models.

Generates Myring-type hulls of revolution and tapered NACA 00xx fins with
trimesh, writes them as binary STL under ``models/<vehicle>/assets/`` and
reports mesh volume and centroid against the published vehicle data.

Run ``python -m auv_mujoco.meshes`` (or this file by path) to regenerate.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import trimesh

G = 9.81

# Published data (see shared/reference/vehicles/*.yaml).  Frames: ECA A9 is
# FLU (z up); NPS AUV is Fossen FRD (z down).  Both hulls are symmetric, so
# their centroids lie on the axis whatever the vertical convention.
ECA_A9 = dict(length=1.98, diameter=0.23, volume=0.06799987704121499,
              rho=1027.0, cob=(0.0, 0.0, 0.06), cob_frame="FLU")
NPS_AUV = dict(length=5.3, buoyancy=53400.0, rho=1025.0,
               cob=(0.0, 0.0, 0.0), cob_frame="FRD")
NPS_AUV["volume"] = NPS_AUV["buoyancy"] / (NPS_AUV["rho"] * G)  # 5.3106 m^3

# Chosen geometry.  ECA A9: nose/tail lengths picked by eye from the vehicle
# (blunt nose, long tapered tail ending at the thruster) and the tail angle
# so the mesh volume lands within 1 % of the published displacement.
ECA_HULL = dict(nose_length=0.30, tail_length=0.50, nose_exponent=2.0,
                tail_angle_rad=math.radians(20.0))
ECA_FIN = dict(root_chord=0.12, tip_chord=0.08, span=0.092,
               thickness_ratio=0.14)
NPS_NOSE_FRAC, NPS_TAIL_FRAC = 0.18, 0.30
# NPS fin planforms sized from the control derivatives: a surface with area S
# and lift slope CL_a ~ 3 /rad (low aspect ratio, hull reflection) gives
# Z' = S*CL_a/L^2, so Zds = -0.073 (two stern planes) -> S ~ 0.34 m^2 each,
# Ydr = 0.027 (upper + lower rudder) -> ~0.13 m^2 each, Zdb2 = -0.013 per
# bow plane -> ~0.12 m^2.  NACA 0012 sections.
NPS_FINS = {
    "rudder": dict(root_chord=0.55, tip_chord=0.35, span=0.30),
    "stern_plane": dict(root_chord=0.70, tip_chord=0.45, span=0.55),
    "bow_plane": dict(root_chord=0.45, tip_chord=0.30, span=0.30),
}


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


def nps_diameter(volume=NPS_AUV["volume"], length=NPS_AUV["length"]):
    """Hull diameter whose mesh volume equals ``volume`` (rounded to 0.1 mm)."""
    # Volume is nearly proportional to d^2 (only the tail-angle terms do not
    # scale), so the fixed-point step d *= sqrt(V / V(d)) converges in a few
    # iterations without needing scipy.
    d = math.sqrt(4.0 * volume / (math.pi * length))
    for _ in range(50):
        step = math.sqrt(volume / _nps_hull(d, length).volume)
        d *= step
        if abs(step - 1.0) < 1e-10:
            break
    return round(d, 4)


def _nps_hull(d, length=NPS_AUV["length"]):
    x, r = myring_profile(length, d, NPS_NOSE_FRAC * length, NPS_TAIL_FRAC * length)
    return hull_of_revolution(x, r)


def mujoco_volume(stl: bytes, path: Path | None = None):
    """Volume and centroid MuJoCo computes for the mesh (density 1000)."""
    import mujoco
    src = str(path) if path is not None else "m.stl"
    xml = (f"<mujoco><asset><mesh name='h' file='{src}' inertia='exact'/></asset>"
           "<worldbody><body><freejoint/><geom type='mesh' mesh='h' density='1000'/>"
           "</body></worldbody></mujoco>")
    model = mujoco.MjModel.from_xml_string(xml, None if path else {"m.stl": stl})
    return float(model.body_mass[1]) / 1000.0, model.body_ipos[1].tolist()


def mesh_report(mesh: trimesh.Trimesh, rel: str, stl: bytes, path=None) -> dict:
    """Per-mesh summary; 'centroid' is the volume centroid (centre of buoyancy)."""
    entry = dict(file=rel, bytes=len(stl), sha256=hashlib.sha256(stl).hexdigest(),
                 vertices=len(mesh.vertices), faces=len(mesh.faces),
                 watertight=bool(mesh.is_watertight), volume=float(mesh.volume),
                 centroid=[float(v) for v in mesh.center_mass],
                 bbox=mesh.bounds.tolist())
    try:
        entry["mujoco_volume"], entry["mujoco_centroid"] = mujoco_volume(stl, path)
    except Exception as exc:  # keep the report usable without MuJoCo
        entry["mujoco_error"] = repr(exc)
    return entry


def build_meshes() -> dict:
    """All vehicles: {vehicle: (params, {name: mesh})}."""
    eca = dict(length=ECA_A9["length"], diameter=ECA_A9["diameter"], **ECA_HULL)
    eca_hull = hull_of_revolution(*myring_profile(**eca))
    d = nps_diameter()
    L = NPS_AUV["length"]
    nps = dict(length=L, diameter=d, nose_length=NPS_NOSE_FRAC * L,
               tail_length=NPS_TAIL_FRAC * L, nose_exponent=2.0,
               tail_angle_rad=math.radians(20.0))
    nps_meshes = {"hull": hull_of_revolution(*myring_profile(**nps))}
    for name, fin in NPS_FINS.items():
        nps_meshes[name] = fin_mesh(**fin, thickness_ratio=0.12)
        nps["fin_" + name] = dict(fin, thickness_ratio=0.12, area=fin_area(**fin))
    eca["fin"] = dict(ECA_FIN, area=fin_area(**ECA_FIN))
    return {"eca_a9": (eca, {"hull": eca_hull, "fin": fin_mesh(**ECA_FIN)}),
            "nps_auv": (nps, nps_meshes)}


def generate_all(out_root, write=True) -> dict:
    """Build every mesh, write STLs under ``out_root`` (unless not ``write``),
    and return the report dict."""
    out_root = Path(out_root)
    report = {}
    for vehicle, (params, meshes) in build_meshes().items():
        pub = ECA_A9 if vehicle == "eca_a9" else NPS_AUV
        entries = {}
        for name, mesh in meshes.items():
            rel = f"{vehicle}/assets/{name}.stl"
            stl = trimesh.exchange.stl.export_stl(mesh)  # zero header: same bytes
            path = None
            if write:
                path = out_root / rel
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(stl)
            entries[name] = mesh_report(mesh, rel, stl, path)
        hull = entries["hull"]
        params = {k: (round(math.degrees(v), 6) if k == "tail_angle_rad" else v)
                  for k, v in params.items()}
        params["tail_angle_deg"] = params.pop("tail_angle_rad")
        report[vehicle] = dict(
            params=params, meshes=entries,
            published_volume=pub["volume"],
            volume_ratio=hull["volume"] / pub["volume"],
            mesh_buoyancy_N=pub["rho"] * G * hull["volume"],
            published_buoyancy_N=pub["rho"] * G * pub["volume"],
            hull_centroid=hull["centroid"], published_cob=list(pub["cob"]),
            cob_frame=pub["cob_frame"],
            cob_note=(f"hull centroid is on the axis (a symmetric hull); its x offset "
                      f"{hull['centroid'][0]:+.3f} m comes from the nose/tail asymmetry"
                      + ("; the published CoB is 6 cm above the axis, which this hull "
                         "cannot have" if vehicle == "eca_a9" else "")
                      + "; the model places the buoyancy at the published CoB anyway"))
    return report


def format_report(report: dict) -> str:
    """Small text table of the report."""
    def f3(v):
        return "(" + ", ".join(f"{c:+.4f}" for c in v) + ")"

    lines = [f"{'file':28s} {'verts':>6s} {'faces':>6s} {'wt':>3s} {'volume m3':>11s}"
             f" {'mujoco m3':>11s}  centroid m                    bbox min -> max m"]
    for rep in report.values():
        for e in rep["meshes"].values():
            lines.append(f"{e['file']:28s} {e['vertices']:6d} {e['faces']:6d} "
                         f"{'yes' if e['watertight'] else 'NO':>3s} {e['volume']:11.6f} "
                         f"{e.get('mujoco_volume', float('nan')):11.6f}  "
                         f"{f3(e['centroid'])}  {f3(e['bbox'][0])} -> {f3(e['bbox'][1])}")
    for vehicle, rep in report.items():
        p = {k: v for k, v in rep["params"].items() if not isinstance(v, dict)}
        lines += [f"\n{vehicle}: hull " + ", ".join(f"{k}={v:.6g}" for k, v in p.items()),
                  *(f"  {k}: " + ", ".join(f"{a}={b:.4g}" for a, b in v.items())
                    for k, v in rep["params"].items() if isinstance(v, dict)),
                  f"  volume {rep['meshes']['hull']['volume']:.5f} vs published "
                  f"{rep['published_volume']:.5f} m3 (ratio {rep['volume_ratio']:.4f})",
                  f"  buoyancy rho*g*V_mesh {rep['mesh_buoyancy_N']:.1f} N vs published "
                  f"{rep['published_buoyancy_N']:.1f} N",
                  f"  centroid {f3(rep['hull_centroid'])} vs published CoB "
                  f"{f3(rep['published_cob'])} ({rep['cob_frame']})",
                  f"  note: {rep['cob_note']}"]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-root", type=Path,
                        default=Path(__file__).resolve().parent.parent / "models")
    parser.add_argument("--check", action="store_true",
                        help="only build and report, write no STL files")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the report as JSON")
    args = parser.parse_args(argv)
    report = generate_all(args.out_root, write=not args.check)
    print(format_report(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
