"""Issue #18: why paper 000's DDPG falls short of PID. Measures, on the package's own tasks, policies and training
API: the released policies' action saturation (and PID's, for contrast), the collapse of a fresh DDPG posture actor
in its first steps, the posture reward as a function of yaw error, the position returns of hits and misses, and the
posture error and reward of three simple baselines.

    nice -n 15 .venv/bin/python benchmarks/paper000_diagnosis.py [--seeds 400000 400001 400002 400003 400004]
        [--train-seeds 0 1] [--train-steps 1000 2000] [--max-minutes 2] [--workdir DIR] [--skip-train]
        [--out benchmarks/paper000_diagnosis.json]

Held-out seeds 400000.. are those of the released policies' READMEs (``--seed-start 400000``). Actions are
reported in the normalised [-1, 1] box the networks output (``to_normalised`` of the physical action); an output is
saturated where ``|a| > 0.98``. The fresh runs use ``auv_mujoco.train.runner.train`` with configuration
``paper000-ddpg`` (learning_starts 1000: 1000 steps is the actor before any update, 2000 steps after 1000 updates),
into ``--workdir`` (default: a temporary folder, removed afterwards); ``--skip-train`` leaves them out.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import tempfile
import time
from pathlib import Path

import gymnasium
import mujoco
import numpy as np

from auv_mujoco.train import evaluate
from auv_mujoco.train.envs import gym_id
from auv_mujoco.train.policy import Policy, load_policy

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("posture", "position", "trajectory")
SAT = 0.98  # |normalised action| above this: saturated
STATE_INDEPENDENT_STD = 0.01  # per-episode std of every output below this: the action ignores the state
YAW_ERRORS = {"pi": math.pi, "pi/2": math.pi / 2, "1.0": 1.0, "0.5": 0.5, "0.3": 0.3, "0.2": 0.2, "0.1": 0.1,
              "0": 0.0}


def released(task: str) -> Path:
    """The released paper 000 DDPG policy folder of ``task``."""
    return ROOT / "experiments" / "policies" / f"paper000-ddpg-{task}-s0"


def _env(task: str):
    return gymnasium.make(gym_id(f"eca_a9/{task}"))


def _controls(env) -> list[str]:
    return env.unwrapped.env.action_spec().name.split("\t")


class NormalisedZero:
    """The network's zero output: normalised action 0 (fins centred, rotor mid-range), as a physical controller."""

    def __init__(self, env):
        self.base = env.unwrapped

    def reset(self):
        pass

    def __call__(self, obs):
        return self.base.to_physical(np.zeros(self.base.action_space.shape))


def action_stats(env, policy, seeds) -> dict:
    """Saturation and state dependence of ``policy``'s normalised actions over one episode per seed: per output the
    fraction of steps with ``|a| > SAT`` (all steps pooled), the mean action, and the std over an episode (mean and
    max over the episodes); plus the return."""
    base, names = env.unwrapped, _controls(env)
    acts, stds, rets = [], [], []
    for s in seeds:
        h = evaluate.run_episode(env, policy, s)
        a = base.to_normalised(np.array(h["action"]))
        acts.append(a)
        stds.append(a.std(0))
        rets.append(float(np.sum(h["reward"])))
    a, stds = np.concatenate(acts), np.array(stds)
    sat = np.abs(a) > SAT
    fins = [i for i, n in enumerate(names) if n.startswith("fin")]
    return dict(steps=int(len(a)), episodes=len(seeds),
                saturated_fraction={n: float(sat[:, i].mean()) for i, n in enumerate(names)},
                fins_saturated_fraction=float(sat[:, fins].mean()),
                mean_action={n: float(a[:, i].mean()) for i, n in enumerate(names)},
                episode_std_mean={n: float(stds[:, i].mean()) for i, n in enumerate(names)},
                episode_std_max=float(stds.max()),
                state_independent=bool(stds.max() < STATE_INDEPENDENT_STD),
                return_mean=float(np.mean(rets)))


