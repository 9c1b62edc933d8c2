"""README.md's Speed section, written from the committed benchmark files alone.

    python benchmarks/speed_section.py [--write]

Prints the section (``--write``: replaces it in README.md, between its markers). Every figure of it is read from
``benchmarks/results/*.json`` (``make bench``, one file per benchmark with its machine and commit),
``benchmarks/bench_echo.json`` and ``benchmarks/bench_warp_cpu.json``; ``tests/test_readme_figures.py`` fails where
README.md differs from this rendering, so an edited figure, or a re-measured file not written back, is caught.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
README = ROOT / "README.md"
BEGIN = "<!-- speed section: python benchmarks/speed_section.py --write (do not edit by hand) -->"
END = "<!-- end of the speed section -->"


def _load(name: str) -> tuple[dict, object]:
    doc = json.loads((RESULTS / f"{name}.json").read_text())
    return doc["meta"], doc["result"]


def _spread(r: dict, key: str = "steps_per_s", fmt: str = ",.0f") -> str:
    lo, hi = r["min"], r["max"]
    return f"{r[key]:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"


def _hydro() -> list[str]:
    _, rows = _load("hydro")
    out = ["Physics step (`benchmarks/bench_hydro.py`): each vehicle's scene at its default step (implicitfast),",
           "`mj_step`, medians of interleaved repeats, against the engine alone (no fluid model, no hydrodynamics,",
           "gravity 0); the callback is `hydro.attach` on the plain model (its terms by the compiled kernels), the",
           "Python plant `reference=True`:", "",
           "| vehicle | engine alone µs | MuJoCo fluid | callback (kernels) | Python plant "
           "| compiled plugin [min, max] | plugin real-time factor |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        p = r["plugin"]
        out.append(f"| {r['vehicle']} ({r['timestep_s'] * 1e3:.0f} ms) | {r['engine']['us']:.2f} | "
                   f"{r['fluid']['ratio']:.2f}x | {r['callback']['ratio']:.2f}x | {r['reference']['ratio']:.2f}x | "
                   f"{p['ratio']:.2f}x [{p['ratio_min']:.2f}, {p['ratio_max']:.2f}] | {r['realtime_factor']:,.0f} |")
    return out


def _envs() -> list[str]:
    _, rows = _load("envs")
    out = ["One env (`benchmarks/bench_envs.py`: random actions, a new env from its first reset), env steps/s [min,",
           "max] and the real-time factor:", "", "| task | control step | env steps/s | real-time factor |",
           "|---|---|---|---|"]
    for r in rows:
        out.append(f"| `{r['domain']}/{r['task']}` | {r['control_timestep_s']:g} s | {_spread(r)} | "
                   f"{r['realtime_factor']:,.0f} |")
    return out


def _batch() -> list[str]:
    _, rows = _load("batch")
    out = ["The batched env (`BatchVectorEnv`, `benchmarks/bench_batch.py`), env steps/s: one env, the batch on 1 and",
           "2 threads, and the same batch's C calls alone with no terms (the bound of a step on these cores):", "",
           "| task | worlds | one env | batched, 1 thread | batched, 2 threads | x one env | physics alone, 2 threads "
           "| of the bound |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| `{r['task']}` | {r['worlds']} | {r['one']['median']:,.0f} | {r['env_1']['median']:,.0f} | "
                   f"{r['env_2']['median']:,.0f} | {r['of_one_env']:.1f}x | {r['physics_2']['median']:,.0f} | "
                   f"{r['of_physics_bound']:.0%} |")
    return out


def _scaling() -> list[str]:
    _, vector = _load("vector")
    _, procs = _load("vec_scaling")
    out = ["Threads and processes, 16 worlds (`benchmarks/bench_vector.py`), steps/s on 1 and 2 threads:", "",
           "| what | task | 1 | 2 | gain |", "|---|---|---|---|---|"]
    for r in vector["rollout"]:
        out.append(f"| `mujoco.rollout`, plugin inside | `{r['task']}` | {r['nthread_1']['median']:,.0f} | "
                   f"{r['nthread_2']['median']:,.0f} | {r['speedup']:.2f}x |")
    for r in vector["threads"]:
        out.append(f"| batched env | `{r['task']}` | {r['nthread_1']['env']['median']:,.0f} | "
                   f"{r['nthread_2']['env']['median']:,.0f} | {r['speedup_env']:.2f}x |")
    for env_id, v in procs.items():
        out.append(f"| SB3 `SubprocVecEnv` of 2 processes against one env | `{env_id}` | "
                   f"{v['1_workers']['median']:,.0f} | {v['2_workers']['median']:,.0f} | {v['speedup']:.2f}x |")
    sb3 = {k: v for k, v in vector["sb3"].items() if k != "task"}
    out += ["", f"SB3's vector envs on `{vector['sb3']['task']}`, env steps/s (x the 8-process `SubprocVecEnv`): "
            + "; ".join(f"{k.replace('_', ' ')} {v['median']:,.0f} ({v['ratio_to_subproc_8']:.2f}x)"
                        for k, v in sb3.items()) + "."]
    return out


def _rest() -> list[str]:
    _, train = _load("training")
    _, ppo = _load("ppo_obstacle_course_8_envs")
    _, sonar = _load("sonar")
    _, render = _load("render")
    _, cold = _load("cold_start")
    echo = json.loads((ROOT / "benchmarks" / "bench_echo.json").read_text())["rates"]
    warp = json.loads((ROOT / "benchmarks" / "bench_warp_cpu.json").read_text())["rows"]
    big = {r["task"]: r for r in warp if r["worlds"] == 4096}
    one = {r["task"].split(" (")[0]: r for r in warp if "C engine" in r["task"]}
    tasks = ("seafloor_following/fast", "obstacle_course/paper")
    return [
        "| figure | measured |", "|---|---|",
        f"| SB3 `learn` on `seafloor_following/fast`, env steps/s: PPO / DDPG (SB3's default networks) | "
        f"{train['ppo']['median']:,.0f} / {train['ddpg']['median']:,.0f} |",
        f"| PPO `obstacle_course/paper --config paper002-ppo --n-envs 8`, env steps/s: the Python plant in 8 "
        f"`SubprocVecEnv` processes / the plugin in the batched env | {ppo['before']:,.0f} / {ppo['now']:,.0f} "
        f"({ppo['ratio']:.1f}x) |",
        f"| sonar: a 225-beam scan over a plane and 10 spheres; reading the sonar, share of an obstacle-course step | "
        f"{sonar['scan']:.0f} µs; {sonar['share_of_obstacle_course_step']:.0%} |",
        f"| sonar echo model (`benchmarks/bench_echo.json`), one obstacle-course env: `typical` against the model off "
        f"| {1 / echo['one_typical']['x_off']:.2f}x the step time |",
        f"| offscreen render, scene update + render, frames/s: 640x480 / 1280x720 | {render['640x480']['median']:.0f} "
        f"/ {render['1280x720']['median']:.0f} |",
        f"| cold start: first compile of the plugin into an empty cache / import with it cached / interpreter start "
        f"to the first `env.reset()` | {cold['first_compile_s']:.1f} s / {cold['cached_import_s']:.1f} s / "
        f"{cold['first_reset_s']:.1f} s |",
        "| MuJoCo Warp on Warp's CPU device (one thread), 4,096 worlds, env steps/s: seafloor / obstacle course; "
        "against one C env in the same run (`benchmarks/bench_warp.py`, `benchmarks/bench_warp_cpu.json`; no GPU "
        f"measured yet) | {big[tasks[0]]['env_steps_per_s']:,.0f} / {big[tasks[1]]['env_steps_per_s']:,.0f}; "
        + " / ".join(f"{big[t]['env_steps_per_s'] / one[t]['env_steps_per_s']:.1f}x" for t in tasks) + " |",
    ]


def render() -> str:
    meta, _ = _load("hydro")
    lines = [BEGIN, "`make bench` measures the figures below in one run and writes one JSON per benchmark to "
             "`benchmarks/results/`, each with its machine and commit; this section is rendered from them (and "
             "`bench_echo.json`, `bench_warp_cpu.json`) by `benchmarks/speed_section.py`, and "
             "`tests/test_readme_speed.py` fails where it differs. This run: "
             f"{meta['cpu']}, {meta['cores']} cores, commit `{meta['commit'][:7]}`, {meta['date'][:10]}, 1-minute "
             f"load average {meta['load_average_1min']:.1f} at its start. The machine is a shared VM whose speed "
             "varies: ratios within one run are the figures to trust, and the spreads are the min and max over "
             "repeats.", ""]
    for part in (_hydro, _envs, _batch, _scaling, _rest):
        lines += part() + [""]
    return "\n".join(lines + [END])


def replace(text: str, section: str) -> str:
    """``text`` (README.md) with its speed section replaced by ``section``; ValueError without the markers."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"README.md has no speed section markers ({BEGIN!r} ... {END!r})")
    head, rest = text.split(BEGIN, 1)
    return head + section + rest.split(END, 1)[1]


def current(text: str) -> str:
    """The speed section as README.md holds it (markers included)."""
    return BEGIN + text.split(BEGIN, 1)[1].split(END, 1)[0] + END


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="replace the section in README.md")
    args = p.parse_args(argv)
    section = render()
    if args.write:
        README.write_text(replace(README.read_text(), section))
    else:
        print(section)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
