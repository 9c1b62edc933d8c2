"""Hull and fin meshes for the MuJoCo AUV models.

Generates Myring-type hulls of revolution and tapered NACA 00xx fins with
trimesh (:mod:`auv_mujoco.mesh_geometry`), writes them as binary STL under
``models/<vehicle>/assets/`` and reports mesh volume and centroid against the
published vehicle data.

Run ``python -m auv_mujoco.meshes`` (or this file by path) to regenerate.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from pathlib import Path

import trimesh

from auv_mujoco.mesh_geometry import fin_area, fin_mesh, hull_of_revolution, myring_profile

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
