"""``auv-mujoco train --backend warp`` and ``evaluate --backend warp``: their flags checked and handed to rsl_rl's PPO
on MuJoCo Warp (:mod:`auv_mujoco.train.warp_ppo`)."""

from __future__ import annotations

import json
from pathlib import Path

from auv_mujoco import outputs


def train_command(args) -> int:
    """``train --backend warp`` from the parsed command line."""
    from auv_mujoco.train import schema, warp_ppo
    from auv_mujoco.train.config import parse_override

    refused = [flag for flag, value in (("--algo", args.algo not in (None, "ppo") and args.algo),
                                        ("--config", args.config)) if value]
    if refused:
        raise ValueError(f"--backend warp trains rsl_rl's PPO with its own configuration; drop {', '.join(refused)}")
    if args.min_timesteps is not None:
        raise ValueError("--min-timesteps is a rule of the CPU runner: --backend warp stops at --max-minutes")
    options = dict(parse_override(item) for item in args.set or ())
    unknown = sorted(set(options) - set(warp_ppo.SET_KEYS))
    if unknown:
        raise ValueError(f"--set {unknown[0]}: --backend warp takes {', '.join(warp_ppo.SET_KEYS)}")
    task_kwargs = {k: v for k, v in options.items() if k in warp_ppo.TASK_KEYS}
    if args.resume and args.out:
        raise ValueError("give --resume DIR or --out DIR, not both")
    if args.task is None:
        raise ValueError("--backend warp needs a task (e.g. seafloor_following/fast)")
    seed = 0 if args.seed is None else args.seed
    out = args.resume or args.out or f"runs/{args.task.replace('/', '-')}-warp-ppo-s{seed}"
    hidden = [int(h) for h in args.arch.split("-")] if args.arch else None
    schema.check_run(timesteps=args.timesteps, n_envs=args.n_envs, max_minutes=args.max_minutes, seed=args.seed,
                     backend="warp")
    result = warp_ppo.train(args.task, out, num_envs=4096 if args.n_envs is None else args.n_envs,
                            timesteps=50_000_000 if args.timesteps is None else args.timesteps,
                            seed=seed, device=args.device, max_minutes=args.max_minutes, resume=bool(args.resume),
                            hidden=hidden, task_kwargs=task_kwargs or None, trust_files=args.trust,
                            **{k: int(v) for k, v in options.items() if k not in warp_ppo.TASK_KEYS})
    print(json.dumps(result, indent=1))
    print(f"run directory: {out}")
    return 0


def evaluate_command(args) -> int:
    """``evaluate --backend warp`` from the parsed command line."""
    from auv_mujoco.train import warp_ppo

    if args.run_dir is None or args.policy or args.task_kwarg or args.plots:
        raise ValueError("--backend warp evaluates a warp run directory (train --backend warp); --policy, "
                         "--task-kwarg and --plots are for the CPU backend")
    outputs.check_file(args.json, "--json")
    result = warp_ppo.evaluate_run(args.run_dir, args.episodes, args.seed_start, args.device, args.trust)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0
