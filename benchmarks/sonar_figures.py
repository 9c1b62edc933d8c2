"""The sonar pictures of ``auv_mujoco/sensors/README.md``: an obstacle-course scene seen by the ideal multibeam, by
the ``typical`` echo model and by the imaging sonar.

    python benchmarks/sonar_figures.py [--seed 3] [--out docs/sonar/obstacle_course_echo.png]

The course of ``obstacle_course/paper`` at seed ``--seed``, flown by the PID pilot to the state where the spheres
fill the view most; the same state is scanned by the ideal sonar, by the ``typical`` one (the task's own draws) and
by a 256-beam imaging sonar tilted 5 deg down.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_mujoco import tasks  # noqa: E402
from auv_mujoco.sensors import cli as sonar_cli  # noqa: E402


def _fly(seed: int, presets, steps: int | None):
    """The course of ``seed`` once per preset (fresh envs: a reset would draw the next course), flown in lockstep by
    the PID pilot on the first one's observations for ``steps`` control steps (None: to the episode's end); returns
    the physics and, per step, how many of the first sonar's beams echo."""
    from auv_mujoco.train.baselines import ObstacleCoursePID

    envs = [tasks.load("obstacle_course", "paper", {"random": seed, "sonar": p, "imaging": {"tilt": 5.0}})
            for p in presets]
    now = [env.reset() for env in envs]
    pilot, seen = ObstacleCoursePID(envs[0].control_timestep()), []
    while (steps is None or len(seen) < steps) and not now[0].last():
        seen.append(int((envs[0].physics.sonar.echo_ranges(envs[0].physics.data.ptr) < 40.0).sum()))
        action = pilot(now[0].observation)
        now = [env.step(action) for env in envs]
    return [env.physics for env in envs], seen


def courses(seed: int, presets=(None, "typical")):
    """One state of the course of ``seed``, where the PID pilot's ideal sonar sees the most echoes, sensed by each
    preset's sonar."""
    _, seen = _fly(seed, presets[:1], None)
    return _fly(seed, presets, int(np.argmax(seen)))[0]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--out", default="docs/sonar/obstacle_course_echo.png")
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ph, noisy = courses(args.seed)
    assert np.array_equal(ph.data.qpos, noisy.data.qpos)  # the sonar changes no dynamics: one state, two sensors
    reader, model, data = ph.sonar, ph.model.ptr, ph.data.ptr
    ideal = reader.ranges(data)
    typical = noisy.sonar.ranges(noisy.data.ptr, np.random.default_rng(args.seed))
    frame = sonar_cli.render(model, data, reader, ideal)
    fig = plt.figure(figsize=(21, 4.8))
    grid = fig.add_gridspec(1, 4, width_ratios=[1.45, 1, 1, 1.1])
    ax = [fig.add_subplot(grid[0, i], projection="polar" if i == 3 else None) for i in range(4)]
    ax[0].imshow(frame)
    ax[0].set(title="obstacle course: echoes (red), rays (yellow), misses (blue)")
    ax[0].axis("off")
    s = reader.sonar
    half_h, half_v = s.fov_horizontal / 2, s.fov_vertical / 2
    for a, ranges, label in ((ax[1], ideal, "ideal"), (ax[2], typical, "typical echo model")):
        im = a.imshow(ranges, cmap="viridis_r", vmin=0, vmax=s.max_range, extent=[half_h, -half_h, -half_v, half_v])
        a.set(title=f"multibeam {s.n_vertical} x {s.n_horizontal}, {label} (m)", xlabel="azimuth (deg, + port)",
              ylabel="elevation (deg, + up)")
        fig.colorbar(im, ax=a, label="range (m)")
    sonar_cli.fan(ax[3], ph.imaging.sonar, ph.imaging.image(data))
    fig.suptitle(f"python benchmarks/sonar_figures.py --seed {args.seed}")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}: ideal {int((ideal < s.max_range).sum())}, typical {int((typical < s.max_range).sum())} "
          f"of {ideal.size} beams echo")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
