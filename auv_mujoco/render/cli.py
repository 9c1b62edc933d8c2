"""``auv-mujoco render``: film a policy on a task (MP4, GIF or PNG frames), headless.

    auv-mujoco render --task seafloor_following --policy pid --seconds 20 --out v.mp4 [--overlay]

GL: the backend MuJoCo was given (``MUJOCO_GL``, EGL by default); when it cannot create a context here, the
command re-runs itself in a fresh process with ``MUJOCO_GL=osmesa`` if OSMesa works, and otherwise exits with
status 1 and a message naming the system packages to install.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from auv_mujoco import outputs

#: Set in the re-run process, so that it never re-runs itself again.
_NO_FALLBACK = "AUV_MUJOCO_RENDER_NO_FALLBACK"


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--task", help="domain (its first task), domain/task or Gymnasium id (default: the run's task)")
    p.add_argument("--policy", required=True, metavar="{FOLDER,RUN_DIR,pid,zero,random}",
                   help="a released policy folder (policy.json), a run directory (auv-mujoco train) or a baseline")
    p.add_argument("--trust", action="store_true",
                   help="load a run directory's pickled model (model.zip, vecnormalize.pkl) even though this machine "
                        "did not write it: it can run any code it holds (released folders never need this)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed + 1, ...)")
    p.add_argument("--task-kwarg", action="append", metavar="KEY=VALUE", dest="task_kwarg",
                   help="a task argument (YAML value), e.g. sonar=typical or imaging=true (its fan drawn with "
                        "--overlay); repeatable")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--seconds", type=float, help="video length in simulated seconds, over episodes (default 20)")
    g.add_argument("--episodes", type=int, help="whole episodes instead")
    p.add_argument("--out", required=True, help="video.mp4 (.mkv .mov .avi .webm), x.gif or frames/ (PNG)")
    p.add_argument("--camera", default="chase",
                   help="chase (smooth follow), side, bow, top, any model camera, or model:<name>")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--overlay", action="store_true",
                   help="sonar beams and a HUD (time, depth, altitude, speed, actuators, reward)")
    p.add_argument("--no-snow", action="store_true", help="no marine snow (specks drifting with the water)")
    p.add_argument("--quality", type=float, default=7.0, help="video quality 1-10 (imageio-ffmpeg; 7: x264 crf 15)")
    p.add_argument("--samples", type=int, default=0,
                   help="MSAA samples per pixel (default 0; 4 smooths edges at ~2.5x the cost on llvmpipe)")
    p.add_argument("--json", metavar="FILE", help="write the summary as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``render`` on the ``auv-mujoco`` subcommand parsers."""
    p = subparsers.add_parser("render", help="film a policy on a task: MP4, GIF or PNG frames (headless)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(func=run)
    return p


def _argv(args) -> list[str]:
    """The command line of ``args`` (for the re-run)."""
    out = ["--policy", str(args.policy), "--seed", str(args.seed), "--out", str(args.out), "--camera", args.camera,
           "--width", str(args.width), "--height", str(args.height), "--fps", repr(args.fps),
           "--quality", repr(args.quality), "--samples", str(args.samples)]
    for flag, value in (("--task", args.task), ("--seconds", args.seconds), ("--episodes", args.episodes),
                        ("--json", args.json)):
        if value is not None:
            out += [flag, repr(value) if isinstance(value, float) else str(value)]
    flags = (("--overlay", args.overlay), ("--no-snow", args.no_snow), ("--no-progress", args.no_progress),
             ("--trust", args.trust))
    return out + [f for f, on in flags if on]


def _error(msg: str, status: int = 1) -> int:
    print(f"auv-mujoco render: error: {msg}", file=sys.stderr)
    return status


def _gl_or_rerun(args) -> int | None:
    """None when this process can render; else the exit status of a re-run on a fallback backend, or 1."""
    from auv_mujoco.render import backend

    try:
        backend.check()
        return None
    except backend.GLBackendError as exc:
        here = exc.errors
    tried = []
    if not os.environ.get(_NO_FALLBACK):
        for name in backend.FALLBACKS:
            if name == os.environ.get("MUJOCO_GL", "").lower():
                continue
            reason = backend.probe(name)
            if reason is None:
                print(f"auv-mujoco render: no GL here ({'; '.join(here)}); re-running with MUJOCO_GL={name}",
                      file=sys.stderr)
                env = dict(backend.backend_env(name), **{_NO_FALLBACK: "1"})
                return subprocess.call([sys.executable, "-m", "auv_mujoco.render.cli", *_argv(args)], env=env)
            tried.append((name, reason))
    return _error(str(backend.GLBackendError(here, tried)))


def _task_of(args) -> tuple[str, str]:
    """``(domain, task)`` of ``--task``, else of the run's or released folder's own task."""
    from auv_mujoco.tasks import resolve
    from auv_mujoco.train.policy import source_task

    task = args.task
    if task is None:
        task = source_task(args.policy)
        if task is None:
            raise ValueError("--task is required with a baseline policy")
    return resolve(task)


def run(args) -> int:
    """``auv-mujoco render``; 0 on success, 1 when no GL backend works (message on stderr); ValueError on bad
    names (the callers make it status 2)."""
    status = _gl_or_rerun(args)
    if status is not None:
        return status
    from auv_mujoco.render.backend import GLBackendError
    from auv_mujoco.render.video import render_video
    from auv_mujoco.render.writers import check_out
    from auv_mujoco.tasks.gym_env import AUVEnv
    from auv_mujoco.train.policy import load_policy, source_kind

    source_kind(args.policy)  # a bad policy name fails before the task is built
    check_out(args.out, "--out")
    outputs.check_file(args.json, "--json")
    from auv_mujoco.train.config import parse_override

    task_kwargs = dict(parse_override(item, "--task-kwarg") for item in args.task_kwarg or ()) or None
    env = AUVEnv(*_task_of(args), task_kwargs=task_kwargs)
    try:
        policy = load_policy(args.policy, env, trust=args.trust, seed=args.seed)
        summary = render_video(env, policy, args.out, seconds=args.seconds, episodes=args.episodes,
                               seed=args.seed, camera=args.camera, width=args.width, height=args.height,
                               fps=args.fps, overlay=args.overlay, quality=args.quality, samples=args.samples,
                               snow=not args.no_snow, progress=not args.no_progress and sys.stderr.isatty())
    except GLBackendError as exc:
        return _error(str(exc))
    finally:
        env.close()
    eps = ", ".join(f"seed {r['seed']}: {r['sim_time_s']:.1f} s, return {r['episode_return']:.1f}"
                    + (" (terminated)" if r["terminated"] else "") for r in summary["episodes"])
    print(f"wrote {summary['out']}: {summary['frames']} frames, {summary['duration_s']:.2f} s at "
          f"{summary['fps']:g} fps, {summary['width']}x{summary['height']}, camera {summary['camera']}, "
          f"{summary['backend']} ({summary['render_fps']:.1f} frames/s); episodes: {eps}")
    if args.json:
        with outputs.atomic(args.json) as tmp:
            tmp.write_text(json.dumps(summary, indent=1))
    return 0


def main(argv=None) -> int:
    """Stand-alone entry (``python -m auv_mujoco.render.cli``), used for the re-run on a fallback backend."""
    import auv_mujoco  # noqa: F401 - sets MUJOCO_GL before mujoco is imported

    parser = add_arguments(argparse.ArgumentParser(prog="auv-mujoco render", description=__doc__))
    args = parser.parse_args(argv)
    try:
        return run(args)
    except ValueError as exc:  # bad usage: status 2, as ``auv-mujoco``'s other commands
        return _error(str(exc), 2)


if __name__ == "__main__":
    sys.exit(main())
