"""Crafted plugin models and states: the cases of the fuzzing pass on the engine plugin, each run in a subprocess.

``python tests/plugin_cases.py NAME ...`` builds case ``NAME`` (a plugin scene with one field of its config, packed
parameters or state changed), loads it with ``import mujoco`` alone where it is a file (the way any MuJoCo program
meets it), steps it and prints one JSON line: ``load`` (``ok`` or the error), ``warnings`` (what MuJoCo's warning
handler received), ``sink`` (metres the hull went down in 2 s from rest at its neutral buoyancy: ~0 when the
hydrodynamics act, ~1.7 m when none do), ``force_z`` (the hull's vertical passive force at the start), and
``finite``. A crash shows as the subprocess's exit code. :func:`run` does this for a test.

:data:`CASES` are the fuzzing pass of issue #27 on the release before the checks (521faa9), where each one crashed,
read out of bounds or ran without forces and without a word; :data:`REFUSAL` is what the plugin now says.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile

CASES: dict[str, tuple[str, str]] = {}  # name -> (vehicle, what it changes), filled by @case
#: name -> what the refusal says (a state case loads: its entry is None)
REFUSAL: dict[str, str | None] = {}


def case(name, vehicle, what, refusal=None):
    def deco(fn):
        CASES[name] = (vehicle, what)
        REFUSAL[name] = refusal
        _BUILDERS[name] = fn
        return fn
    return deco


_BUILDERS: dict = {}


def plugin_xml(vehicle: str) -> str:
    import auv_mujoco
    from auv_mujoco import hydro
    spec = auv_mujoco.load_spec(vehicle)
    assert hydro.add_plugin(spec)
    return spec.to_xml()


def _params_span(xml):
    hit = re.search(r'(<numeric name="hydro_kernel_params" size=")(\d+)(" data=")([^"]*)(")', xml)
    return hit


def set_params(xml, edit):
    """``xml`` with its packed parameters replaced by ``edit(list of floats)``."""
    hit = _params_span(xml)
    values = [float(v) for v in hit.group(4).split()]
    values = edit(values)
    data = " ".join(repr(float(v)) for v in values)
    return xml[:hit.start()] + f'<numeric name="hydro_kernel_params" size="{len(values)}" data="{data}"' + \
        xml[hit.end():]


def set_config(xml, key, value):
    """``xml`` with config ``key`` of the instance set to ``value`` (None: removed)."""
    pattern = rf'\s*<config key="{key}" value="[^"]*"/>'
    if value is None:
        return re.sub(pattern, "", xml, count=1)
    return re.sub(pattern, f'\n        <config key="{key}" value="{value}"/>', xml, count=1)


def entry(name):
    from auv_mujoco.hydro.model import packed
    return getattr(packed, name)


def _replace(index, value):
    def edit(v):
        v[index] = value
        return v
    return edit


# -- packed parameters ------------------------------------------------------------------------------------
STRIPS = "the crossflow strip count must be an integer >= 2 and <= 1000"
LAYOUT = "the vector's size is not the one its kind, N_ACT and strip count lay out"

@case("strips-1e9", "nps_auv", "crossflow strip count 1e9 (the segfault at load)", STRIPS)
def _(xml):
    return set_params(xml, _replace(entry("HEALEY_N_STRIPS"), 1e9))


@case("strips-200", "nps_auv", "crossflow strip count 200 (reads past the vector)", LAYOUT)
def _(xml):
    return set_params(xml, _replace(entry("HEALEY_N_STRIPS"), 200))


@case("strips-1e6", "nps_auv", "crossflow strip count 1e6", STRIPS)
def _(xml):
    return set_params(xml, _replace(entry("HEALEY_N_STRIPS"), 1e6))


@case("header-only-eca", "eca_a9", "packed parameters cut to their header, LENGTH set to match", LAYOUT)
def _(xml):
    return set_params(xml, lambda v: v[:entry("BODY")][:3] + [float(entry("BODY"))] + v[4:entry("BODY")])


@case("header-only-nps", "nps_auv", "packed parameters cut to their header, LENGTH set to match", LAYOUT)
def _(xml):
    return set_params(xml, lambda v: v[:3] + [float(entry("BODY"))] + v[4:entry("BODY")])


@case("eca-8-controls", "eca_a9", "8 controls (the fins repeated) with N_ACT = 8", LAYOUT)
def _(xml):
    xml = set_config(xml, "controls", "fin0 fin1 fin2 fin3 fin0 fin1 fin2 thruster")
    return set_params(xml, _replace(entry("N_ACT"), 8))


@case("nps-4-controls", "nps_auv", "4 controls with N_ACT = 4: the thrust read past the controls",
      "N_ACT must be an integer from 1 to 8 (5 for healey1993)")
def _(xml):
    xml = set_config(xml, "controls", "rudder stern_planes bow_plane_port bow_plane_starboard")
    return set_params(xml, _replace(entry("N_ACT"), 4))


@case("bad-version", "nps_auv", "layout version 7", "the layout version must be 2")
def _(xml):
    return set_params(xml, _replace(entry("VERSION"), 7))


@case("bad-kind", "nps_auv", "kind 3", "the kind must be 1 (healey1993) or 2 (uuvsim)")
def _(xml):
    return set_params(xml, _replace(entry("KIND"), 3))


@case("bad-length", "nps_auv", "LENGTH one more than the vector", "LENGTH is not the vector's size")
def _(xml):
    return set_params(xml, lambda v: _replace(entry("LENGTH"), v[entry("LENGTH")] + 1)(v))


@case("bad-n-act", "nps_auv", "N_ACT 9", "N_ACT must be an integer from 1 to 8")
def _(xml):
    return set_params(xml, _replace(entry("N_ACT"), 9))


for _name, _index, _value, _what in (
        ("nan-added-mass", "M_A", "nan", "the added mass M_A (6x6, FRD)"),
        ("inf-added-mass", "M_A", "inf", "the added mass M_A (6x6, FRD)"),
        ("huge-added-mass", "M_A", 1e300, "the added mass M_A (6x6, FRD)"),
        ("nan-coefficient", "HEALEY_Xvv", "nan", "a pre-scaled Healey coefficient"),
        ("inf-coefficient", "HEALEY_Xvv", "inf", "a pre-scaled Healey coefficient"),
        ("nan-buoyancy", "B", "nan", "the buoyancy B (N)"), ("huge-buoyancy", "B", 1e300, "the buoyancy B (N)")):
    case(_name, "nps_auv", f"{_index} entry {_value}", f"{_what} must be")(
        lambda xml, i=_index, x=_value: set_params(xml, _replace(entry(i), float(x))))
for _name, _value in (("nan-damping", "nan"), ("huge-damping", 1e300)):
    case(_name, "eca_a9", f"UUV_D entry {_value}", "the forward-speed damping D_fwd (6x6, FRD) must be")(
        lambda xml, x=_value: set_params(xml, _replace(entry("UUV_D"), float(x))))


# -- config -----------------------------------------------------------------------------------------------
for _name, _key, _value, _says in (
        ("body-missing", "body", None, "config 'body' names no body of the model: ''"),
        ("body-empty", "body", "", "config 'body' names no body of the model: ''"),
        ("body-unknown", "body", "nothing", "config 'body' names no body of the model: 'nothing'"),
        ("body-not-free", "body", "world", "config 'body' names a body whose first joint is not a free joint"),
        ("controls-missing", "controls", None, "config 'controls' names no actuator"),
        ("controls-blank", "controls", "   ", "config 'controls' names no actuator"),
        ("controls-long", "controls", "x" * 200, "a config name is longer than 127 characters: 'xxx"),
        ("params-missing", "params", None, "config 'params' names no <numeric> of the model: ''"),
        ("params-unknown", "params", "hydro_volume", "config 'params' names no <numeric> of the model")):
    case(_name, "nps_auv", f"config {_key} = {_value!r}", _says)(lambda xml, k=_key, v=_value: set_config(xml, k, v))


@case("params-wrong-numeric", "nps_auv", "config params names another numeric (3 values)",
      "the vector is shorter than its 44-entry header: <numeric> 'hydro_cob'")
def _(xml):
    return set_config(xml, "params", "hydro_cob")


@case("actuator-removed", "nps_auv", "the propeller actuator removed from the model",
      "config 'controls' names an actuator the model does not have: 'propeller'")
def _(xml):
    return re.sub(r"\s*<general name=\"propeller\"[^>]*/>", "", xml, count=1)


@case("two-instances", "nps_auv", "a second instance serving the same hull (on another body)",
      "another auv_mujoco.fossen instance serves the same body: 'hull'")
def _(xml):
    second = re.search(r"<instance name=\"hydrodynamics\">.*?</instance>", xml, re.S).group(0)
    xml = xml.replace(second, second + "\n      " + second.replace('"hydrodynamics"', '"again"'), 1)
    return _add_ball(xml, plugin="again")


@case("body-other-free", "nps_auv", "config body names another free body (a ball)",
      "config 'body' is not the free body of the hull the instance is attached to")
def _(xml):
    return set_config(_add_ball(xml), "body", "ball")


def _add_ball(xml, plugin=None):
    inner = f'<plugin instance="{plugin}"/>' if plugin else ""
    ball = (f'<body name="ball" pos="5 0 -30"><freejoint/><geom type="sphere" size="0.3" mass="10"/>{inner}'
            '</body>')
    return xml.replace("</worldbody>", ball + "\n  </worldbody>", 1)


# -- state ------------------------------------------------------------------------------------------------
STATE_CASES = {"state-madr-minus-3": (17, -3.0), "state-dof-1e9": (5, 1e9), "state-act-1e9": (9, 1e9),
               "state-body-1e9": (4, 1e9), "state-params-1e9": (6, 1e9), "state-read-1e9": ("S_READ", 1e9),
               "state-nan": ("S_READ", float("nan"))}
for _name in STATE_CASES:
    case(_name, "nps_auv", f"plugin_state entry set by mj_setState: {STATE_CASES[_name]}")(lambda xml: xml)


def _tamper(name, state):
    """``state`` (the plugin's, as a state vector holds it) as a state case leaves it: an entry of the 521faa9
    layout that held an address (what a tampered vector aimed at), or the noise cursor of a stochastic current."""
    index, value = STATE_CASES[name]
    if isinstance(index, int):
        state[index] = value
        return
    from auv_mujoco.hydro.plugin import abi
    state[abi.S_SIGMA:abi.S_SIGMA + 3], state[abi.S_MU], state[abi.S_AVAIL] = 0.1, 0.1, 5.0
    state[getattr(abi, index)] = value


def _neutral_start(model, data):
    import mujoco
    mujoco.mj_resetDataKeyframe(model, data, 0)


def main(name: str) -> None:
    import mujoco
    import numpy as np

    captured = []
    mujoco.set_mju_user_warning(lambda msg: captured.append(msg))
    vehicle, _ = CASES[name]
    xml = _BUILDERS[name](plugin_xml(vehicle))
    out = {"case": name}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "evil.xml")
        with open(path, "w") as f:
            f.write(xml)
        try:
            model = mujoco.MjModel.from_xml_path(path)
        except Exception as e:  # noqa: BLE001 - the refusal is the result
            out.update(load=f"{type(e).__name__}: {e}", warnings=captured)
            print(json.dumps(out))
            return
    out["load"] = "ok"
    data = mujoco.MjData(model)
    _neutral_start(model, data)
    clean = mujoco.MjData(model)
    _neutral_start(model, clean)
    if name in STATE_CASES:
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        x = np.empty(mujoco.mj_stateSize(model, kind))
        mujoco.mj_getState(model, data, x, kind)
        _tamper(name, x[len(x) - model.npluginstate:])  # plugin_state is the last component of mjSTATE_INTEGRATION
        mujoco.mj_setState(model, data, x, kind)
    mujoco.mj_forward(model, clean)
    hull = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hull")
    mujoco.mj_forward(model, data)
    out["outside_M"] = float(np.abs(data.crb - clean.crb).max())  # what a write before d->M would change
    z0 = float(data.xpos[hull][2])
    dof = int(model.jnt_dofadr[model.body_jntadr[hull]])
    out["force_z"] = float(data.qfrc_passive[dof + 2])
    steps = int(round(2.0 / model.opt.timestep))
    mujoco.mj_step(model, data, steps)
    out.update(sink=round(z0 - float(data.xpos[hull][2]), 4), finite=bool(np.all(np.isfinite(data.qpos))),
               warnings=captured[:5], mujoco_warnings=int(data.warning.number.sum()))
    print(json.dumps(out))


def run(names, python: str = sys.executable, timeout: float = 300.0, env=None) -> dict[str, dict]:
    """Cases ``names`` in a chain of subprocesses (one import for many cases): each case's JSON line, or, for the
    case a subprocess died in, its ``returncode`` and stderr; a new subprocess goes on with the rest."""
    names, results = list(names), {}
    while names:
        proc = subprocess.run([python, os.path.abspath(__file__), *names], capture_output=True, text=True,
                              timeout=timeout, env=env)
        done, started = [], None
        for line in proc.stdout.splitlines():
            if line.startswith("{"):
                rec = json.loads(line)
                if "start" in rec:
                    started = rec["start"]
                else:
                    results[rec["case"]] = dict(rec, returncode=0)
                    done.append(rec["case"])
                    started = None
        if proc.returncode == 0 and started is None:
            break
        culprit = started or (done[-1] if done else names[0])  # died in a case, or at exit after the last one
        results[culprit] = {"case": culprit, "returncode": proc.returncode, "stderr": proc.stderr[-600:]}
        names = names[names.index(culprit) + 1:]
    return results


if __name__ == "__main__":
    for _case in sys.argv[1:]:
        print(json.dumps({"start": _case}), flush=True)
        main(_case)
        sys.stdout.flush()
