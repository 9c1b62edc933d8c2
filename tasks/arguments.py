"""The checks of every task's arguments and of the environments' ``reset`` arguments, one definition each.

:func:`check_task_kwargs` runs in :func:`auv_mujoco.tasks.load` before anything is built, so the CPU
:class:`~auv_mujoco.tasks.gym_env.AUVEnv`, the vector env and the Warp env (which also draws its episodes with the CPU
task: :mod:`~auv_mujoco.tasks.warp_episodes`) refuse the same values with the same message;
:func:`check_time_limit` runs again in :func:`~auv_mujoco.tasks.environment.make_environment`, for a task factory
called directly. Each error is a ``ValueError`` naming the argument, its value and what is allowed.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np

from auv_mujoco.tasks.eca_a9.corrections import names as correction_names

#: Largest ocean-current speed (m/s) a task accepts: the Gulf Stream, the fastest ocean current, peaks at about
#: 2.5 m/s near the surface (NOAA Ocean Service, "How fast is the Gulf Stream?": "maximum speed typically about 5.6
#: miles per hour (nine kilometers per hour)"). A current of 100 m/s is no sea; the ECA A9 tops out at 2 m/s.
MAX_CURRENT = 2.5
#: Seeds are those numpy's ``RandomState`` takes (every task's generator).
SEED_BOUND = 2**32
#: dm_control ``Environment`` arguments a task leaves to the caller; the others (time limit, control step, substeps)
#: are the task's own (``task_kwargs`` ``time_limit``, the obstacle course's ``dt``).
ENVIRONMENT_KWARGS = ("flat_observation", "legacy_step")


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def _interval(name: str, value, low: float, high: float = math.inf, low_open: bool = False) -> float:
    v = _real(name, value)
    if not (math.isfinite(v) and (v > low if low_open else v >= low) and v <= high):
        allowed = (f"in {'(' if low_open else '['}{low:g}, {high:g}]" if math.isfinite(high)
                   else f"{'>' if low_open else '>='} {low:g} and finite")
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return v


def check_time_limit(value) -> float:
    """An episode's time limit (s): positive and finite (dm_control would end every episode at its first step at
    -1 or 0, and never at NaN or inf). Shorter than one control step is allowed: one-step episodes."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (0 < value < math.inf):
        raise ValueError(f"time_limit (s) must be positive and finite, got {value!r}")
    return float(value)


def check_seed(seed, name: str = "seed") -> int | None:
    """None or an integer in [0, 2**32) (numpy integers too); ValueError naming ``name`` otherwise."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < SEED_BOUND:
        raise ValueError(f"{name} must be None or an integer in [0, 2**32), got {seed!r}")
    return int(seed)


def check_base_seed(seed, num_envs: int) -> int | None:
    """A vector env's ``reset(seed=...)`` integer: environment ``i`` takes ``seed + i``, each a :func:`check_seed`."""
    base = check_seed(seed)
    if base is not None:
        check_seed(base + num_envs - 1, f"seed + {num_envs - 1} (the last environment's seed)")
    return base


def _random(value):
    if isinstance(value, np.random.RandomState):
        return value
    return check_seed(value, "random (the task's seed)")


def _count(name: str, value, low: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        allowed = "a non-negative integer" if low == 0 else f"an integer >= {low}"
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return int(value)


def _positive(name: str):
    return lambda v: _interval(name, v, 0.0, low_open=True)


def _non_negative(name: str):
    return lambda v: _interval(name, v, 0.0)


def _pair(name: str, low: float = -math.inf, low_open: bool = False):
    """A ``(low, high)`` range of uniform draws: two finite numbers, the first above ``low`` and not above the
    second (numpy draws from a reversed range without a word)."""
    bound = f", low {'>' if low_open else '>='} {low:g}" if math.isfinite(low) else ""

    def check(value):
        ok = ((isinstance(value, (list, tuple)) or isinstance(value, np.ndarray) and value.ndim == 1)
              and len(value) == 2 and all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                                          and math.isfinite(v) for v in value))
        if ok:
            lo, hi = float(value[0]), float(value[1])
            ok = (lo > low if low_open else lo >= low) and lo <= hi
        if not ok:
            raise ValueError(f"{name} must be a (low, high) pair of finite numbers with low <= high{bound}, "
                             f"got {value!r}")
        return lo, hi
    return check


