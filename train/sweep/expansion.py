"""Expanding a sweep spec into its trials: settings (grid x settings) x seeds, each with a deterministic id."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from auv_mujoco.train.sweep.reading import read_spec
from auv_mujoco.train.sweep.spec import SweepSpec, slug, value_text


@dataclass(frozen=True)
class Trial:
    """One run of the sweep: a setting (the varied keys and their values) and a seed."""

    trial_id: str
    setting: dict
    setting_label: str
    seed: int
    spec: dict = field(repr=False)  # what trial.json holds


@dataclass(frozen=True)
class Sweep:
    """A sweep file expanded: ``definition`` (the checked spec), its trials in file order and the varied keys."""

    definition: SweepSpec
    source: str
    trials: list[Trial]
    varied: list[str]  # the keys that vary, in order
    quick: bool = False

    @property
    def name(self) -> str:
        return self.definition.name

    @cached_property
    def spec(self) -> dict:
        """The resolved sweep file (after ``--quick``), as ``sweep.yaml`` holds it."""
        return self.definition.as_dict()

    @property
    def metric(self) -> str:
        return self.definition.metric

    @property
    def mode(self) -> str:
        return self.definition.mode

    def report_metrics(self) -> list[str]:
        return list(self.definition.report.metrics)


def trial_id(setting: dict, seed: int) -> str:
    """Deterministic directory name of a trial: ``key=value_..._s<seed>`` (a hash where that is not enough)."""
    label = "_".join(f"{k}={value_text(v)}" for k, v in setting.items()) or "base"
    name = slug(label)
    canonical = json.dumps([sorted((k, value_text(v)) for k, v in setting.items()), seed])
    if name != label or len(name) > 100:
        name = f"{name[:80]}-{hashlib.sha1(canonical.encode()).hexdigest()[:8]}"
    return f"{name}_s{seed}"


def _trial_record(spec: SweepSpec, setting: dict, label: str, seed: int, arch, overrides: list, timesteps: int
                  ) -> dict:
    """What ``trial.json`` holds: everything the trial worker needs, and what makes two sweeps' trials differ."""
    ev = spec.evaluation
    return dict(trial_id=trial_id(setting, seed), sweep=spec.name,
                setting={k: value_text(v) for k, v in setting.items()}, setting_label=label, seed=seed,
                task=spec.task, algo=spec.algo, config=spec.config,
                arch=None if arch is None else value_text(arch), overrides=overrides, timesteps=timesteps,
                max_minutes=spec.budget.max_minutes, n_envs=spec.budget.n_envs,
                evaluation=dict(episodes=ev.episodes, seed_start=int(ev.seed_start),
                                task_kwargs=dict(ev.task_kwargs or {})),
                # only when set: the records of sweeps without it stay as they were
                **({} if spec.budget.min_timesteps is None else {"min_timesteps": spec.budget.min_timesteps}))


def _setting_trials(spec: SweepSpec, setting: dict) -> list[Trial]:
    """The trials of one setting (one per seed); its configuration resolved first (ValueError naming it)."""
    from auv_mujoco.train import config as cfgmod

    arch = setting.get("arch", spec.arch)
    overrides = [f"{k}={value_text(v)}" for k, v in spec.fixed.items()]
    overrides += [f"{k}={value_text(v)}" for k, v in setting.items() if k != "arch"]
    label = ", ".join(f"{k}={value_text(v)}" for k, v in setting.items()) or "base"
    try:  # unknown keys, bad values of named keys, bad architectures: before anything runs
        resolved = cfgmod.resolve(spec.algo, spec.task, spec.config, None if arch is None else value_text(arch),
                                  overrides)
    except ValueError as exc:
        raise ValueError(f"setting '{label}': {exc}") from None
    timesteps = int(spec.budget.timesteps or resolved["n_timesteps"])
    return [Trial(trial_id(setting, seed), dict(setting), label, seed,
                  _trial_record(spec, setting, label, seed, arch, overrides, timesteps)) for seed in spec.seeds]


def expand(spec: SweepSpec, source, quick: bool = False) -> Sweep:
    """The sweep of ``spec``: every setting x every seed, in file order; ValueError where two trials share an id."""
    trials, ids = [], set()
    for setting in spec.variation.combinations():
        for trial in _setting_trials(spec, setting):
            if trial.trial_id in ids:
                raise ValueError(f"two trials have the id '{trial.trial_id}': make the settings differ")
            ids.add(trial.trial_id)
            trials.append(trial)
    return Sweep(spec, str(source), trials, spec.variation.varied_keys(), quick)


def load_sweep(path, quick: bool = False) -> Sweep:
    """Read and validate a sweep file; every error names what is wrong and nothing is launched or written."""
    return expand(read_spec(path, quick=quick), Path(path), quick)


def schedule_order(sweep: Sweep) -> list[Trial]:
    """Seed-major: every setting gets its first seed before any gets its second (early partial spreads)."""
    seeds = sweep.definition.seeds
    position = {t.trial_id: i for i, t in enumerate(sweep.trials)}
    return sorted(sweep.trials, key=lambda t: (seeds.index(t.seed), position[t.trial_id]))
