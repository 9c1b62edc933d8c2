"""MuJoCo Warp (CPU device) with the Warp plant against the CPU path, for every task: the same episode start, the
same seeded actions and the same current draws, 10 s; prints (and writes) the table of the design note.

    python benchmarks/warp_equivalence.py [--seconds 10] [--json benchmarks/warp_equivalence.json] [--markdown]

Per task: max |position| (m) and |quaternion| differences of the hulls, max |velocity| difference, and for the
sonar the largest range difference where both engines hit and the number of beams one engine hits and the other
misses. Then the envs (:func:`env_equivalence`): the Warp env's observations, rewards and ends against the CPU
env's. MuJoCo Warp is float32: the plain models' own floor is 1.2e-5 m (NPS AUV) to 6.0e-5 m (ECA A9) over 10 s.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_mujoco import tasks  # noqa: E402
from auv_mujoco.tasks.warp_scene import data_of, free, load_with_plain_model  # noqa: E402


def equivalence(domain: str, task: str, seconds: float = 10.0, seed: int = 0) -> dict:
    """One task's row; see the module docstring."""
    import warp as wp

    from auv_mujoco.hydro.mjwarp.handle import WarpHydrodynamics

    env, plain = load_with_plain_model(domain, task, {"random": seed})
    physics = env.physics
    w = WarpHydrodynamics(plain, 1, data_of(env, plain), noise="host")
    handle = physics.hydro
    current = handle.current
    w.set_current(mean=current.mean, sigma=current.sigma, mu=current.mu, gm=current.gm)
    pending = list(getattr(handle, "_pending", np.empty((0, 3))))  # plugin draws already made for the next steps
    draws = copy.deepcopy(current.rng)
    n = env._n_sub_steps
    with wp.ScopedCapture(device=w.device) as capture:
        w.control_step(n)
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    ranges = np.flatnonzero(plain.sensor_type == mujoco.mjtSensor.mjSENS_RANGEFINDER)
    adr = plain.sensor_adr[ranges]
    dofs = [slice(int(plain.jnt_qposadr[j]), int(plain.jnt_qposadr[j]) + 7) for j in range(plain.njnt)
            if plain.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    worst = dict(pos=0.0, quat=0.0, vel=0.0, sonar_range=0.0, sonar_hit_mismatch=0)
    steps = 0
    for _ in range(int(round(seconds / env.control_timestep()))):
        step = env.step(rng.uniform(spec.minimum, spec.maximum))
        xi = np.array(pending[:n] + [draws.standard_normal(3) for _ in range(max(0, n - len(pending)))]) \
            if current.stochastic else np.zeros((n, 3))
        pending = pending[n:]
        w.d.ctrl.assign(physics.data.ctrl[None])
        w.supply_noise(xi[None, None])
        wp.capture_launch(capture.graph)
        steps += 1
        qpos, qvel = w.d.qpos.numpy()[0], w.d.qvel.numpy()[0]
        for s in dofs:
            worst["pos"] = max(worst["pos"], float(np.abs(qpos[s][:3] - physics.data.qpos[s][:3]).max()))
            worst["quat"] = max(worst["quat"], float(np.abs(qpos[s][3:] - physics.data.qpos[s][3:]).max()))
        worst["vel"] = max(worst["vel"], float(np.abs(qvel - physics.data.qvel).max()))
        if len(adr):
            ours, ref = w.d.sensordata.numpy()[0, adr], physics.data.sensordata[adr]
            hit = (ours >= 0) & (ref >= 0)
            worst["sonar_hit_mismatch"] = max(worst["sonar_hit_mismatch"], int(((ours >= 0) != (ref >= 0)).sum()))
            if hit.any():
                worst["sonar_range"] = max(worst["sonar_range"], float(np.abs(ours[hit] - ref[hit]).max()))
        if step.last():
            break
    diverged = bool(w.diverged.numpy().any())
    row = dict(task=f"{domain}/{task}", vehicle=VEHICLE[type(w.plants[0]).__name__],
               integrator=int(plain.opt.integrator),
               timestep=float(plain.opt.timestep), seconds=round(steps * env.control_timestep(), 6),
               stochastic_current=bool(current.stochastic), beams=len(adr), diverged=diverged, **worst)
    free(env)
    return row


#: the env-level comparison: tasks whose episodes the CPU task draws (the obstacle courses with the Gauss-Markov part
#: off: the Warp worlds draw it on the device), and seeds whose first episodes cover what the task varies
ENV_KWARGS = {("obstacle_course", t): {"current_sigma": 0.0} for t in ("paper", "dense", "current")}
ENV_WORLDS = {("eca_a9", "trajectory"): (5, 1)}  # seeds 1-5: a circle, a line, two helices, a figure eight
GENTLE = {("seafloor_following", "terrain"): 0.2}  # the CPU's heightfield pushes back a hull that Warp's lets pass


def env_equivalence(domain: str, task: str, seconds: float = 10.0, task_kwargs: dict | None = None) -> dict:
    """The Warp env against ``AUVEnv`` s seeded ``seed + i``: from the same episode starts (the seafloor's fixed
    variants start from the CPU's, copied in), the same seeded actions: the largest observation difference relative
    to 1 + |value|, the largest reward difference, and whether every termination and truncation agreed."""
    import torch

    from auv_mujoco.tasks.gym_env import AUVEnv
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    kw = {**ENV_KWARGS.get((domain, task), {}), **(task_kwargs or {})}
    n, seed = ENV_WORLDS.get((domain, task), (3, 5))
    cpu = [AUVEnv(domain, task, task_kwargs=kw) for _ in range(n)]
    warp = WarpVectorEnv(n, domain, task, device="cpu", task_kwargs=kw)
    obs, _ = warp.reset(seed=seed)
    ref = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(cpu)])
    if not hasattr(warp.task, "refill"):  # device-drawn starts: take the CPU's
        d = [e.physics.data for e in cpu]
        warp.set_state([x.qpos for x in d], [x.qvel for x in d], [x.act for x in d])
        obs = warp._obs
    row = dict(task=f"{domain}/{task}", worlds=n, seed=seed,
               reset_obs=float((np.abs(obs.numpy() - ref) / (1 + np.abs(ref))).max()), obs=0.0, reward=0.0,
               ends_agree=True, kinds=sorted({e.env.task.path.kind for e in cpu}) if task == "trajectory" else None)
    rng = np.random.default_rng(0)
    steps = 0
    for _ in range(int(round(seconds / warp.control_dt))):
        a = rng.uniform(-1, 1, (n, warp.single_action_space.shape[0])).astype(np.float32)
        a *= GENTLE.get((domain, task), 1.0)
        out = [e.step(a[i]) for i, e in enumerate(cpu)]
        obs, reward, terminated, truncated, _ = warp.step(torch.from_numpy(a))
        steps += 1
        expected = np.stack([o[0] for o in out])
        row["obs"] = max(row["obs"], float((np.abs(obs.numpy() - expected) / (1 + np.abs(expected))).max()))
        row["reward"] = max(row["reward"], float(np.abs(reward.numpy() - [o[1] for o in out]).max()))
        agree = terminated.tolist() == [o[2] for o in out] and truncated.tolist() == [o[3] for o in out]
        row["ends_agree"] &= agree
        if not agree or any(o[2] or o[3] for o in out):
            break  # the CPU envs need a reset now
    row["seconds"] = round(steps * warp.control_dt, 6)
    row["sphere_in_view"] = bool((ref[:, 8:] > 0).any()) if domain == "obstacle_course" else None
    for e in cpu:
        e.close()
    return row