def saturation(seeds) -> dict:
    """Section a: :func:`action_stats` of each released paper 000 DDPG policy and of PID on its task."""
    out = {}
    for task in TASKS:
        env = _env(task)
        out[task] = dict(ddpg=action_stats(env, load_policy(str(released(task)), env), seeds),
                         pid=action_stats(env, load_policy("pid", env), seeds))
        env.close()
    return out


def _n_updates(run_dir: Path) -> int:
    """Gradient updates of a run's policy model (SB3's ``_n_updates``; the model folder's manifest was written by
    this machine, so :func:`load_run_model` loads it)."""
    from auv_mujoco.train.policy import load_run_model

    return int(load_run_model(run_dir)[0]._n_updates)


def collapse(train_seeds, train_steps, seed: int, max_minutes: float, workdir: Path) -> list[dict]:
    """Section b: fresh ``paper000-ddpg`` posture runs (``runner.train``) of ``train_steps`` steps per seed, then
    :func:`action_stats` of the trained actor over the held-out episode ``seed`` and its mean attitude error."""
    from auv_mujoco.train import runner
    from auv_mujoco.train.rundir import RunDir

    rows = []
    for s in train_seeds:
        for n in train_steps:
            out = workdir / f"posture-ddpg-s{s}-{n}"
            t0 = time.perf_counter()
            runner.train("eca_a9/posture", algo="ddpg", config="paper000-ddpg", seed=s, timesteps=n, out=str(out),
                         max_minutes=max_minutes, progress="none",
                         argv=["auv-mujoco", "train", "eca_a9/posture", "--algo", "ddpg", "--config",
                               "paper000-ddpg", "--seed", str(s), "--timesteps", str(n)])
            wall = time.perf_counter() - t0
            env = _env("posture")
            pol = load_policy(str(out), env)
            row = dict(train_seed=s, timesteps=n, steps_done=RunDir(out).steps_done(), n_updates=_n_updates(out),
                       train_wall_s=round(wall, 1), eval_seed=seed, **action_stats(env, pol, [seed]))
            h = evaluate.run_episode(env, pol, seed)
            row["attitude_error_mean_deg"] = float(np.degrees(np.mean(h["signals"]["attitude_error"])))
            env.close()
            rows.append(row)
            print(f"collapse seed {s} {n} steps: {row['steps_done']} done, {row['n_updates']} updates, "
                  f"fins saturated {row['fins_saturated_fraction']:.2f}, std max {row['episode_std_max']:.3f} "
                  f"({wall:.0f} s)", flush=True)
    return rows


def reward_vs_yaw_error(seed: int) -> dict:
    """Section c: the posture task's own per-step reward (``task.get_reward``) with the vehicle placed
    (``scenes.place_vehicle``) at the episode's target roll and pitch, yaw ``target - e``, at cruise speed with the
    rotor at its steady value, no rotation and no action change (``last_action`` None: the control term is 0)."""
    from auv_mujoco.tasks import scenes
    from auv_mujoco.tasks.eca_a9.task import START, STEADY_ROTOR

    env = _env("posture")
    env.reset(seed=seed)
    task, physics = env.unwrapped.env.task, env.unwrapped.physics
    roll, pitch, yaw = task.target
    rows = []
    for label, e in YAW_ERRORS.items():
        u = task.cruise_speed
        scenes.place_vehicle(physics, START, roll, pitch, yaw - e, u, act={"thruster": STEADY_ROTOR * u})
        task.last_action = task.previous_action = None
        r = task.get_reward(physics)
        rows.append(dict(yaw_error=label, yaw_error_rad=e, measured_error_rad=[float(x) for x in task.error(physics)],
                         reward=r, terms={k: float(v) for k, v in task.terms.items()}))
    env.close()
    by = {r["yaw_error"]: r["reward"] for r in rows}
    return dict(seed=seed, target_rad=[float(x) for x in task.target], cruise_speed=task.cruise_speed, rows=rows,
                slope_per_rad_pi_to_pi2=(by["pi/2"] - by["pi"]) / (math.pi / 2),
                slope_per_rad_pi2_to_0p5=(by["0.5"] - by["pi/2"]) / (math.pi / 2 - 0.5),
                reward_bounds=list(task.reward_bounds()))


