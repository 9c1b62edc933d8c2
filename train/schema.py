"""Type and range of every configuration key, checked before anything starts or any file is written.

Each rule names what is allowed, so an error reads ``gamma = 5: a number in [0, 1]``. The ranges are those under
which stable-baselines3 and our runner are defined (SB3 asserts some of them deep inside ``learn``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auv_mujoco.train.learners import LIBS

ACTIVATIONS = ("relu", "tanh", "elu")
NOISE_TYPES = ("normal", "ou", "decaying_ou")
NORMALIZE_KEYS = ("norm_obs", "norm_reward")
#: ``vec_env``: the training environments batched in one process (physics on a thread pool), SB3's
#: ``SubprocVecEnv`` (one process per environment; one environment: ``DummyVecEnv``) or ``DummyVecEnv``.
VEC_ENVS = ("batched", "subproc", "dummy")
#: Training environments one run may build, by ``vec_env``, from a measurement (seafloor_following/fast, x86-64,
#: Python 3.11, MuJoCo 3): a batched or dummy environment adds about 8 MB to the process (64 of them: 0.5 GB), a
#: subproc worker holds about 260 MB of its own (530 MB resident). The bounds keep a run's environments near 8 GB
#: and 17 GB, beyond what a CPU machine steps usefully; more is a typo (100000 batched would need 780 GB).
MB_PER_ENV = {"batched": 8, "dummy": 8, "subproc": 260}
MAX_N_ENVS = {"batched": 1024, "dummy": 1024, "subproc": 64}
#: Worlds of one MuJoCo Warp run (``train --backend warp``): the top of the range its benchmarks cover (1 to 65,536
#: worlds on one GPU); more is unmeasured, and a typo like 10**7 would exhaust a GPU's memory after the set-up.
MAX_WARP_ENVS = 65_536


@dataclass(frozen=True)
class Number:
    """A finite number in a range; ``integer`` excludes fractions (and booleans always)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    none_ok: bool = False
    also: tuple = ()  # other accepted values (e.g. -1 for "as many as steps")

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a number"
        if self.lo is not None and self.hi is not None:
            text = f"{kind} in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        elif self.lo is not None:
            text = f"{kind} {'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.hi is not None:
            text = f"{kind} {'<' if self.hi_open else '<='} {self.hi:g}"
        else:
            text = kind
        extras = [repr(a) for a in self.also] + (["null"] if self.none_ok else [])
        return text + (f" (or {', '.join(extras)})" if extras else "")

    def accepts(self, v) -> bool:
        if v is None:
            return self.none_ok
        if v in self.also and not isinstance(v, bool):
            return True
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return False
        if self.integer and not float(v).is_integer():
            return False
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            return False
        return not (self.hi is not None and (v > self.hi or (self.hi_open and v == self.hi)))


@dataclass(frozen=True)
class Choice:
    values: tuple

    def describe(self) -> str:
        return "one of " + ", ".join(map(str, self.values))

    def accepts(self, v) -> bool:
        return isinstance(v, (str, bool)) and v in self.values


@dataclass(frozen=True)
class Either:
    """A number rule or one of some strings (SAC's ``ent_coef: auto`` / ``auto_0.1``)."""

    number: Number
    strings: tuple = ()
    prefix: str | None = None

    def describe(self) -> str:
        extra = list(self.strings) + ([f"{self.prefix}<number>"] if self.prefix else [])
        return f"{self.number.describe()} or {' or '.join(extra)}"

    def accepts(self, v) -> bool:
        if isinstance(v, str):
            if v in self.strings:
                return True
            if self.prefix and v.startswith(self.prefix):
                return Number(lo=0, lo_open=True).accepts(_float(v[len(self.prefix):]))
            return False
        return self.number.accepts(v)


def _float(text):
    try:
        return float(text)
    except ValueError:
        return None


BOOL = Choice((True, False))
POSITIVE = Number(lo=0, lo_open=True)
NON_NEGATIVE = Number(lo=0)
COUNT = Number(lo=1, integer=True)
UNIT = Number(lo=0, hi=1)

RULES = {
    # stable-baselines3
    "learning_rate": POSITIVE, "critic_learning_rate": Number(lo=0, lo_open=True, none_ok=True),
    "buffer_size": COUNT, "learning_starts": Number(lo=0, integer=True), "batch_size": COUNT,
    "tau": Number(lo=0, hi=1, lo_open=True), "gamma": UNIT, "train_freq": COUNT,
    "gradient_steps": Number(lo=1, integer=True, also=(-1,)),
    "ent_coef": Either(NON_NEGATIVE, ("auto",), "auto_"), "target_update_interval": COUNT,
    "target_entropy": Either(Number(), ("auto",)), "use_sde": BOOL,
    "n_steps": Number(lo=2, integer=True), "n_epochs": COUNT, "gae_lambda": UNIT, "clip_range": POSITIVE,
    "vf_coef": NON_NEGATIVE, "max_grad_norm": POSITIVE, "target_kl": Number(lo=0, lo_open=True, none_ok=True),
    "policy_delay": COUNT, "target_policy_noise": NON_NEGATIVE, "target_noise_clip": NON_NEGATIVE,
    # our runner
    "n_timesteps": COUNT, "activation": Choice(ACTIVATIONS), "eval_freq": COUNT, "eval_episodes": COUNT,
    "eval_seed_start": Number(lo=0, integer=True, none_ok=True), "checkpoint_freq": COUNT,
    "checkpoint_seconds": POSITIVE, "weight_decay": NON_NEGATIVE,
    "stop_on_success": BOOL, "vec_env": Choice(VEC_ENVS), "lib": Choice(LIBS),
}
NOISE_RULES = {"type": Choice(NOISE_TYPES), "sigma": NON_NEGATIVE, "theta": NON_NEGATIVE,
               "decay": Number(lo=0, hi=1, hi_open=True), "sigma_min": NON_NEGATIVE}


