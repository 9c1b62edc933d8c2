"""``auv-mujoco sweep SWEEP.yaml``: a grid of training runs (settings x seeds), each evaluated on held-out seeds.

A sweep file (YAML) names the task, the algorithm and its configuration, what to vary and the budget::

    name: paper001-architectures
    task: seafloor_following/paper
    algo: ddpg
    config: paper001-ddpg          # named configuration or a YAML file (relative to the sweep file)
    set: {eval_freq: 6000}         # --set overrides for every trial (dotted keys for nested ones)
    grid:                          # cartesian product: "arch" or any --set key
      arch: [64-64, 400-300, 256-256, 100-50-25]
    settings: []                   # optional explicit list of settings (mappings), crossed with the grid
    seeds: [0, 1, 2, 3, 4]         # or {start: 0, count: 5}
    budget: {timesteps: 300000, max_minutes: null, n_envs: 1}   # optional min_timesteps: the cap stops a trial
                                   # only past these steps (whichever comes later)
    evaluation: {episodes: 10, seed_start: 100000}   # held-out seeds seed_start .. seed_start + episodes - 1
                                   # (optional task_kwargs: the evaluation task's arguments, e.g. {time_limit: 60})
    metric: return                 # ranks the trials ("best so far"); a key of evaluate()'s summary
    mode: max
    report: {metrics: [return, altitude_error_mse]}  # summarised per setting and plotted
    retries: 2                     # restarts from the last checkpoint of a trial whose worker died
    resources: {cpus: 1}           # CPUs per trial (Ray)
    quick: {budget: {timesteps: 300}, evaluation: {episodes: 1}, set: {task_kwargs.time_limit: 20}}

Every trial is an ordinary run directory (``auv-mujoco train``'s layout) ``SWEEP_DIR/trials/<trial id>/`` with
``trial.json`` (what to run), ``result.json`` (what came out, written by the trial itself) and ``eval.json``.
The trial id is a function of the setting and the seed only, so the table (``results.csv``, ``results.md``,
``summary.csv``) and the plots (``plots/<metric>.png``), built from the ``result.json`` files, are the same
whichever backend ran the trials: ``local`` (a pool of worker processes on this machine, no Ray needed) or
``ray`` (Ray Tune on a running cluster). Re-running a sweep skips the trials that finished; a trial whose worker
died is restarted from its last checkpoint (``auv-mujoco train --resume``); a trial that raises records its
error in the table and the others go on.

Modules: ``spec`` (the sweep file as checked dataclasses), ``reading`` (YAML, ``--quick``), ``expansion`` (trials
and their ids), ``dirs`` (the sweep directory), ``progress``, ``report``, the backends ``local`` and ``ray_tune``,
``trial`` (the worker), ``driver`` (:func:`run_sweep`) and ``cli`` (``auv-mujoco sweep``, not imported here:
the command line sits above the library).
"""

from __future__ import annotations

from auv_mujoco.train.sweep.dirs import default_dir, prepare, read_result
from auv_mujoco.train.sweep.driver import BACKENDS, run_sweep
from auv_mujoco.train.sweep.expansion import Sweep, Trial, expand, load_sweep, schedule_order, trial_id
from auv_mujoco.train.sweep.metrics import metric_names
from auv_mujoco.train.sweep.progress import Progress
from auv_mujoco.train.sweep.reading import QUICK_DEFAULT, read_spec
from auv_mujoco.train.sweep.spec import Budget, Evaluation, Report, Resources, SweepSpec, Variation

__all__ = ["BACKENDS", "QUICK_DEFAULT", "Budget", "Evaluation", "Progress", "Report", "Resources", "Sweep",
           "SweepSpec", "Trial", "Variation", "default_dir", "expand", "load_sweep", "metric_names", "prepare",
           "read_result", "read_spec", "run_sweep", "schedule_order", "trial_id"]
