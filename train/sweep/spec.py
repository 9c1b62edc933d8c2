"""The sweep file as frozen dataclasses, each checking itself in ``__post_init__`` (the format: the package doc)."""

from __future__ import annotations

import itertools
import re
from dataclasses import asdict, dataclass, field, fields, replace

import yaml

from auv_mujoco.train.rundir import EVAL_SEED_OFFSET
from auv_mujoco.train.schema import POSITIVE, check_min_timesteps, check_n_envs
from auv_mujoco.train.sweep.metrics import metric_names

TOP_KEYS = ("name", "task", "algo", "config", "set", "grid", "settings", "seeds", "budget", "evaluation", "metric",
            "mode", "report", "retries", "resources", "quick")
QUICK_KEYS = ("set", "budget", "evaluation", "seeds")
SEED_RANGE_KEYS = ("start", "count")


def check_keys(section, valid, where: str) -> None:
    """ValueError unless ``section`` is a mapping whose keys are all in ``valid``."""
    if not isinstance(section, dict):
        raise ValueError(f"{where} must be a mapping, got {type(section).__name__}")
    bad = sorted(str(k) for k in set(section) - set(valid))
    if bad:
        raise ValueError(f"unknown key(s) {bad} in {where}; valid: {', '.join(valid)}")


def value_text(value) -> str:
    """A YAML value as the text of ``--set key=value`` (the runner parses it back), of labels and of trial ids."""
    if isinstance(value, str):
        return value
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9).strip()  # read back by yamlio
    return text[:-3].strip() if text.endswith("...") else text


def slug(text: str) -> str:
    """``text`` as a plain directory name (runs of other characters become ``-``)."""
    return re.sub(r"[^A-Za-z0-9._=+-]+", "-", text).strip("-") or "x"


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class Budget:
    """Per trial: environment steps (``None``: the configuration's ``n_timesteps``), an optional wall-clock cap in
    minutes, the steps before which that cap does not stop a trial (``min_timesteps``: the cap or these steps,
    whichever comes later) and the number of training environments."""

    timesteps: int | None = None
    max_minutes: float | None = None
    n_envs: int = 1
    min_timesteps: int | None = None

    def __post_init__(self):
        if self.timesteps is not None and (not _is_int(self.timesteps) or self.timesteps <= 0):
            raise ValueError(f"budget.timesteps must be a positive integer, got {self.timesteps!r}")
        if self.max_minutes is not None and not POSITIVE.accepts(self.max_minutes):
            raise ValueError(f"budget.max_minutes must be {POSITIVE.describe()} (or null), got {self.max_minutes!r}")
        check_n_envs(self.n_envs, flag="budget.n_envs")
        if self.min_timesteps is not None:
            if not _is_int(self.min_timesteps) or self.min_timesteps <= 0:
                raise ValueError(f"budget.min_timesteps must be a positive integer, got {self.min_timesteps!r}")
            check_min_timesteps(self.min_timesteps, self.max_minutes, self.timesteps,
                                ("budget.min_timesteps", "budget.max_minutes", "budget.timesteps"))


@dataclass(frozen=True)
class Evaluation:
    """The held-out evaluation of every trial: ``episodes`` with seeds ``seed_start`` .. ``seed_start + episodes -
    1``; ``task_kwargs``: the evaluation task's arguments (checked against the task by :class:`SweepSpec`)."""

    episodes: int = 10
    seed_start: int = 100_000
    task_kwargs: dict | None = None

    def __post_init__(self):
        if not isinstance(self.episodes, int) or self.episodes < 1:
            raise ValueError(f"evaluation.episodes must be a positive integer, got {self.episodes!r}")
        if not isinstance(self.seed_start, int) or self.seed_start < 0:
            raise ValueError(f"evaluation.seed_start must be a non-negative integer, got {self.seed_start!r}")

    @property
    def held_out_seeds(self) -> range:
        return range(int(self.seed_start), int(self.seed_start) + self.episodes)

    def as_dict(self) -> dict:
        """As the sweep file gives it (``task_kwargs`` only where it is given)."""
        out = dict(episodes=self.episodes, seed_start=self.seed_start)
        return out if self.task_kwargs is None else dict(out, task_kwargs=self.task_kwargs)


@dataclass(frozen=True)
class Report:
    """The metrics summarised per setting and plotted."""

    metrics: list = field(default_factory=lambda: ["return"])

    def __post_init__(self):
        if not isinstance(self.metrics, list) or not self.metrics:
            raise ValueError("report.metrics must be a non-empty list of metric names")

    def including(self, metric: str) -> Report:
        """This report with ``metric`` (the ranking metric) first where it is not listed."""
        return self if metric in self.metrics else replace(self, metrics=[metric] + list(self.metrics))


@dataclass(frozen=True)
class Resources:
    """What each trial takes on a Ray cluster."""

    cpus: float = 1

    def __post_init__(self):
        if not isinstance(self.cpus, (int, float)) or self.cpus <= 0:
            raise ValueError(f"resources.cpus must be positive, got {self.cpus!r}")


BUDGET_KEYS = tuple(f.name for f in fields(Budget))
EVAL_KEYS = tuple(f.name for f in fields(Evaluation))
REPORT_KEYS = tuple(f.name for f in fields(Report))
RESOURCE_KEYS = tuple(f.name for f in fields(Resources))