def position_returns() -> dict:
    """Section d: from the released position policy's stored held-out evaluations (no re-run), the returns of the
    episodes that reached the target and of those that did not, for DDPG and PID."""
    folder = released("position")
    out = {}
    for name in ("ddpg", "pid"):
        files = sorted(folder.glob(f"eval_{name}_*.json"))
        if len(files) != 1:
            raise FileNotFoundError(f"expected one eval_{name}_*.json in {folder}, found {files}")
        d = json.loads(files[0].read_text())
        eps = d["per_episode"]
        hits = [e for e in eps if e["success"]]
        miss = [e for e in eps if not e["success"]]

        def summary(group):
            return dict(count=len(group), return_mean=float(np.mean([e["return"] for e in group])) if group else None,
                        length_mean=float(np.mean([e["length"] for e in group])) if group else None,
                        seeds=[e["seed"] for e in group])

        out[name] = dict(file=str(files[0].relative_to(ROOT)), episodes=len(eps), seed_start=d["seed_start"],
                         reached=summary(hits), missed=summary(miss),
                         return_mean=float(np.mean([e["return"] for e in eps])))
    return out


def baselines(seeds) -> dict:
    """Section e: mean attitude error (deg), return and the fraction of the per-step reward bound earned (mean
    per-step reward / the task's upper bound) on held-out posture episodes, for the network's zero output, PID and
    the released DDPG."""
    env = _env("posture")
    top = env.unwrapped.env.task.reward_bounds()[1]
    cands = {"zero_output": Policy.of(NormalisedZero(env), env), "pid": load_policy("pid", env),
             "ddpg_released": load_policy(str(released("posture")), env)}
    out = {}
    for name, pol in cands.items():
        errs, rets, per_step = [], [], []
        for s in seeds:
            h = evaluate.run_episode(env, pol, s)
            errs.append(float(np.degrees(np.mean(h["signals"]["attitude_error"]))))
            rets.append(float(np.sum(h["reward"])))
            per_step.append(float(np.mean(h["reward"])))
        out[name] = dict(attitude_error_mean_deg=float(np.mean(errs)), attitude_error_per_episode_deg=errs,
                         return_mean=float(np.mean(rets)), reward_per_step_mean=float(np.mean(per_step)),
                         reward_fraction=float(np.mean(per_step)) / top)
    env.close()
    return dict(episodes=len(seeds), reward_upper_bound=top, **out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=list(range(400_000, 400_005)))
    ap.add_argument("--train-seeds", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--train-steps", nargs="+", type=int, default=[1000, 2000])
    ap.add_argument("--max-minutes", type=float, default=2.0, help="wall limit of each fresh training run")
    ap.add_argument("--workdir", default=None, help="where the fresh runs go (default: a temporary folder)")
    ap.add_argument("--skip-train", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "paper000_diagnosis.json"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    result = dict(machine=f"{platform.machine()}, {platform.processor() or 'cpu'}", platform=platform.platform(),
                  python=platform.python_version(), mujoco=mujoco.__version__, seeds=args.seeds,
                  saturated_if_abs_above=SAT, state_independent_if_std_below=STATE_INDEPENDENT_STD)
    result["saturation"] = saturation(args.seeds)
    print("saturation done", flush=True)
    if not args.skip_train:
        if args.workdir:
            Path(args.workdir).mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=args.workdir) as tmp:
            result["collapse"] = collapse(args.train_seeds, args.train_steps, args.seeds[0], args.max_minutes,
                                          Path(tmp))
    result["reward_vs_yaw_error"] = reward_vs_yaw_error(args.seeds[0])
    result["position_returns"] = position_returns()
    result["baselines"] = baselines(args.seeds)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out} ({result['wall_s']} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