def check(key: str, value, rule) -> None:
    if not rule.accepts(value):
        raise ValueError(f"configuration key '{key}' = {value!r}: must be {rule.describe()}")


def check_noise(noise) -> None:
    if not isinstance(noise, dict):
        raise ValueError(f"configuration key 'noise' = {noise!r}: must be a mapping of {', '.join(NOISE_RULES)}")
    bad = sorted(set(noise) - set(NOISE_RULES))
    if bad:
        raise ValueError(f"unknown noise key(s) {bad}; valid: {', '.join(sorted(NOISE_RULES))}")
    if "type" not in noise or noise["type"] not in NOISE_TYPES:
        raise ValueError(f"unknown noise type {noise.get('type')!r}; valid: {', '.join(NOISE_TYPES)}")
    for key, value in noise.items():
        check(f"noise.{key}", value, NOISE_RULES[key])
    if noise.get("sigma_min", 0.0) > noise.get("sigma", 0.1):
        raise ValueError(f"noise.sigma_min = {noise['sigma_min']!r} exceeds noise.sigma = {noise.get('sigma', 0.1)!r}")


def normalize_options(value) -> dict:
    """``normalize: true`` (observations and rewards) or ``{norm_obs: .., norm_reward: ..}`` -> VecNormalize's."""
    if isinstance(value, bool):
        return dict(norm_obs=value, norm_reward=value)
    if not isinstance(value, dict) or set(value) - set(NORMALIZE_KEYS) or \
            not all(isinstance(v, bool) for v in value.values()):
        raise ValueError(f"bad normalize setting {value!r}: true, false or a mapping of {', '.join(NORMALIZE_KEYS)} "
                         f"to true/false")
    return dict(norm_obs=value.get("norm_obs", True), norm_reward=value.get("norm_reward", True))


def parse_arch(arch) -> list[int]:
    """``"100-50-25"`` or ``[100, 50, 25]`` -> ``[100, 50, 25]``."""
    try:
        layers = [int(x) for x in arch.split("-")] if isinstance(arch, str) else [int(x) for x in arch]
    except (ValueError, TypeError):
        raise ValueError(f"bad architecture {arch!r}: expected hidden sizes like 100-50-25") from None
    if not layers or any(n <= 0 for n in layers) or (not isinstance(arch, str) and layers != list(arch)):
        raise ValueError(f"bad architecture {arch!r}: hidden sizes must be positive integers")
    return layers


def check_n_envs(n_envs, vec_env: str = "batched", flag: str = "--n-envs") -> None:
    """A number of training environments: a positive integer, at most :data:`MAX_N_ENVS` of ``vec_env``'s (checked
    before anything is built: too many run out of memory after minutes)."""
    if not COUNT.accepts(n_envs):
        raise ValueError(f"{flag} {n_envs!r}: must be {COUNT.describe()}")
    kind = vec_env if vec_env in MAX_N_ENVS else "batched"
    if n_envs > MAX_N_ENVS[kind]:
        raise ValueError(f"{flag} {n_envs}: at most {MAX_N_ENVS[kind]} environments with vec_env {kind} (each holds "
                         f"about {MB_PER_ENV[kind]} MB: {n_envs} would need about "
                         f"{n_envs * MB_PER_ENV[kind] / 1024:.0f} GB)")


def check_run(*, timesteps=None, n_envs=None, max_minutes=None, seed=None, backend: str = "cpu",
              min_timesteps=None) -> None:
    """Command-line budget and layout values (``None``: not given); ``backend`` "warp": its number of worlds.
    ``min_timesteps``: the steps before which ``max_minutes`` does not stop a run (whichever comes later)."""
    if n_envs is not None and backend == "warp":
        if not COUNT.accepts(n_envs) or n_envs > MAX_WARP_ENVS:
            raise ValueError(f"--n-envs {n_envs!r}: --backend warp takes 1 to {MAX_WARP_ENVS} worlds")
    elif n_envs is not None:
        check_n_envs(n_envs)
    for key, value, rule in (("--timesteps", timesteps, COUNT), ("--max-minutes", max_minutes, POSITIVE),
                             ("--seed", seed, Number(lo=0, integer=True)), ("--min-timesteps", min_timesteps, COUNT)):
        if value is not None and not rule.accepts(value):
            raise ValueError(f"{key} {value!r}: must be {rule.describe()}")
    check_min_timesteps(min_timesteps, max_minutes, timesteps)


def check_min_timesteps(min_timesteps, max_minutes, timesteps,
                        names=("--min-timesteps", "--max-minutes", "--timesteps")) -> None:
    """The "whichever comes later" rule's relations (``names``: how the caller spells the three): a minimum needs a
    wall-clock cap to hold off, and may not exceed the budget."""
    if min_timesteps is None:
        return
    if max_minutes is None:
        raise ValueError(f"{names[0]} sets when {names[1]} may stop a run: give {names[1]} too")
    if timesteps is not None and min_timesteps > timesteps:
        raise ValueError(f"{names[0]} {min_timesteps} exceeds {names[2]} {timesteps}: the budget ends the run first")
