"""What the reproductions share: training a run to a budget (or continuing it), versions, copying results."""

from __future__ import annotations

import json
import os
import platform
import shutil
import time
from pathlib import Path

from auv_mujoco.train.rundir import RunDir


def start(out, plan: dict, paper: str, quick: bool, max_minutes: float | None = None) -> tuple[Path, dict]:
    """The results directory (created) and a copy of the budget (``max_minutes`` replacing its wall-clock cap),
    with ``plan["command"]``, the command that reproduces it; plots go to files (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = dict(plan, command=f"auv-mujoco reproduce {paper}" + (" --quick" if quick else ""))
    if max_minutes is not None:
        plan["max_minutes"] = float(max_minutes)
        plan["command"] += f" --max-minutes {max_minutes:g}"
    return out, plan


def train_to_budget(task: str, algo: str, config: str, run_dir: Path, plan: dict, seed: int = 0) -> float:
    """Train ``run_dir`` to ``plan``'s budget (its steps or its wall-clock cap, whichever ends first), continuing an
    unfinished run there; returns the training wall time in seconds. A run that used its budget is recorded in
    ``budget.json`` and not trained again by a re-run with the same budget."""
    from auv_mujoco.train.runner import train

    run_dir = Path(run_dir)
    budget = dict(timesteps=plan["timesteps"], max_minutes=plan.get("max_minutes"))
    marker = run_dir / "budget.json"
    if marker.exists():
        done = json.loads(marker.read_text())
        if {k: done.get(k) for k in budget} == budget:
            return float(done["wall_s"])
    t0 = time.time()
    if RunDir(run_dir).is_run():
        if RunDir(run_dir).steps_done() < plan["timesteps"]:
            train(resume=str(run_dir), timesteps=plan["timesteps"], progress="none",
                  max_minutes=plan.get("max_minutes"), argv=plan["command"].split())
    else:
        train(task, algo=algo, config=config, seed=seed, n_envs=plan.get("n_envs", 1), timesteps=plan["timesteps"],
              out=str(run_dir), overrides=plan.get("overrides", ()), progress="none",
              max_minutes=plan.get("max_minutes"), argv=plan["command"].split())
    wall = time.time() - t0
    marker.write_text(json.dumps(dict(budget, steps=RunDir(run_dir).steps_done(), wall_s=wall), indent=1))
    return wall


def evaluate_all(jobs: dict, workers: int = 1) -> dict:
    """``{key: evaluate() keyword arguments}`` evaluated, ``workers`` processes at once (the most episodes
    first); ``{key: result}`` in the order of ``jobs``. Each result is the same as one ``auv-mujoco evaluate`` call."""
    from auv_mujoco.train.evaluate import evaluate

    return run_all(evaluate, jobs, workers, first=lambda k: -jobs[k]["episodes"])


def run_all(fn, jobs: dict, workers: int = 1, first=None) -> dict:
    """``{key: fn(**kwargs)}`` for ``jobs`` (``{key: kwargs}``), in this process or ``workers`` fresh ones at once
    (started in the order ``first`` sorts the keys); the results in the order of ``jobs``.

    A stop ends everything and starts nothing more: Ctrl-C, SIGTERM to this process or a job's exception (raised
    here) reaches the running jobs as SIGINT (a training saves its checkpoint) and no queued job starts; a worker
    whose parent died stops its job the same way and starts no other."""
    order = sorted(jobs, key=first) if first else list(jobs)
    if workers <= 1 or len(jobs) <= 1:
        done = {k: fn(**jobs[k]) for k in order}
        return {k: done[k] for k in jobs}
    import multiprocessing
    import signal
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    results, pending = {}, list(order)
    # spawn: a fresh interpreter per worker, nothing inherited from this process's MuJoCo / torch state
    pool = ProcessPoolExecutor(min(workers, len(jobs)), mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_start, initargs=(os.getpid(),))
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler) if _main_thread() else None
    try:
        running = {}
        while pending or running:
            while pending and len(running) < workers:  # never more queued than workers: a stop leaves none behind
                k = pending.pop(0)
                running[pool.submit(_job, fn, jobs[k])] = k
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in finished:
                results[running.pop(f)] = f.result()
    except BaseException:
        for proc in list(getattr(pool, "_processes", {}).values()):  # the executor's own table of its workers
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGINT)
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    pool.shutdown(wait=True)
    return {k: results[k] for k in jobs}


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


_PARENT = None


def _worker_start(parent: int) -> None:
    """In each worker: remember the parent, take SIGINT as Ctrl-C even where it was ignored (a driver started in the
    background, or under a test runner's worker, passes SIG_IGN down), and on Linux get it when the parent dies, as
    a trial worker does."""
    import signal

    global _PARENT
    _PARENT = parent
    from auv_mujoco.train.sweep.trial import die_with_parent

    signal.signal(signal.SIGINT, signal.default_int_handler)
    die_with_parent()


def _job(fn, kwargs):
    """``fn(**kwargs)`` in a worker, unless the parent is gone: then nothing is started, and nothing more after."""
    if os.getppid() != _PARENT:
        os._exit(1)
    try:
        return fn(**kwargs)
    finally:
        if os.getppid() != _PARENT:
            os._exit(1)


def training_minutes(run_dir: Path) -> float | None:
    """The run's training clock at its last checkpoint, over every resume (evaluations after training not
    included), in minutes; None without a checkpoint."""
    state = RunDir(run_dir).checkpoint_state()
    return None if state is None else state["elapsed_s"] / 60


def training_episodes(run_dir: Path) -> int:
    """Episodes finished in training (all environments)."""
    from auv_mujoco.train.plots import monitor_episodes

    return sum(len(r) for r, _ in monitor_episodes(run_dir).values())


def versions() -> str:
    import mujoco
    import stable_baselines3
    import torch

    import auv_mujoco

    return (f"auv_mujoco {auv_mujoco.__version__}, mujoco {mujoco.__version__}, stable-baselines3 "
            f"{stable_baselines3.__version__}, torch {torch.__version__}, Python {platform.python_version()}, "
            f"{platform.machine()}; {time.strftime('%Y-%m-%d')}")


def how_made(command: str, extra: str = "") -> list[str]:
    """The closing section of a results page: the command, the versions and ``extra``."""
    return ["", "## How this was made", "", "```", command, "```", "", f"{versions()}.{' ' + extra if extra else ''}",
            ""]


DISCUSSION = "\n## Discussion\n"


def copy_to(docs, files) -> None:
    """Copy the page and figures to ``docs``; a page there keeps its hand-written ``## Discussion`` section (the
    analysis of the published run), placed after the regenerated tables."""
    if docs is None:
        return
    docs = Path(docs)
    docs.mkdir(parents=True, exist_ok=True)
    for f in files:
        dest = docs / Path(f).name
        kept = ""
        if dest.suffix == ".md" and dest.exists() and DISCUSSION in dest.read_text():
            after = dest.read_text().split(DISCUSSION, 1)[1]
            kept = DISCUSSION + after.split("\n## ", 1)[0]  # up to the next section
        shutil.copy(f, dest)
        if kept:
            text = dest.read_text()
            head, sep, tail = text.partition("\n## How this was made\n")
            dest.write_text(head.rstrip("\n") + "\n" + kept.rstrip("\n") + "\n\n" + (sep + tail).lstrip("\n")
                            if sep else text.rstrip("\n") + "\n" + kept)
