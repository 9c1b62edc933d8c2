"""Every measured figure README.md quotes is read from a committed file and matches it (issue #31).

``FIGURES`` is the table: each entry is a README text with ``{placeholders}``, the committed file it comes from
(a path or a glob relative to the repository root: JSON, a test's module-level constants, or plain text), and for
each placeholder a function of the loaded file with the format it is printed in. The test formats each text from
its file and looks for it in README.md, whitespace normalised (README lines wrap anywhere). A figure edited in
README.md, or a file re-measured without README.md following, fails that entry by its name.
"""

from __future__ import annotations

import ast
import json
import re
import string
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import pytest

from auv_mujoco.tasks import registry

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RELEASE = "experiments/policies/paper001-ddpg-100-50-25-fast-s3"


class Figure(NamedTuple):
    name: str
    source: str                                           # path or glob, relative to the repository root
    text: str                                             # README text; {name} or {name:spec} placeholders
    values: dict[str, Callable[[Any], Any]]               # placeholder -> value of the loaded source


def load(source: str):
    """JSON as parsed; a ``.py`` file's module-level literal constants as a dict; other files as text; a glob as
    ``{relative path: loaded}``."""
    if any(c in source for c in "*?["):
        return {str(p.relative_to(ROOT)): load(str(p.relative_to(ROOT))) for p in sorted(ROOT.glob(source))}
    path = ROOT / source
    if path.suffix == ".json":
        return json.loads(path.read_text())
    if path.suffix == ".py":
        out = {}
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.Assign):
                try:
                    value = ast.literal_eval(node.value)
                except ValueError:
                    continue
                for target in node.targets:
                    if isinstance(target, ast.Name):
                        out[target.id] = value
                    elif isinstance(target, ast.Tuple):  # WARP_STEPS, WARP_ATOL = 25, 3e-4
                        out.update(zip((e.id for e in target.elts), value, strict=True))
        return out
    return path.read_text()


def sci(x: float, digits: int = 1) -> str:
    """``4.29e-05`` -> ``4.3e-5``: the README's short scientific notation."""
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{x:.{digits}e}")


def normalise(text: str) -> str:
    return " ".join(text.split())


def occurs(expected: str, text: str) -> bool:
    return normalise(expected) in normalise(text)


def loose(text: str) -> str:
    """A regular expression of ``text`` with any run of whitespace (a line break too) where it has some."""
    words = r"\s+".join(map(re.escape, text.split()))
    return (r"\s+" if text[:1].isspace() else "") + words + (r"\s+" if text[-1:].isspace() and words else "")


def pieces(fig: Figure) -> list[tuple[str | None, str]]:
    """The figure's text formatted from its source, as ``(placeholder or None for a literal, text)`` pieces."""
    data, out = load(fig.source), []
    for literal, field, spec, _ in string.Formatter().parse(fig.text):
        out += [(None, literal)] + ([(field, format(fig.values[field](data), spec))] if field is not None else [])
    return [p for p in out if p[1]]


def expected_text(fig: Figure) -> str:
    return "".join(text for _, text in pieces(fig))


# --- the sources' derived values ---------------------------------------------------------------------------------

#: each vehicle's default (integrator, timestep in s), from its MJCF: the bold cells of the convergence table
DEFAULTS = {v: ((o := ET.parse(ROOT / "models" / v / f"{v}.xml").find("option")).get("integrator").lower(),
                float(o.get("timestep"))) for v in ("eca_a9", "nps_auv")}


def cell(rows, vehicle, integrator, dt):
    (row,) = [r for r in rows if (r["vehicle"], r["integrator"].lower(), r["timestep_s"]) == (vehicle, integrator, dt)]
    return row


