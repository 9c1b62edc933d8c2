"""``auv-mujoco sonar``: one 15 x 15 scan of a random sphere field over a rolling seafloor, drawn and saved; with
``--echo PRESET`` through the multibeam's echo model, with ``--imaging`` also the imaging sonar's fan image.

Wired into ``auv_mujoco.cli`` through :func:`add_parser` and :func:`run`.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless; only effective if nothing imported mujoco yet

import numpy as np  # noqa: E402


def _vehicle(name: str) -> str:
    from auv_mujoco.vehicles import VEHICLES

    if name not in VEHICLES:
        raise argparse.ArgumentTypeError(f"unknown vehicle '{name}'; valid vehicles: {', '.join(sorted(VEHICLES))}")
    return name


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``sonar`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser("sonar", help="scan a random sphere field with the paper-002 multibeam sonar")
    p.add_argument("--vehicle", type=_vehicle, default="eca_a9", help="vehicle name (default eca_a9)")
    p.add_argument("--seed", type=int, default=0, help="seed of the obstacles and seafloor (default 0)")
    p.add_argument("--spheres", type=int, default=10, help="number of spherical obstacles (default 10)")
    p.add_argument("--out", required=True, metavar="PNG", help="picture: scene with beams, range and pooled images")
    p.add_argument("--json", metavar="FILE", help="write the ranges and the scene as JSON")
    p.add_argument("--echo", default="ideal", metavar="PRESET",
                   help="the multibeam's echo model preset: ideal (default), typical or harsh")
    p.add_argument("--imaging", action="store_true", help="add the imaging sonar (256 beams x 200 bins) and draw it")
    p.set_defaults(func=run)
    return p


def scan(vehicle: str, seed: int, n_spheres: int = 10, echo: str = "ideal", imaging: bool = False):
    """Build the scene, compute the sensors once at the start pose; returns ``(model, data, reader, obstacles)``
    (``reader.imaging``: the imaging sonar's reader, or None)."""
    import mujoco

    from auv_mujoco import load_spec
    from auv_mujoco.sensors import Multibeam, MultibeamReader, compute_sensors
    from auv_mujoco.sensors.imaging import ImagingSonar, ImagingSonarReader, add_imaging_sonar
    from auv_mujoco.sensors.sonar_scenes import sonar_scene

    spec, centres, radii = sonar_scene(load_spec(vehicle), np.random.default_rng(seed), n_spheres,
                                       sonar=Multibeam.of(echo))
    if imaging:
        add_imaging_sonar(spec, ImagingSonar(tilt=30.0))  # the seafloor 15 m below fills the fan from 23 m on
    spec.visual.map.fogend = 150.0  # the default underwater haze hides everything past 30 m: see the whole range
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    compute_sensors(model, data)
    reader = MultibeamReader(model, data)
    reader.imaging = ImagingSonarReader(model) if imaging else None
    return model, data, reader, (centres, radii)


def render(model, data, reader, ranges, width=640, height=480) -> np.ndarray:
    """RGB frame from behind and above the vehicle with the beams drawn."""
    import mujoco

    from auv_mujoco.sensors.draw import draw_beams, offscreen_renderer

    cam = mujoco.MjvCamera()
    hull = model.body("hull").id
    cam.lookat[:] = data.xpos[hull] + [16.0, 0.0, -3.0]
    cam.distance, cam.azimuth, cam.elevation = 48.0, 145.0, -22.0
    with offscreen_renderer(model, height, width) as renderer:
        renderer.update_scene(data, cam)
        draw_beams(renderer.scene, *reader.rays(data), ranges, reader.max_range, hit_radius=0.4)
        return renderer.render()


def figure(frame, reader, ranges, pooled, path: str, title: str, image=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = reader.sonar
    panels = 3 + (image is not None)
    fig = plt.figure(figsize=(16 + 5 * (image is not None), 4.8))
    ratios = [1.45, 1, 1] + [1.1] * (image is not None)
    grid = fig.add_gridspec(1, panels, width_ratios=ratios)
    ax = [fig.add_subplot(grid[0, i], projection="polar" if i == 3 else None) for i in range(panels)]
    ax[0].imshow(frame)
    ax[0].set(title="scene: echoes (red), rays (yellow), misses (blue)")
    ax[0].axis("off")
    half_h, half_v = s.fov_horizontal / 2, s.fov_vertical / 2
    im = ax[1].imshow(ranges, cmap="viridis_r", vmin=0, vmax=s.max_range, extent=[half_h, -half_h, -half_v, half_v])
    ax[1].set(title=f"range image {s.n_vertical} x {s.n_horizontal} (m)", xlabel="azimuth (deg, + port)",
              ylabel="elevation (deg, + up)")
    fig.colorbar(im, ax=ax[1], label="range (m)")
    im = ax[2].imshow(pooled, cmap="magma", vmin=0, vmax=1)
    ax[2].set(title=f"normalised, 2 x 2 max-pooled {pooled.shape[0]} x {pooled.shape[1]}",
              xlabel="column (port to starboard)", ylabel="row (up to down)")
    fig.colorbar(im, ax=ax[2], label="1 - R / range")
    if image is not None:
        fan(ax[3], reader.imaging.sonar, image)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def fan(ax, sonar, image) -> None:
    """The imaging sonar's image as the fan it covers, on a polar axis: bearing (+ port) and range."""
    half = np.radians(sonar.fov_horizontal / 2)
    theta = np.linspace(half, -half, sonar.n_beams + 1)  # cell edges; beam 0 (port) first
    radius = np.linspace(0.0, sonar.max_range, sonar.n_bins + 1)
    top = max(float(image.max()), 1e-12)
    db = 10.0 * np.log10(np.maximum(image, top * 1e-4) / top)  # as an FLS display: decibels below the brightest cell
    mesh = ax.pcolormesh(theta, radius, db, cmap="copper", vmin=-40.0, vmax=0.0)
    ax.set_theta_zero_location("N")
    ax.set_thetamin(-np.degrees(half))
    ax.set_thetamax(np.degrees(half))
    ax.set_title(f"imaging sonar {sonar.n_beams} beams x {sonar.n_bins} bins", pad=14)
    ax.figure.colorbar(mesh, ax=ax, label="intensity (dB below the brightest cell)", shrink=0.7)


def check_outputs(args) -> None:
    """``--out`` (a picture in a format matplotlib writes), ``--json`` and ``--spheres``, before the scan: ValueError
    naming the flag."""
    from auv_mujoco import outputs
    from auv_mujoco.sensors import echo
    from auv_mujoco.sensors.limits import check_spheres

    try:
        check_spheres(args.spheres)
        echo.preset(args.echo)
    except ValueError as e:
        raise ValueError(f"{'--spheres' if 'sphere' in str(e) else '--echo'}: {e}") from None
    outputs.check_picture(args.out, "--out")  # (creates a missing folder: only once every check has passed)
    outputs.check_file(args.json, "--json")


def run(args) -> int:
    from auv_mujoco import outputs
    from auv_mujoco.sensors import max_pool, normalise

    check_outputs(args)
    model, data, reader, (centres, radii) = scan(args.vehicle, args.seed, args.spheres, args.echo, args.imaging)
    rng = np.random.default_rng(args.seed)  # the echo model's draws (none for ideal)
    ranges = reader.ranges(data, rng)
    pooled = max_pool(normalise(ranges, reader.max_range))
    frame = render(model, data, reader, ranges)
    with outputs.atomic(args.out) as tmp:  # same suffix: matplotlib picks the format from it
        image = reader.imaging.image(data) if reader.imaging is not None else None
        figure(frame, reader, ranges, pooled, str(tmp), f"auv-mujoco sonar --vehicle {args.vehicle} --seed {args.seed}"
               f" --echo {args.echo}" + " --imaging" * args.imaging, image)
    print(f"wrote {args.out}: {int((ranges < reader.max_range).sum())} of {ranges.size} beams echo, "
          f"nearest {ranges.min():.2f} m")
    if args.json:
        origins, _ = reader.rays(data)
        s = reader.sonar
        out = {
            "vehicle": args.vehicle, "seed": args.seed, "max_range_m": s.max_range,
            "shape": list(s.shape), "azimuth_deg": s.azimuths.tolist(), "elevation_deg": s.elevations.tolist(),
            "layout": "ranges_m[row][col]: row 0 = highest elevation, column 0 = most to port",
            "sonar_origin_m": origins[0].tolist(), "vehicle_position_m": data.xpos[model.body("hull").id].tolist(),
            "ranges_m": ranges.tolist(), "normalised": normalise(ranges, s.max_range).tolist(),
            "pooled": pooled.tolist(),
            "obstacles": [{"centre_m": c.tolist(), "radius_m": float(r)} for c, r in zip(centres, radii)],
        }
        with outputs.atomic(args.json) as tmp:
            tmp.write_text(json.dumps(out, indent=1))
        print(f"wrote {args.json}")
    return 0


def main(argv=None) -> int:
    """Stand-alone entry (``python -m auv_mujoco.sensors.cli``) until the subcommand is wired in."""
    parser = argparse.ArgumentParser(prog="auv-mujoco")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