def _optional(check):
    return lambda v: None if v is None else check(v)


#: task argument -> its check, whichever task takes it. Speeds, scales and radii that divide a reward term or bound
#: the episode are positive (0 divides by zero, a negative one inverts the term); half-widths of uniform draws and
#: clearances are non-negative; the other numbers (reward weights, offsets) only finite.
RULES = {
    "time_limit": check_time_limit,
    "random": _random,
    "dt": _positive("dt (control step, s)"),
    "current_speed": lambda v: _interval("current_speed (m/s)", v, 0.0, MAX_CURRENT),
    "current_speed_std": lambda v: _interval("current_speed_std (m/s)", v, 0.0, MAX_CURRENT),
    "current_sigma": lambda v: _interval("current_sigma (m/s)", v, 0.0, MAX_CURRENT),
    "current_mu": lambda v: _interval("current_mu (1/s)", v, 0.0),
    "n_obstacles": lambda v: _count("n_obstacles", v),
    # the obstacle course
    "target_distance": _positive("target_distance (m)"),
    "target_elevation": lambda v: _interval("target_elevation (rad)", v, 0.0, math.pi / 2),
    "heading_offset": _non_negative("heading_offset (rad)"),
    "radius": _pair("radius (obstacle radii, m)", 0.0, low_open=True),
    "spread": _non_negative("spread (m)"),
    "gap": _non_negative("gap (m)"),
    "start_clearance": _non_negative("start_clearance (m)"),
    "target_radius": _positive("target_radius (m)"),
    "target_clearance": _non_negative("target_clearance (m)"),
    "max_distance": _optional(_positive("max_distance (m)")),
    "v_cruise": _positive("v_cruise (m/s)"),
    "v_max": _positive("v_max (m/s)"),
    "thrust_max": _positive("thrust_max (N)"),
    "fin_max": _positive("fin_max (rad)"),
    "max_attempts": lambda v: _count("max_attempts", v, 1),
    # the ECA A9 tasks
    "fin_limit": _optional(_positive("fin_limit (rad)")),
    "corrections": correction_names,
    "thrust_range": _pair("thrust_range (rad/s)"),
    "initial_speed": _pair("initial_speed (m/s)", 0.0),
    "initial_tilt": _non_negative("initial_tilt (rad)"),
    "region_radius": _positive("region_radius (m)"),
    "roll_range": _non_negative("roll_range (rad)"),
    "pitch_range": _non_negative("pitch_range (rad)"),
    "cruise_speed": _positive("cruise_speed (m/s)"),
    "precision_scale": _positive("precision_scale (rad)"),
    "distance": _pair("distance (to the target, m)", 0.0),
    "depth_change": _non_negative("depth_change (m)"),
    "success_radius": _positive("success_radius (m)"),
    "approach_speed": _positive("approach_speed (m/s)"),
    "proximity_scale": _positive("proximity_scale (m)"),
    "path_speed": _positive("path_speed (m/s)"),
    "lookahead": _non_negative("lookahead (m)"),
    "tracking_scale": _positive("tracking_scale (m)"),
    "max_path_error": _positive("max_path_error (m)"),
    "initial_offset": _non_negative("initial_offset (m)"),
}


def _finite(name: str, value) -> None:
    """Every number in ``value`` (nested lists, tuples and mappings too) finite: NaN or inf is never a constant.
    Iterative, and each shared container is walked once (nested shared lists would expand to billions of values);
    a container inside itself is refused."""
    walked: dict[int, object] = {}  # id -> container, held so that no id is reused during the walk
    on_path: set[int] = set()
    stack = [(name, value, False)]
    while stack:
        where, node, done = stack.pop()
        if done:
            on_path.discard(id(node))
            continue
        if not isinstance(node, (Mapping, list, tuple, np.ndarray)):
            if isinstance(node, numbers.Real) and not isinstance(node, bool) and not math.isfinite(node):
                raise ValueError(f"task_kwargs {where} must be finite, got {node!r}")
            continue
        if id(node) in on_path:
            raise ValueError(f"task_kwargs {where} contains itself")
        if id(node) in walked:
            continue
        walked[id(node)] = node
        on_path.add(id(node))
        stack.append((where, node, True))
        children = ([(f"{where}.{k}", v) for k, v in node.items()] if isinstance(node, Mapping)
                    else [(f"{where}[{i}]", v) for i, v in enumerate(node)])
        stack.extend((w, v, False) for w, v in reversed(children))