def env_markdown(rows) -> str:
    out = [r"| task | worlds | s | first obs | max obs diff / (1 + \|obs\|) | max \|Δreward\| | ends agree |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['task']} | {r['worlds']} | {r['seconds']:g} | {r['reset_obs']:.1e} | {r['obs']:.1e} | "
                   f"{r['reward']:.1e} | {'yes' if r['ends_agree'] else 'no'} |")
    return "\n".join(out)


#: plant type -> vehicle
VEHICLE = {"HealeyPlant": "NPS AUV", "UUVSimPlant": "ECA A9"}


def markdown(rows) -> str:
    out = ["| task | vehicle | s | current | beams | max \\|Δpos\\| (m) | max \\|Δquat\\| | max \\|Δqvel\\| | "
           "sonar: max \\|Δrange\\| (m) | sonar: hit/miss mismatches |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sonar = (f"{r['sonar_range']:.1e}", str(r["sonar_hit_mismatch"])) if r["beams"] else ("-", "-")
        out.append(f"| {r['task']} | {r['vehicle']} | {r['seconds']:g} | "
                   f"{'Gauss-Markov' if r['stochastic_current'] else 'constant'} | {r['beams']} | {r['pos']:.1e} | "
                   f"{r['quat']:.1e} | {r['vel']:.1e} | {sonar[0]} | {sonar[1]} |")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    with wp.ScopedDevice("cpu"):
        rows = [equivalence(d, t, args.seconds) for d, t in tasks.ALL_TASKS]
        env_rows = [env_equivalence(d, t, args.seconds) for d, t in tasks.ALL_TASKS]
    if args.json:
        args.json.write_text(json.dumps({"device": "cpu", "seconds": args.seconds, "rows": rows,
                                         "env_rows": env_rows}, indent=1) + "\n")
    print(markdown(rows) + "\n\n" + env_markdown(env_rows) if args.markdown
          else json.dumps(dict(rows=rows, env_rows=env_rows), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
