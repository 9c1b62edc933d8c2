"""Fuzzing the engine plugin: mutated plugin models and states, loaded and stepped in subprocesses.

Each case takes a plugin scene of one vehicle and changes it as an attacker would: entries of the packed
parameters set to extreme values (NaN, inf, 1e300, huge counts, negative indices), the vector truncated or
extended, the config's names replaced (other bodies, actuators, numerics, empty, blank, over-long, repeated), the
model's structure edited (an actuator removed, a second instance, the instance moved), or a valid model stepped
from a tampered ``plugin_state``. A case is loaded with ``mujoco.MjModel.from_xml_string``, as any MuJoCo program
would, then stepped with random controls, copied and pickled. Its outcome must be one of:

* ``refused``: the model does not compile (``ValueError``), the message naming the plugin where its check refused;
* ``forces``: it loads and the plugin applies a force to the hull (the buoyancy at least);
* ``warned``: it loads and MuJoCo's warning handler got a warning (the plugin's, or MuJoCo's own bad-qacc);

never a crash, a hang, a force-less hull without a word, or an exception printed from compiled code. Workers run
many cases each (an import costs ~1 s); a crash is charged to the case the worker had started, and a new worker
goes on from the next one. ``python tests/plugin_fuzz.py --count 2000 --seed 27`` runs a campaign.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import re
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plugin_cases  # noqa: E402  (tests/ is not a package)

VEHICLES = ("nps_auv", "eca_a9")
EXTREMES = (0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 5.0, 8.0, 9.0, 1e3, 1e9, -1e9, 2.0 ** 31, -2.0 ** 31, 2.0 ** 63, 1e300,
            -1e300, 5e-324, float("nan"), float("inf"), float("-inf"))
KINDS = ("params", "params", "params", "length", "config", "config", "structure", "state", "state")


def _value(rng):
    if rng.random() < 0.7:
        return float(EXTREMES[rng.integers(len(EXTREMES))])
    return float(rng.integers(-10, 300)) if rng.random() < 0.5 else float(rng.normal() * 10.0 ** rng.integers(-3, 6))


def _names(xml, tag):
    return re.findall(rf'<{tag} name="([^"]*)"', xml)


def _mutate_params(xml, rng):
    from auv_mujoco.hydro.model import packed
    hot = [packed.KIND, packed.VERSION, packed.N_ACT, packed.LENGTH, packed.HEALEY_N_STRIPS, packed.B,
           packed.M_A, packed.UUV_STALL, packed.UUV_FINS]

    def edit(v):
        for _ in range(int(rng.integers(1, 4))):
            i = int(hot[rng.integers(len(hot))]) if rng.random() < 0.5 else int(rng.integers(len(v)))
            v[min(i, len(v) - 1)] = _value(rng)
        return v
    return plugin_cases.set_params(xml, edit)


def _mutate_length(xml, rng):
    from auv_mujoco.hydro.model import packed

    def edit(v):
        n = int(rng.integers(0, len(v) + 40))
        out = v[:n] + [_value(rng) for _ in range(max(0, n - len(v)))]
        if out and rng.random() < 0.6 and len(out) > packed.LENGTH:
            out[packed.LENGTH] = float(len(out))  # a consistent-looking header
        return out or [0.0]
    return plugin_cases.set_params(xml, edit)


def _mutate_config(xml, rng):
    pool = _names(xml, "body") + _names(xml, "general") + _names(xml, "numeric") + [
        "", " ", "world", "x" * int(rng.integers(60, 300)), "hull hull", "%s%n%x", "\u00e9t\u00e9"]
    key = ("body", "controls", "params")[rng.integers(3)]
    if key == "controls" and rng.random() < 0.5:
        actuators = _names(xml, "general")
        value = " ".join(rng.choice(actuators + pool, size=int(rng.integers(0, 12))))
    else:
        value = None if rng.random() < 0.1 else str(pool[rng.integers(len(pool))])
    return plugin_cases.set_config(xml, key, value)


def _mutate_structure(xml, rng):
    choice = rng.integers(4)
    if choice == 0:
        name = _names(xml, "general")[rng.integers(len(_names(xml, "general")))]
        return re.sub(rf'\s*<general name="{name}"[^>]*/>', "", xml, count=1)
    if choice == 1:
        return plugin_cases._BUILDERS["two-instances"](xml)
    if choice == 2:
        return xml.replace('<plugin instance="hydrodynamics"/>', "", 1)
    return plugin_cases._add_ball(xml.replace('<plugin instance="hydrodynamics"/>', "", 1), plugin="hydrodynamics")


MUTATORS = {"params": _mutate_params, "length": _mutate_length, "config": _mutate_config,
            "structure": _mutate_structure, "state": lambda xml, rng: xml}


def make_case(seed: int, index: int, bases: dict) -> tuple[str, str, str]:
    """Case ``index`` of campaign ``seed``: (vehicle, kind, MJCF text)."""
    rng = np.random.default_rng([seed, index])
    vehicle = VEHICLES[rng.integers(len(VEHICLES))]
    kind = KINDS[rng.integers(len(KINDS))]
    return vehicle, kind, MUTATORS[kind](bases[vehicle], rng)


def _hull_force(mujoco, model, data):
    hull = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hull")
    dof = int(model.jnt_dofadr[model.body_jntadr[hull]]) if model.body_jntnum[hull] else 0
    return float(np.abs(data.qfrc_passive[dof:dof + 6]).max())


def run_case(seed, index, bases):
    """One case in this process: its outcome record (raises nothing but KeyboardInterrupt)."""
    import mujoco
    captured = []
    mujoco.set_mju_user_warning(captured.append)
    vehicle, kind, xml = make_case(seed, index, bases)
    out = {"index": index, "vehicle": vehicle, "kind": kind}
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as e:
        out.update(outcome="refused", plugin="auv_mujoco.fossen" in str(e), message=str(e).splitlines()[-1][:200])
        return out
    rng = np.random.default_rng([seed, index, 1])
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    if kind == "state":
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        x = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, x, spec)
        tail = len(x) - model.npluginstate
        for _ in range(int(rng.integers(1, 6))):
            x[tail + int(rng.integers(model.npluginstate))] = _value(rng)
        mujoco.mj_setState(model, data, x, spec)
    mujoco.mj_forward(model, data)
    force = _hull_force(mujoco, model, data)
    low, high = model.actuator_ctrlrange.T
    for _ in range(5):
        data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data, 10)
    for other in (pickle.loads(pickle.dumps(data)), mujoco.MjData(model)):
        mujoco.mj_step(model, other, 5)
    out.update(outcome="forces" if force > 0 else ("warned" if captured else "silent"), force=force,
               warnings=[w[:160] for w in captured[:2]])
    return out


def worker(seed: int, start: int, stop: int, stride: int = 1) -> None:
    """Cases ``range(start, stop, stride)``, one JSON line when each starts and one when it ends."""
    bases = {v: plugin_cases.plugin_xml(v) for v in VEHICLES}
    for i in range(start, stop, stride):
        print(json.dumps({"start": i}), flush=True)
        print(json.dumps(run_case(seed, i, bases)), flush=True)


def campaign(count: int, seed: int, workers: int = 2, timeout: float = 60.0, env=None) -> dict:
    """``count`` cases on ``workers`` parallel subprocess chains: every record, plus crashes and hangs."""
    records, crashes = {}, []
    chunks = [list(range(k, count, workers)) for k in range(workers)]
    todo = [[c[0], c[-1] + 1, workers] for c in chunks if c]  # each chain strides over its own cases
    procs = {}
    t0 = time.time()

    def spawn(first, stop, stride):
        code = (f"import sys; sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r}); "
                f"import plugin_fuzz; plugin_fuzz.worker({seed}, {first}, {stop}, {stride})")
        return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env)

    for chain in todo:
        procs[spawn(*chain)] = chain
    while procs:
        for p in list(procs):
            first, stop, stride = procs.pop(p)
            try:
                stdout, stderr = p.communicate(timeout=max(timeout * len(range(first, stop, stride)), 120))
            except subprocess.TimeoutExpired:
                p.kill()
                stdout, stderr = p.communicate()
                crashes.append({"hang": True, "stderr": stderr[-400:]})
            started = None
            for line in stdout.splitlines():
                rec = json.loads(line)
                if "start" in rec:
                    started = rec["start"]
                else:
                    records[rec["index"]] = rec
                    started = None
            bad_stderr = [ln for ln in stderr.splitlines() if re.search(r"Traceback|Error|Exception", ln)]
            if p.returncode != 0 or started is not None:
                crashes.append({"index": started, "returncode": p.returncode, "stderr": stderr[-400:]})
                if started is not None and started + stride < stop:
                    procs[spawn(started + stride, stop, stride)] = (started + stride, stop, stride)
            elif bad_stderr:
                crashes.append({"index": None, "returncode": 0, "stderr": "\n".join(bad_stderr[-5:])})
    outcomes = {}
    for rec in records.values():
        outcomes[rec["outcome"]] = outcomes.get(rec["outcome"], 0) + 1
    return {"count": count, "seed": seed, "run": len(records), "outcomes": outcomes, "crashes": crashes,
            "silent": [r for r in records.values() if r["outcome"] == "silent"],
            "seconds": round(time.time() - t0, 1)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--count", type=int, default=2000)
    p.add_argument("--seed", type=int, default=27)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", help="write the summary here")
    args = p.parse_args(argv)
    summary = campaign(args.count, args.seed, args.workers)
    text = json.dumps(summary, indent=1)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    print(json.dumps({k: summary[k] for k in ("count", "seed", "run", "outcomes", "seconds")}))
    print(f"crashes or hangs: {len(summary['crashes'])}, silent: {len(summary['silent'])}")
    return 0 if not summary["crashes"] and not summary["silent"] and summary["run"] == args.count else 1


if __name__ == "__main__":
    sys.exit(main())