def check_task_kwargs(task_kwargs) -> dict:
    """``task_kwargs`` (None or a mapping) checked: every number finite, and each argument of :data:`RULES` in its
    range. Returns it as a dict. (Unknown names are the task's to refuse.)"""
    if task_kwargs is None:
        return {}
    if not isinstance(task_kwargs, Mapping):
        raise ValueError(f"task_kwargs must be a mapping of argument names to values, got {task_kwargs!r}")
    for name, value in task_kwargs.items():
        if not isinstance(name, str):
            raise ValueError(f"task_kwargs names must be strings, got {name!r}")
        if name in RULES:
            RULES[name](value)
        else:
            _finite(name, value)
    return dict(task_kwargs)


def check_environment_kwargs(environment_kwargs) -> dict:
    """``environment_kwargs`` (None or a mapping) of the keys in :data:`ENVIRONMENT_KWARGS` only."""
    if environment_kwargs is None:
        return {}
    if not isinstance(environment_kwargs, Mapping):
        raise ValueError(f"environment_kwargs must be a mapping, got {environment_kwargs!r}")
    other = sorted(set(environment_kwargs) - set(ENVIRONMENT_KWARGS), key=str)
    if other:
        raise ValueError(f"environment_kwargs {', '.join(map(repr, other))}: the task sets its time limit and "
                         f"control step (task_kwargs 'time_limit', the obstacle course's 'dt'); valid keys: "
                         f"{', '.join(ENVIRONMENT_KWARGS)}")
    return dict(environment_kwargs)


def check_options(options, valid: tuple[str, ...] = (), owner: str = "reset") -> dict:
    """``reset(options=...)``: None or a mapping whose keys are in ``valid``; ValueError naming the valid ones."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"{owner}(options=...) must be None or a dict, got {options!r}")
    unknown = sorted(set(options) - set(valid), key=str)
    if unknown:
        raise ValueError(f"{owner}(options=...) has unknown key(s) {', '.join(map(repr, unknown))}; valid: "
                         f"{', '.join(map(repr, valid)) if valid else 'none'}")
    return dict(options)


def vector_seeds(seed, num_envs: int) -> list:
    """One seed per environment of a vector env's ``reset(seed=...)``: None (none), an integer (environment ``i`` gets
    ``seed + i``) or one seed (or None) per environment."""
    if seed is None:
        return [None] * num_envs
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        base = check_base_seed(seed, num_envs)
        return [base + i for i in range(num_envs)]
    if not isinstance(seed, (list, tuple, np.ndarray)):
        raise ValueError(f"reset(seed=...) takes None, an integer or one seed per environment, got {seed!r}")
    if len(seed) != num_envs:
        raise ValueError(f"reset(seed=...) takes one seed per environment: {len(seed)} for {num_envs}")
    return [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]


def reset_mask(options: dict, num_envs: int, started: bool, owner: str) -> np.ndarray:
    """The worlds a vector env's ``reset(options={"reset_mask": mask})`` restarts (all without one), popped from the
    checked ``options``: a bool array of ``num_envs`` with a True entry, after a full reset."""
    from gymnasium.error import ResetNeeded

    mask = options.pop("reset_mask", None)
    if mask is None:
        return np.ones(num_envs, dtype=np.bool_)
    if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (num_envs,) and mask.any()):
        raise ValueError(f"options['reset_mask'] must be a bool array of shape ({num_envs},) with a True entry, got "
                         f"{mask!r}")
    if not started:
        raise ResetNeeded(f"{owner}(options={{'reset_mask': ...}}) before a full reset()")
    return mask
