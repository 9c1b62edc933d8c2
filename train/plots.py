"""Evaluation and training plots (matplotlib, Agg): trajectory, controls, reward terms, training curves."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auv_mujoco.train import safeio  # noqa: E402
from auv_mujoco.train.rundir import RunDir  # noqa: E402


def episode_plots(hist: dict, task: str, out: Path, controls) -> list[Path]:
    """Trajectory (3-D and side view, with the seafloor where the task has one), controls, reward terms."""
    out.mkdir(parents=True, exist_ok=True)
    t = np.asarray(hist["t"])
    pos = np.asarray(hist["position"])
    paths = []
    fig = plt.figure(figsize=(12, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*pos.T)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="trajectory")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(pos[:, 0], pos[:, 2], label="vehicle")
    if task.startswith("seafloor_following"):
        from auv_mujoco.tasks.seafloor_following.task import ALTITUDE, paper_seafloor

        xs = np.linspace(pos[:, 0].min(), pos[:, 0].max(), 400)
        s = np.array([paper_seafloor(x)[0] for x in xs])
        if "terrain" not in task:
            ax2.plot(xs, s, "k", label="seafloor")
            ax2.plot(xs, s + ALTITUDE, "k--", lw=0.8, label="reference")
    if "obstacles" in hist:
        _draw_course(ax, ax2, hist["obstacles"])
    ax2.set(xlabel="x (m)", ylabel="z (m)", title="side view")
    ax2.legend()
    fig.tight_layout()
    paths.append(out / "trajectory.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    actions = np.asarray(hist["action"]).reshape(len(t), -1)
    fig, axes = plt.subplots(len(controls) + len(hist["signals"]), 1, figsize=(10, 1.8 * (len(controls) +
                                                                                       len(hist["signals"]))),
                             sharex=True, squeeze=False)
    for j, name in enumerate(controls):
        axes[j, 0].step(t, actions[:, j], where="post")
        axes[j, 0].set_ylabel(name)
    for j, (name, v) in enumerate(hist["signals"].items(), start=len(controls)):
        axes[j, 0].plot(t, v)
        axes[j, 0].set_ylabel(name, fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle("control signals and errors")
    fig.tight_layout()
    paths.append(out / "controls.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 3.5))
    for name, v in hist["terms"].items():
        ax.plot(t, v, label=name)
    ax.set(xlabel="time (s)", ylabel="reward term", title="reward terms", yscale="symlog")
    ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    paths.append(out / "reward_terms.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def _draw_course(ax3d, ax_side, course: dict) -> None:
    """Obstacle spheres (wireframes in 3-D, circles in the side view) and the start and target points."""
    u, v = np.mgrid[0:2 * np.pi:16j, 0:np.pi:9j]
    for (cx, cy, cz), r in zip(course["centres"], course["radii"]):
        ax3d.plot_wireframe(cx + r * np.cos(u) * np.sin(v), cy + r * np.sin(u) * np.sin(v), cz + r * np.cos(v),
                            color="0.5", lw=0.4)
        ax_side.add_patch(plt.Circle((cx, cz), r, color="0.6", alpha=0.5))
    for key, marker in (("start", "o"), ("target", "*")):
        x, y, z = course[key]
        ax3d.scatter([x], [y], [z], marker=marker, s=60, color="C3")
        ax_side.plot([x], [z], marker, ms=9, color="C3", label=key)
    ax_side.set_aspect("equal", adjustable="datalim")


def path_plot(histories: list[dict], out: Path, title: str = "") -> Path:
    """Plan and side views of several obstacle-course episodes (one panel pair each), as paper 002's Fig. 9; the
    side view's abscissa is the horizontal distance along the start-target line, whatever the course's bearing."""
    n = len(histories)
    fig, axes = plt.subplots(2, n, figsize=(4.5 * n, 7), squeeze=False)
    for j, h in enumerate(histories):
        pos, course = np.asarray(h["position"]), h["obstacles"]
        start, target = np.asarray(course["start"], float), np.asarray(course["target"], float)
        u = (target - start)[:2] / max(np.linalg.norm((target - start)[:2]), 1e-9)

        def plan(p):
            return np.asarray(p, float)[..., 0], np.asarray(p, float)[..., 1]

        def side(p, start=start, u=u):
            p = np.asarray(p, float)
            return (p[..., :2] - start[:2]) @ u, p[..., 2]

        for row, (view, xlabel, ylabel) in enumerate(((plan, "x east (m)", "y north (m)"),
                                                      (side, "along the start-target line (m)", "z (m)"))):
            ax = axes[row, j]
            for c, r in zip(course["centres"], course["radii"]):
                ax.add_patch(plt.Circle(view(c), r, color="0.6", alpha=0.5))
            ax.plot(*view(pos), lw=1.2)
            ax.plot(*view(start), "o", color="C3")
            ax.plot(*view(target), "*", ms=12, color="C3")
            ax.set(xlabel=xlabel, ylabel=ylabel)
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
        axes[0, j].set_title(h.get("label", f"episode {j}"), fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(out)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def monitor_episodes(run_dir: Path) -> dict:
    """The training episodes of a run, per monitor file (one per environment): ``{name: (returns, lengths)}``.
    Each file is read bounded (:func:`~.safeio.read_text`); ValueError naming a file that is no monitor CSV."""
    out = {}
    for f in sorted((Path(run_dir) / "monitor").glob("*.monitor.csv")):
        text = safeio.read_text(f, "monitor file")
        try:
            rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
            out[f.name[: -len(".monitor.csv")]] = (np.array([float(x["r"]) for x in rows]),
                                                   np.array([int(x["l"]) for x in rows], dtype=int))
        except (csv.Error, KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"monitor file '{f}' is not a monitor CSV (columns r, l: return, length): "
                             f"{type(exc).__name__}: {exc}") from None
    return out


def training_curves(run_dir: Path, out: Path) -> Path:
    """Episode returns (monitor CSVs, smoothed) and evaluation returns against environment steps."""
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, (r, lengths) in monitor_episodes(run_dir).items():
        if len(r):
            k = max(1, min(10, len(r)))
            ax.plot(np.cumsum(lengths), np.convolve(r, np.ones(k) / k, mode="same"), alpha=0.8,
                    label=f"{name} (10-ep mean)")
    e = RunDir(run_dir).evaluations()  # bounded: a FIFO or a deeply nested file is a named error
    if e:
        ax.errorbar([x["timesteps"] for x in e], [x["mean_return"] for x in e], [x["std_return"] for x in e],
                    fmt="o-", label="evaluation")
        rates = [(k, style, c) for k, style, c in (("criterion_fraction", "s--", "C3"), ("success_rate", "^:", "C2"))
                 if e and k in e[0]]
        if rates:  # the task's success criterion (paper 001) / success signal on a second axis
            ax2 = ax.twinx()
            for key, style, colour in rates:
                ax2.plot([x["timesteps"] for x in e], [x[key] for x in e], style, color=colour, ms=4,
                         label=f"evaluation: {key.replace('_', ' ')}")
            ax2.set(ylabel=" / ".join(k.replace("_", " ") for k, _, _ in rates), ylim=(-0.05, 1.05))
            ax2.legend(fontsize=8, loc="lower right")
    ax.set(xlabel="environment steps", ylabel="episode return", title="training", yscale="symlog")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    path = out / "training_curves.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
