"""The Ray backend of ``auv-mujoco sweep``: the trials as one Ray Tune grid on a running cluster.

Ray is optional (``pip install 'auv_mujoco[ray]'``) and imported only here. Each Tune trial runs the same trial
process as the local backend (``python -m auv_mujoco.train.sweep.trial TRIAL_DIR``) in the trial's run directory,
which therefore must be on a filesystem every node sees at the same path (NFS or similar, as usual on a cluster);
when it is not, the result still comes back through Tune and the driver writes ``result.json``, but the run
directories (checkpoints, logs) stay on the nodes that trained them. A trial whose worker or node died is
restarted by Tune (``FailureConfig(max_failures=retries)``) and continues from its last checkpoint.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from auv_mujoco.train.rundir import atomic_write
from auv_mujoco.train.sweep.dirs import failed_result, read_result, trial_dir

RAY_PIN = "ray[tune]==2.61.0"


def require_ray():
    try:
        import ray  # noqa: F401
        from ray import tune  # noqa: F401
    except ImportError:
        raise ValueError(f"the ray backend needs Ray Tune: pip install 'auv_mujoco[ray]' ({RAY_PIN}), "
                         f"or use --backend local") from None


def _trainable(config: dict, specs: dict) -> None:
    """Tune function trainable: one trial in its own process (the runner needs a main thread for its signal
    handlers; the local backend runs the very same command), reported once: its metrics and the whole result.
    A process that died without a result raises, so that Tune retries the trial (from its checkpoint)."""
    from ray import tune

    from auv_mujoco.train.sweep.workers import exit_text, spawn, stop

    tdir = Path(config["trial_dir"])
    if not (tdir / "trial.json").exists():  # a node that does not share the sweep directory
        tdir.mkdir(parents=True, exist_ok=True)
        (tdir / "trial.json").write_text(json.dumps(specs[config["trial_dir"]], indent=1))
    proc = spawn(tdir, forked=False)  # Ray's worker processes are Ray's to manage: a plain interpreter
    try:
        rc = proc.wait()
    finally:  # Tune stopping the trial: let the worker save its checkpoint
        stop(proc)
    result = read_result(tdir)
    if result is None:
        raise RuntimeError(f"trial worker {proc.pid} died ({exit_text(rc)}) without a result")
    metrics = {k: v for k, v in (result.get("metrics") or {}).items() if isinstance(v, (int, float))}
    tune.report(dict(metrics, trial_ok=int(result["status"] == "ok"), result_json=json.dumps(result)))


def _progress_callback(progress):
    from ray import tune

    class ProgressCallback(tune.Callback):
        """Tune's trial events as the sweep's progress line (the same as the local backend's)."""

        @staticmethod
        def _tid(trial):
            return Path(trial.config["trial_dir"]).name

        def on_trial_start(self, iteration, trials, trial, **info):
            progress.set(self._tid(trial), "running")

        def on_trial_recover(self, iteration, trials, trial, **info):
            progress.set(self._tid(trial), "retrying")

        def on_trial_complete(self, iteration, trials, trial, **info):
            result = read_result(Path(trial.config["trial_dir"]))
            if result is None and trial.last_result and "result_json" in trial.last_result:
                result = json.loads(trial.last_result["result_json"])
            ok = result is not None and result.get("status") == "ok"
            progress.set(self._tid(trial), "done" if ok else "failed", result)

        def on_trial_error(self, iteration, trials, trial, **info):
            progress.set(self._tid(trial), "failed")

    return ProgressCallback()


def _connect(address, workers, cpus) -> bool:
    """Connect to (or, for ``local``, start) Ray; True when this call did, so it is to shut Ray down again."""
    import ray

    if ray.is_initialized():
        return False
    quiet = dict(log_to_driver=False, logging_level="warning")
    if address == "local":  # a private Ray instance for this command, even where another Ray runs
        ray.init(address="local", num_cpus=int((workers or 1) * cpus + 0.999), include_dashboard=False, **quiet)
        return True
    address = address or os.environ.get("RAY_ADDRESS") or "auto"
    try:
        ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError) as exc:
        raise ValueError(f"no Ray cluster at '{address}' ({exc}); start one with 'ray start --head' or give "
                         f"--address host:port") from None
    return True


def _tuner(by_dir: dict, storage: Path, workers, retries: int, cpus: float, progress):
    from ray import tune

    name = f"tune-{len(list(storage.glob('tune-*'))) + 1}"
    return tune.Tuner(
        tune.with_resources(tune.with_parameters(_trainable, specs={d: t.spec for d, t in by_dir.items()}),
                            {"cpu": cpus}),
        param_space={"trial_dir": tune.grid_search(list(by_dir))},
        tune_config=tune.TuneConfig(max_concurrent_trials=workers,
                                    trial_name_creator=lambda t: Path(t.config["trial_dir"]).name,
                                    trial_dirname_creator=lambda t: Path(t.config["trial_dir"]).name),
        run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=0,
                                  failure_config=tune.FailureConfig(max_failures=retries),
                                  callbacks=[_progress_callback(progress)]))


def _write_missing_results(grid, by_dir: dict, progress) -> None:
    """A ``result.json`` for every trial that has none on this machine: the one Tune brought back (no shared
    filesystem) or a failure with Tune's error."""
    for r in grid:
        d = r.config["trial_dir"]
        if read_result(Path(d)) is not None:
            continue
        t = by_dir[d]
        if r.metrics and "result_json" in r.metrics:  # no shared filesystem: the result came back via Tune
            result = json.loads(r.metrics["result_json"])
        else:
            result = failed_result(t, f"ray: {str(r.error or 'no result').splitlines()[0][:400]}", None)
        Path(d).mkdir(parents=True, exist_ok=True)
        atomic_write(Path(d) / "result.json", json.dumps(result, indent=1))
        progress.set(t.trial_id, "done" if result["status"] == "ok" else "failed", result)


def run_ray(trials, sweep_dir, progress, address: str | None = None, workers: int | None = None, retries: int = 2,
            cpus: float = 1) -> None:
    """Run ``trials`` as a Ray Tune grid; every trial ends with a result.json in its directory."""
    import ray

    sweep_dir = Path(sweep_dir).resolve()
    by_dir = {str(trial_dir(sweep_dir, t.trial_id)): t for t in trials}
    storage = sweep_dir / "ray"
    storage.mkdir(parents=True, exist_ok=True)
    connected = _connect(address, workers, cpus)
    try:
        grid = _tuner(by_dir, storage, workers, retries, cpus, progress).fit()
        _write_missing_results(grid, by_dir, progress)
    finally:
        if connected:
            ray.shutdown()