@dataclass(frozen=True)
class Variation:
    """What varies: the cartesian product of ``grid`` (``{key: [values]}``) crossed with the explicit ``settings``
    (a list of ``{key: value}``); ``None``: not given."""

    grid: dict | None = None
    settings: list | None = None

    def __post_init__(self):
        if self.grid is not None:
            if not isinstance(self.grid, dict):
                raise ValueError("grid must be a mapping of key: [values]")
            if not self.grid:
                raise ValueError("grid is empty: give at least one key with a list of values (or leave grid out to "
                                 "vary only the seeds)")
            for key, values in self.grid.items():
                if not isinstance(values, list):
                    raise ValueError(f"grid key '{key}' must be a list of values, got {values!r}")
                if not values:
                    raise ValueError(f"grid key '{key}' is empty: give at least one value")
        if self.settings is not None:
            if not isinstance(self.settings, list) or not all(isinstance(s, dict) for s in self.settings):
                raise ValueError("settings must be a list of mappings (key: value)")
            if not self.settings:
                raise ValueError("settings is empty: give at least one setting (or leave settings out)")
        explicit_keys = [k for s in self.settings or [] for k in s]
        both = sorted(set(self.grid or {}) & set(explicit_keys))
        if both:
            raise ValueError(f"key(s) {both} are in both grid and settings")
        for key in list(self.grid or {}) + explicit_keys:
            if key in ("seed", "seeds"):
                raise ValueError(f"'{key}' cannot be varied in grid or settings: list the seeds under 'seeds'")

    def combinations(self) -> list[dict]:
        """Every setting: each explicit setting (or none) with each combination of the grid's values."""
        grid = self.grid or {}
        return [dict(s) | dict(zip(grid, combo))
                for s in self.settings or [{}] for combo in itertools.product(*grid.values())]

    def varied_keys(self) -> list[str]:
        """The keys that vary, in order of appearance."""
        keys = []
        for setting in self.combinations():
            keys += [k for k in setting if k not in keys]
        return keys


def check_seeds(value, where: str = "seeds") -> None:
    """ValueError unless ``value`` is a non-empty list of distinct non-negative integers."""
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where} is empty: give a list of seeds, e.g. [0, 1, 2] or {{start: 0, count: 3}}")
    if not all(_is_int(s) and s >= 0 for s in value):
        raise ValueError(f"{where} must be non-negative integers, got {value}")
    if len(set(value)) != len(value):
        raise ValueError(f"{where} has duplicates: {value}")


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file (after ``--quick``): names resolved (``task`` canonical, ``config`` a path where it
    names a YAML file beside the sweep file); ``fixed``: the ``set`` overrides of every trial but ``arch``, which is
    ``arch`` (``None``: the configuration's)."""

    name: str
    task: str
    algo: str
    config: str | None
    fixed: dict
    arch: object
    variation: Variation
    seeds: list
    budget: Budget
    evaluation: Evaluation
    metric: str
    mode: str
    report: Report
    retries: int
    resources: Resources

    def __post_init__(self):
        from auv_mujoco.train.envs import check_task_kwargs

        check_seeds(self.seeds)
        check_task_kwargs(self.task, self.evaluation.task_kwargs, "evaluation.task_kwargs")
        held_out = set(self.evaluation.held_out_seeds)
        used = {s + i + off for s in self.seeds for i in range(self.budget.n_envs) for off in (0, EVAL_SEED_OFFSET)}
        if held_out & used:
            raise ValueError(f"evaluation seeds {min(held_out)}..{max(held_out)} overlap the training seeds "
                             f"{sorted(held_out & used)[:5]}: move evaluation.seed_start")
        if self.mode not in ("max", "min"):
            raise ValueError(f"mode must be max or min, got {self.mode!r}")
        available = metric_names(self.task, self.evaluation.task_kwargs)
        unknown = [m for m in self.report.metrics if m not in available]
        if unknown:
            raise ValueError(f"metric(s) {unknown} are not produced by evaluating {self.task}; available: "
                             f"{', '.join(sorted(available))}")
        if not isinstance(self.retries, int) or self.retries < 0:
            raise ValueError(f"retries must be a non-negative integer, got {self.retries!r}")
        if slug(self.name) != self.name:
            raise ValueError(f"name '{self.name}' must be a plain directory name (letters, digits, . _ = + -)")

    def as_dict(self) -> dict:
        """The resolved sweep file as ``sweep.yaml`` records it (values of ``set``, ``grid``, ``settings`` as text)."""
        grid, settings = self.variation.grid or {}, self.variation.settings or []
        return dict(name=self.name, task=self.task, algo=self.algo, config=self.config,
                    set=self.fixed | ({} if self.arch is None else {"arch": value_text(self.arch)}),
                    grid={k: [value_text(v) for v in vs] for k, vs in grid.items()},
                    settings=[{k: value_text(v) for k, v in s.items()} for s in settings],
                    seeds=list(self.seeds), budget=asdict(self.budget), evaluation=self.evaluation.as_dict(),
                    metric=self.metric, mode=self.mode, report=asdict(self.report), retries=self.retries,
                    resources=asdict(self.resources))
