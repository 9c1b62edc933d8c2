"""Issue #32: why no learned policy of the paper-000 study follows the trajectory as closely as PID. Splits the path
error of PID and of each study release on ``eca_a9/trajectory`` into its along-track part (the reference point
ahead of the vehicle, +, or behind it, -) and its cross-track part, after the first ``--settle`` seconds (the start's
offset closing), and measures what the fins and the rotor do and what each reward term pays per step.

    nice -n 15 .venv/bin/python benchmarks/paper000_trajectory.py [--seeds 400000 ... 400019] [--settle 30]
        [--out benchmarks/paper000_trajectory.json]

The releases are the study's trajectory runs published in ``experiments/policies`` (``paper000.study()``), each on
the task it trained on (its corrections); PID on the paper's task, with two variants of it (:data:`PID_VARIANTS`).
Fin commands are physical (rad, the actuators' ``ctrl``); a fin is saturated within 2 % of its task's limit.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium
import mujoco
import numpy as np

from auv_mujoco import policies
from auv_mujoco.experiments import paper000
from auv_mujoco.train.baselines import ECA9PID
from auv_mujoco.train.envs import gym_id
from auv_mujoco.train.policy import Policy, load_policy, source_task_kwargs

ROOT = Path(__file__).resolve().parents[1]
TASK = "eca_a9/trajectory"
SAT = 0.98  # fraction of the fin limit above which a fin is saturated


#: PID variants beside PID: label -> (task arguments, ECA9PID gains over its defaults). Without its integrals the
#: controller is memoryless, like the learned policies; with ``fin_range`` it has their fin range.
PID_VARIANTS = {"PID": ({}, {}), "PID without integrals": ({}, dict(i_roll=0.0, i_pitch=0.0, i_yaw=0.0)),
                "PID + fin_range": ({"corrections": ["fin_range"]}, {})}


def candidates() -> dict:
    """Label -> (source, task arguments, PID gains or None): the PID variants, then every trajectory run of the
    study (seed 0) released under the full plan, on the task it trained on."""
    plan = dict(paper000.FULL, quick=False)
    out = {label: ("pid", kwargs, gains) for label, (kwargs, gains) in PID_VARIANTS.items()}
    for run in paper000.study():
        # out = the published folder's parent: only a published release is found
        folder = paper000.find_release(run, plan, policies.folder().parent) if run.task == TASK else None
        if folder is not None:
            out[run.label] = (str(folder), source_task_kwargs(str(folder)), None)
    return out


def episode(env, policy, seed: int, settle: float) -> dict:
    """One episode's per-step record: the path error (m) before ``settle`` s; after it, the along- and cross-track
    errors (m; and the cross-track error's vertical part, + when the reference is above), surge (m/s), the fin
    commands and their change per step (rad), the rotor command and the reward terms; and the path's kind."""
    flat, _ = env.reset(seed=seed)
    policy.reset()
    base = env.unwrapped
    task, physics = base.env.task, base.physics
    rec = dict(transient=[], along=[], cross=[], cross_up=[], surge=[], fins=[], rotor=[], fin_change=[], terms={})
    last, done = None, False
    while not done:
        flat, _, terminated, truncated, info = env.step(policy(flat))
        done = terminated or truncated
        act = np.asarray(physics.data.ctrl, dtype=float).copy()
        _, point, tangent = task.reference(physics)
        d = np.asarray(point) - physics.position()
        if physics.time() < settle:
            rec["transient"].append(float(np.linalg.norm(d)))
        else:
            along = float(d @ tangent)
            cross = d - along * np.asarray(tangent)
            rec["along"].append(along)
            rec["cross"].append(float(np.linalg.norm(cross)))
            rec["cross_up"].append(float(cross[2]))
            rec["surge"].append(float(physics.body_velocity()[0]))
            rec["fins"].append(act[:4])
            rec["rotor"].append(float(act[4]))
            rec["fin_change"].append(float(np.abs(act[:4] - last[:4]).mean()))
            for k, v in info.items():
                if k.startswith("reward/"):
                    rec["terms"].setdefault(k[7:], []).append(v)
        last = act
    rec["failed"], rec["kind"] = bool(terminated and not info.get("success", False)), task.path.kind
    return rec


def measure(label: str, source: str, kwargs: dict, gains: dict | None, seeds, settle: float) -> dict:
    """Means over the pooled settled steps of ``seeds``, for one policy (``gains``: a PID variant's)."""
    env = gymnasium.make(gym_id(TASK), task_kwargs=kwargs or None)
    policy = load_policy(source, env) if gains is None else \
        Policy.of(ECA9PID(env.unwrapped.control_dt, **gains), env)
    limit = float(env.unwrapped.env.action_spec().maximum[0])  # fin0: the task's fin limit
    eps = [episode(env, policy, s, settle) for s in seeds]
    env.close()
    cat = {k: np.concatenate([np.asarray(e[k], dtype=float).reshape(len(e[k]), -1) for e in eps if e[k]])
           for k in ("transient", "along", "cross", "cross_up", "surge", "fins", "rotor", "fin_change")}
    along, cross = cat["along"][:, 0], cat["cross"][:, 0]
    by_kind = {k: dict(episodes=len(group), path_error_mean=float(np.mean(np.hypot(
        np.concatenate([e["along"] for e in group]), np.concatenate([e["cross"] for e in group])))))
        for k in dict.fromkeys(sorted(e["kind"] for e in eps)) for group in [[e for e in eps if e["kind"] == k]]}
    terms = {k: float(np.mean(np.concatenate([e["terms"][k] for e in eps if k in e["terms"]])))
             for k in eps[0]["terms"]}
    return dict(label=label, source=source if source == "pid" else Path(source).name, task_kwargs=kwargs,
                pid_gains=gains, fin_limit_rad=limit, episodes=len(eps), failed=sum(e["failed"] for e in eps),
                settled_steps=int(len(along)),
                path_error_mean=float(np.mean(np.hypot(along, cross))),
                along_mean=float(np.mean(along)), along_mean_abs=float(np.mean(np.abs(along))),
                along_std=float(np.std(along)), cross_mean=float(np.mean(cross)),
                cross_up_mean=float(np.mean(cat["cross_up"][:, 0])),
                path_error_mean_by_kind=by_kind,
                transient_path_error_mean=float(np.mean(cat["transient"])),
                along_share_of_squared=float(np.sum(along ** 2) / np.sum(along ** 2 + cross ** 2)),
                surge_mean=float(np.mean(cat["surge"])), surge_std=float(np.std(cat["surge"])),
                fin_abs_mean_rad=float(np.mean(np.abs(cat["fins"]))),
                fin_saturated_fraction=float(np.mean(np.abs(cat["fins"]) > SAT * limit)),
                fin_change_mean_rad=float(np.mean(cat["fin_change"])),
                rotor_mean=float(np.mean(cat["rotor"])), rotor_std=float(np.std(cat["rotor"])),
                reward_terms_per_step=terms, reward_per_step=float(sum(terms.values())))


def summary_line(r: dict, settle: float) -> str:
    """One row, printed."""
    kinds = ", ".join(f"{k} {v['path_error_mean']:.3f} ({v['episodes']})"
                      for k, v in r["path_error_mean_by_kind"].items())
    return (f"{r['label']:24s} path {r['path_error_mean']:.3f} m: along {r['along_mean']:+.3f} (|.| "
            f"{r['along_mean_abs']:.3f}, std {r['along_std']:.3f}), cross {r['cross_mean']:.3f} (up "
            f"{r['cross_up_mean']:+.3f}); before {settle:g} s {r['transient_path_error_mean']:.3f}; surge "
            f"{r['surge_mean']:.3f} +- {r['surge_std']:.3f} m/s; fins |.| {r['fin_abs_mean_rad']:.3f} rad, change "
            f"{r['fin_change_mean_rad']:.4f} rad/step, saturated {r['fin_saturated_fraction']:.2f}; rotor "
            f"{r['rotor_mean']:.1f} +- {r['rotor_std']:.1f}; by path: {kinds}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=list(range(400_000, 400_020)))
    ap.add_argument("--settle", type=float, default=30.0, help="seconds left out at the start of each episode")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "paper000_trajectory.json"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = []
    for label, (source, kwargs, gains) in candidates().items():
        rows.append(measure(label, source, kwargs, gains, args.seeds, args.settle))
        print(summary_line(rows[-1], args.settle), flush=True)
    result = dict(machine=f"{platform.machine()}, {platform.processor() or 'cpu'}", platform=platform.platform(),
                  python=platform.python_version(), mujoco=mujoco.__version__, task=TASK, seeds=args.seeds,
                  settle_s=args.settle, saturated_above_fraction_of_limit=SAT, rows=rows,
                  wall_s=round(time.perf_counter() - t0, 1))
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out} ({result['wall_s']} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
