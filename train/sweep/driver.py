"""Running a sweep: check the arguments, prepare the sweep directory, hand the unfinished trials to a backend and
build the report (also after Ctrl-C, from what finished)."""

from __future__ import annotations

import time
from pathlib import Path

from auv_mujoco import outputs
from auv_mujoco.train.sweep import report as sweep_report
from auv_mujoco.train.sweep.dirs import default_dir, prepare, read_result, trial_dir
from auv_mujoco.train.sweep.expansion import load_sweep
from auv_mujoco.train.sweep.progress import Progress

BACKENDS = ("local", "ray")


def _check_backend_arguments(backend: str, address, workers) -> None:
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if backend == "local" and address is not None:
        raise ValueError("--address is for --backend ray (the local backend runs on this machine)")
    if backend == "ray":  # fail before writing anything when Ray is missing
        from auv_mujoco.train.sweep import ray_tune

        ray_tune.require_ray()


def _run_backend(backend: str, todo, sweep, sweep_dir: Path, progress, address, workers, retries) -> None:
    if backend == "local":
        from auv_mujoco.train.sweep import local

        local.run_local(todo, sweep_dir, progress, workers=workers, retries=retries)
    else:
        from auv_mujoco.train.sweep import ray_tune

        ray_tune.run_ray(todo, sweep_dir, progress, address=address, workers=workers, retries=retries,
                         cpus=sweep.definition.resources.cpus)


def run_sweep(path, backend: str = "local", address: str | None = None, out=None, quick: bool = False,
              workers: int | None = None, retries: int | None = None, quiet: bool = False, stream=None) -> dict:
    """Run (or continue) a sweep and write its table and plots; returns ``{"dir", "rows", "failed", ...}``."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend '{backend}'; valid: {', '.join(BACKENDS)}")
    sweep = load_sweep(path, quick=quick)
    _check_backend_arguments(backend, address, workers)
    sweep_dir = Path(out) if out else default_dir(sweep)
    outputs.check_dir(sweep_dir, "--out", create=False)
    retries = sweep.definition.retries if retries is None else retries
    todo, finished = prepare(sweep, sweep_dir)
    progress = Progress(sweep, sweep_dir, backend, stream=stream, quiet=quiet)
    for t in finished:
        progress.record(t.trial_id, "done", read_result(trial_dir(sweep_dir, t.trial_id)))
    if not quiet:
        print(f"sweep {sweep.name}: {len(sweep.trials)} trials in {sweep_dir} ({len(finished)} finished, skipped; "
              f"{len(todo)} to run on the {backend} backend)", file=progress.stream, flush=True)
    progress.show()
    t0 = time.time()
    try:
        if todo:
            _run_backend(backend, todo, sweep, sweep_dir, progress, address, workers, retries)
    except KeyboardInterrupt:  # the workers saved their checkpoints: leave the table of what finished
        sweep_report.build(sweep, sweep_dir)
        raise
    report = sweep_report.build(sweep, sweep_dir)
    report.update(dir=sweep_dir, ran=len(todo), skipped=len(finished), wall_s=time.time() - t0)
    return report