def convergence_table(rows) -> str:
    """The README's convergence table, every row from ``benchmarks/convergence.json``, defaults in bold."""
    steps = sorted({r["timestep_s"] for r in rows})
    lines = ["| vehicle | integrator | " + " | ".join(f"{1000 * dt:g} ms" for dt in steps) + " |",
             "|---|---|" + "---|" * len(steps)]
    for vehicle in dict.fromkeys(r["vehicle"] for r in rows):
        for integ in dict.fromkeys(r["integrator"].lower() for r in rows if r["vehicle"] == vehicle):
            cells = []
            for dt in steps:
                r = cell(rows, vehicle, integ, dt)
                c = f"{r['pos_err_pct']:.3f} % / {r['att_err_deg']:.3f}°"
                cells.append(f"**{c}**" if DEFAULTS[vehicle] == (integ, dt) else c)
            lines.append(f"| {vehicle} | {integ} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def at_defaults(rows, key):
    return max(cell(rows, v, *DEFAULTS[v])[key] for v in DEFAULTS)


def stability(d, damping, ran, pick):
    """ECA A9 at its default step in the strongest current: ``pick`` of the multiples of its top speed at which the
    ``damping`` ("implicit" or "explicit") ran the 60 s (``ran``) or diverged."""
    dt, current = DEFAULTS["eca_a9"][1], max(r["current"] for r in d["rows"])
    rows = [r for r in d["rows"] if (r["vehicle"], r["timestep"], r["current"]) == ("eca_a9", dt, current)]
    return pick(r["multiple"] for r in rows if r[damping][0] == ran)


def warp_tasks(d):
    tasks = {r["task"] for r in d["env_rows"]}
    return "every task's" if tasks == {f"{e.domain}/{e.task}" for e in registry.TASKS} else f"{len(tasks)} tasks'"


def first_success(evals):
    """The evaluation at which training met the criterion (every evaluation episode a success)."""
    return next(e for e in evals if e["success_rate"] == 1.0)


def release_evals(files):
    ours, pid = files[f"{RELEASE}/eval_20_seeds.json"], files[f"{RELEASE}/pid_eval_20_seeds.json"]
    assert (ours["episodes"], ours["seed_start"]) == (pid["episodes"], pid["seed_start"])
    return ours["summary"], pid["summary"]


def meets(summary, episodes):
    rate = summary["success_rate"]
    return "every episode" if rate == 1.0 else f"{round(rate * episodes)} of {episodes} episodes"


def trials(files):
    """The paper-001 architecture study's trials: ``{path: evaluations}``, without the criterion release and the
    MSS-form trials."""
    return {p: e for p, e in files.items() if "-fast-" not in p and "-mss-" not in p}


def reached(files) -> int:
    """Trials whose training evaluations met the criterion in every episode once."""
    return sum(any(e["success_rate"] == 1.0 for e in ev) for ev in files.values())


def wrong(d, key, what):
    t = d["tables"][key]
    return sum(not r["passed"] for r in t["rows"]) if what == "failed" else len(t["rows"])


def bar(d, task: str) -> dict:
    """The paper-000 page record's verdict on ``eca_a9/<task>``: its best learned policy and ratio to PID."""
    return d["verdicts"]["tasks"][f"eca_a9/{task}"]


def seeds_ratio(d, task: str, policy: str) -> float:
    """``policy``'s judged number on ``eca_a9/<task>``, averaged over its seeds (the record's), over PID's."""
    pid = next(ln["judged"] for ln in d["lines"] if ln["task"] == f"eca_a9/{task}" and ln["policy"] == "PID")
    own = [s["judged"] for s in d["seeds"] if s["task"] == f"eca_a9/{task}" and s["policy"] == policy]
    assert len(own) == 3, own  # the README says three seeds
    return sum(own) / len(own) / pid


def best_algo(d, task: str) -> str:
    """The algorithm of that best policy (its label's first word: ``SAC + progress_reward`` -> ``SAC``)."""
    return bar(d, task)["best"].split(" ")[0]


FIGURES = [
    Figure("learners: DDPG with SB3 and sbx", "benchmarks/bench_learners.json",
           "DDPG {sb3:.0f} env steps/s with SB3 on one env, {sbx:.0f} with sbx, {batched:.0f} with sbx on {w} batched "
           "worlds",
           {"sb3": lambda d: d["result"]["rates"]["sb3 ddpg"]["steps_per_s"],
            "sbx": lambda d: d["result"]["rates"]["sbx ddpg"]["steps_per_s"],
            "batched": lambda d: d["result"]["rates"]["sbx batched ddpg"]["steps_per_s"],
            "w": lambda d: d["result"]["worlds"]}),
    Figure("plain thrust against the plugin's steady speed", "tests/test_models.py",
           "thrust calibrated within {dev:.1f} % of the plugin's steady speed from 25 to 100 % command",
           {"dev": lambda d: 100 * max(abs(r - 1) for r in d["PLAIN_OVER_PLUGIN"])}),
    Figure("MuJoCo Warp against the C engine", "tests/models/test_mjx_warp.py",
           "positions within {atol} m of its own after {steps} steps, float32 against float64",
           {"atol": lambda d: sci(d["WARP_ATOL"], 0), "steps": lambda d: d["WARP_STEPS"]}),
    Figure("Warp envs against the CPU envs", "benchmarks/warp_equivalence.json",
           "Against the CPU envs, {which} observations agree within {obs} and rewards within {reward} over {s:g} s",
           {"which": warp_tasks, "s": lambda d: d["seconds"],
            "obs": lambda d: sci(max(max(r["obs"], r["reset_obs"]) for r in d["env_rows"])),
            "reward": lambda d: sci(max(r["reward"] for r in d["env_rows"]))}),
    Figure("released paper-001 policy: training", f"{RELEASE}/evaluations.json",
           "to our criterion (paper 001's bands) in {minutes:.0f} minutes ({steps:,} steps)",
           {"minutes": lambda d: first_success(d)["elapsed_s"] / 60, "steps": lambda d: first_success(d)["timesteps"]}),
    Figure("released paper-001 policy against PID", f"{RELEASE}/*.json",
           "on {n} held-out seeds the policy meets it in {ours}, as the PID baseline does, with pitch MSE {p:.2f} "
           "deg² against PID's {pid_p:.2f} and stern-plane total variation {tv:.1f} deg against PID's {pid_tv:.1f}",
           {"n": lambda f: f[f"{RELEASE}/eval_20_seeds.json"]["episodes"],
            "ours": lambda f: meets(release_evals(f)[0], f[f"{RELEASE}/eval_20_seeds.json"]["episodes"]),
            "p": lambda f: release_evals(f)[0]["pitch_error_mse"]["mean"],
            "pid_p": lambda f: release_evals(f)[1]["pitch_error_mse"]["mean"],
            "tv": lambda f: release_evals(f)[0]["stern_planes_total_variation"]["mean"],
            "pid_tv": lambda f: release_evals(f)[1]["stern_planes_total_variation"]["mean"]}),
    Figure("paper-001 sweep trials", "experiments/policies/paper001-ddpg-*/evaluations.json",
           "each trained to our criterion or 300,000 steps ({reached} of {n} trials reached it), all {n} trials "
           "released",
           {"reached": lambda f: reached(trials(f)), "n": lambda f: len(trials(f))}),
    Figure("paper-001 MSS-form trials", "experiments/policies/paper001-ddpg-mss-400-300-*/evaluations.json",
           "on the paper's own plant and step (`seafloor_following/paper_mss`, 1 s), 400-300 reached it in {reached} "
           "of {n} seeds",
           {"reached": reached, "n": len}),
    Figure("paper-000 study's bar", "docs/results/paper000_table.json",
           "{posture} beats PID on posture ({posture_ratio:.2f} of its mean attitude error) and {position} on "
           "position ({position_ratio:.2f} of its time to the target); on trajectory the best, {trajectory}, has "
           "{trajectory_ratio:.1f} times PID's mean path error",
           {"posture": lambda d: best_algo(d, "posture"), "posture_ratio": lambda d: bar(d, "posture")["ratio"],
            "position": lambda d: best_algo(d, "position"), "position_ratio": lambda d: bar(d, "position")["ratio"],
            "trajectory": lambda d: best_algo(d, "trajectory"),
            "trajectory_ratio": lambda d: bar(d, "trajectory")["ratio"]}),
    Figure("paper-000 study's other seeds", "docs/results/paper000_table.json",
           "Over three seeds, SAC's mean is {sac:.2f} of PID's error and PPO's {ppo:.2f} of its time",
           {"sac": lambda d: seeds_ratio(d, "posture", "SAC + progress_reward"),
            "ppo": lambda d: seeds_ratio(d, "position", "PPO + arrival_bonus")}),
    Figure("NPS AUV validation table", "docs/validation/nps_auv.json",
           "Measured: NPS {passed}/{rows} rows, {std} in our standard form and {mss} in MSS's rigid-body form against "
           "literal MSS (its stern-plane step within {mss_err:.3f} %)",
           {"passed": lambda d: sum(r["passed"] for r in d["rows"]), "rows": lambda d: len(d["rows"]),
            "std": lambda d: sum(r["form"] == "standard" for r in d["rows"]),
            "mss": lambda d: sum(r["form"] == "mss" for r in d["rows"]),
            "mss_err": lambda d: 100 * max(abs(r["error"]) for r in d["rows"] if r["form"] == "mss")}),
    Figure("ECA A9 validation table", "docs/validation/eca_a9.json", "ECA {passed}/{rows} (zig-zag",
           {"passed": lambda d: sum(r["passed"] for r in d["rows"]), "rows": lambda d: len(d["rows"])}),
    Figure("wrong models fail the validation", "docs/validation/wrong_models.json",
           "against our standard-form plant fails {nf} of {n} NPS rows; UUV Simulator's published Izz = 35 fails "
           "{ef} of {e} ECA rows",
           {"nf": lambda d: wrong(d, "nps_auv/heave_rigid_body=mss", "failed"),
            "n": lambda d: wrong(d, "nps_auv/heave_rigid_body=mss", "rows"),
            "ef": lambda d: wrong(d, "eca_a9/izz_30_5=false", "failed"),
            "e": lambda d: wrong(d, "eca_a9/izz_30_5=false", "rows")}),
    Figure("solve_ivp reference at the defaults", "benchmarks/convergence.json",
           "the worst position error is {pos:.3f} % of the distance run and the worst attitude error {att:.3f}° "
           "(tolerances 0.1 % and 0.5°",
           {"pos": lambda d: at_defaults(d, "pos_err_pct"), "att": lambda d: at_defaults(d, "att_err_deg")}),
    Figure("timestep convergence table", "benchmarks/convergence.json", "{table}", {"table": convergence_table}),
    Figure("NPS AUV default step in the 0.1 % budget", "benchmarks/convergence.json",
           "inside the 0.1 % budget ({now:.3f} %; 50 ms gives {coarse:.2f} %)",
           {"now": lambda d: cell(d, "nps_auv", *DEFAULTS["nps_auv"])["pos_err_pct"],
            "coarse": lambda d: cell(d, "nps_auv", DEFAULTS["nps_auv"][0], 0.05)["pos_err_pct"]}),
    Figure("ECA A9 at 50 ms", "benchmarks/convergence.json", "so 50 ms, which diverged before, now runs ({pct:.3f} %)",
           {"pct": lambda d: cell(d, "eca_a9", DEFAULTS["eca_a9"][0], 0.05)["pos_err_pct"]}),
    Figure("ECA A9 stability at speed", "benchmarks/stability.json",
           "at the default {ms:g} ms the vehicle is stable to {ok:g}x its top speed in a {current:g} m/s current, "
           "where the explicit damping diverged from {bad:g}x",
           {"ms": lambda d: 1000 * DEFAULTS["eca_a9"][1], "current": lambda d: max(r["current"] for r in d["rows"]),
            "ok": lambda d: stability(d, "implicit", True, max),
            "bad": lambda d: stability(d, "explicit", False, min)}),
]


@pytest.mark.parametrize("fig", FIGURES, ids=[f.name for f in FIGURES])
def test_readme_quotes_the_figure_its_file_holds(fig):
    expected = expected_text(fig)
    assert occurs(expected, README.read_text()), f"README.md lacks, from {fig.source}:\n{expected}"


@pytest.mark.parametrize("fig", FIGURES, ids=[f.name for f in FIGURES])
def test_a_digit_changed_in_the_readme_figure_is_reported(fig):
    """The matcher can fail: one digit of the figure as README.md writes it (line breaks and all) is changed."""
    text, parts = README.read_text(), pieces(fig)
    pattern = "".join(f"(?P<v{i}>{loose(t)})" if field else loose(t) for i, (field, t) in enumerate(parts))
    match = re.search(pattern.replace(r"\s+\s+", r"\s+"), text)
    assert match, fig.name
    group = next(f"v{i}" for i, (field, t) in enumerate(parts) if field and re.search(r"\d", t))
    start = match.start(group) + re.search(r"\d", match.group(group)).start()
    mutated = text[:start] + str((int(text[start]) + 1) % 10) + text[start + 1:]
    assert occurs(expected_text(fig), text) and not occurs(expected_text(fig), mutated)


def test_the_task_table_lists_every_registered_task():
    section = README.read_text().split("\n## Tasks", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `([\w/]+)` \| `([^`]+)` \|", section, flags=re.M)
    assert rows == [(f"{e.domain}/{e.task}", e.gym_id) for e in registry.TASKS]
