"""Reading a sweep file: its YAML (``yamlio``), the keys of each section, ``--quick`` merged in, the spec built."""

from __future__ import annotations

import copy
from pathlib import Path

from auv_mujoco.train import yamlio
from auv_mujoco.train.config import parse_override
from auv_mujoco.train.sweep.spec import (
    BUDGET_KEYS,
    EVAL_KEYS,
    QUICK_KEYS,
    REPORT_KEYS,
    RESOURCE_KEYS,
    SEED_RANGE_KEYS,
    TOP_KEYS,
    Budget,
    Evaluation,
    Report,
    Resources,
    SweepSpec,
    Variation,
    check_keys,
)

# --quick when the sweep file has no "quick" section: a few hundred steps, short episodes, one evaluation episode.
QUICK_DEFAULT = {"budget": {"timesteps": 300, "max_minutes": None, "min_timesteps": None},
                 "evaluation": {"episodes": 1},
                 "set": {"task_kwargs.time_limit": 20, "eval_episodes": 1}}
_QUICK_OFF_POLICY = {"learning_starts": 50}
_QUICK_PPO = {"n_steps": 64, "batch_size": 32}
_SECTIONS = (("budget", BUDGET_KEYS), ("evaluation", EVAL_KEYS), ("report", REPORT_KEYS),
             ("resources", RESOURCE_KEYS), ("quick", QUICK_KEYS))


def set_items(section, where: str) -> dict:
    """``set`` as a mapping ``{key: value}`` (also accepts a list of ``key=value`` strings)."""
    if section is None:
        return {}
    if isinstance(section, list):
        out = {}
        for item in section:
            if not isinstance(item, str) or "=" not in item:
                raise ValueError(f"{where}: expected key=value, got {item!r}")
            key, value = parse_override(item)
            out[key] = value
        return out
    if not isinstance(section, dict):
        raise ValueError(f"{where} must be a mapping of key: value")
    return {str(k): v for k, v in section.items()}


def _read_mapping(path: Path) -> dict:
    """The sweep file's mapping, its top-level and section keys checked (the task and the algorithm are not)."""
    raw = yamlio.load(path, "sweep file")
    if not isinstance(raw, dict):
        raise ValueError(f"sweep file '{path}' must be a mapping of {', '.join(TOP_KEYS)}")
    check_keys(raw, TOP_KEYS, f"sweep file '{path}'")
    for key in ("task", "algo"):
        if key not in raw:
            raise ValueError(f"sweep file '{path}' lacks '{key}'")
    return raw


def _check_sections(raw: dict) -> None:
    for key, valid in _SECTIONS:
        if raw.get(key) is not None:
            check_keys(raw[key], valid, key)
    if isinstance(raw.get("quick"), dict):
        for key, valid in (("budget", BUDGET_KEYS), ("evaluation", EVAL_KEYS)):
            if raw["quick"].get(key) is not None:
                check_keys(raw["quick"][key], valid, f"quick.{key}")


def quick_version(spec: dict, algo: str, valid_cfg_keys) -> dict:
    """The sweep file under ``--quick``: its ``quick`` section merged in (without one: :data:`QUICK_DEFAULT` and the
    algorithm's short-run keys)."""
    quick, extra = spec.get("quick"), {}
    if not quick:
        quick = QUICK_DEFAULT
        if "learning_starts" in valid_cfg_keys:
            extra.update(_QUICK_OFF_POLICY)
        if algo == "ppo":
            extra.update(_QUICK_PPO)
    out = copy.deepcopy(spec)
    for key in ("budget", "evaluation"):
        out[key] = dict(out.get(key) or {}) | (quick.get(key) or {})
    out["set"] = set_items(out.get("set"), "set") | set_items(quick.get("set"), "quick.set") | extra
    if "seeds" in quick:
        out["seeds"] = quick["seeds"]
    return out


def _config_path(config, sweep_file: Path):
    """A relative YAML configuration that lies beside the sweep file, as its absolute path; else as given."""
    if config is not None and Path(str(config)).suffix in (".yml", ".yaml") and not Path(str(config)).is_absolute():
        beside = sweep_file.parent / str(config)
        if beside.exists():
            return str(beside.resolve())
    return config


def _seed_list(value):
    """``seeds`` as a list (``{start, count}`` and a single seed expanded; anything else as given, for the checks)."""
    if isinstance(value, dict):
        check_keys(value, SEED_RANGE_KEYS, "seeds")
        start = int(value.get("start", 0))
        value = list(range(start, start + int(value.get("count", 0))))
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value]
    return value


def _string_keys(value):
    return {str(k): v for k, v in value.items()} if isinstance(value, dict) else value


def _variation(spec: dict) -> Variation:
    settings = spec.get("settings")
    if isinstance(settings, list):
        settings = [_string_keys(s) for s in settings]
    return Variation(grid=_string_keys(spec.get("grid")), settings=settings)


def _build(spec: dict, path: Path, task: str, algo: str) -> SweepSpec:
    fixed = set_items(spec.get("set"), "set")
    arch = fixed.pop("arch", None)  # "arch" under set: the architecture of every trial
    variation = _variation(spec)
    budget = Budget(**(spec.get("budget") or {}))
    evaluation = Evaluation(**(spec.get("evaluation") or {}))
    metric = str(spec.get("metric", "return"))
    report = Report(**({"metrics": [metric]} | (spec.get("report") or {}))).including(metric)
    resources = Resources(**({"cpus": budget.n_envs} | (spec.get("resources") or {})))
    return SweepSpec(name=str(spec.get("name") or path.stem), task=task, algo=algo,
                     config=_config_path(spec.get("config"), path), fixed=fixed, arch=arch, variation=variation,
                     seeds=_seed_list(spec.get("seeds", [0])), budget=budget, evaluation=evaluation, metric=metric,
                     mode=spec.get("mode", "max"), report=report, retries=spec.get("retries", 2),
                     resources=resources)


def read_spec(path, quick: bool = False) -> SweepSpec:
    """Read and check the sweep file ``path`` (``quick``: its ``--quick`` version); ValueError naming what is
    wrong (the configuration of each setting is checked by the expansion)."""
    from auv_mujoco.train import config as cfgmod
    from auv_mujoco.train.envs import task_name

    path = Path(path)
    raw = _read_mapping(path)
    task = task_name(str(raw["task"]))  # ValueError listing the valid tasks
    algo = str(raw["algo"])
    valid_cfg_keys = cfgmod.valid_keys(algo)  # ValueError listing the algorithms
    _check_sections(raw)
    spec = quick_version(raw, algo, valid_cfg_keys) if quick else dict(raw)
    return _build(spec, path, task, algo)
