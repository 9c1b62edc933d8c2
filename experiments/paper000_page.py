"""The paper 000 results page and figures, from the study's table (:mod:`auv_mujoco.experiments.paper000`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_mujoco.experiments import common, release


def figure(task: str, policies: dict, path: Path, seed: int, task_kwargs, error: tuple) -> Path:
    """The judging error over time (left) and the plan view (right) of PID and each of ``policies`` (label -> run
    directory) on the held-out ``seed``."""
    import gymnasium
    import matplotlib.pyplot as plt

    from auv_mujoco.train import evaluate
    from auv_mujoco.train.envs import gym_id
    from auv_mujoco.train.policy import load_policy, source_task_kwargs

    err, unit = error
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for label, source in {"PID": "pid", **policies}.items():
        kwargs = {**(source_task_kwargs(source) if source != "pid" else {}), **(task_kwargs or {})}
        env = gymnasium.make(gym_id(task), task_kwargs=kwargs or None)
        h = evaluate.run_episode(env, load_policy(source, env), seed)
        env.close()
        v = np.asarray(h["signals"][err])
        ax[0].plot(h["t"], np.degrees(v) if unit == "deg" else v, label=label, lw=1.5 if label == "PID" else 1)
        pos = np.asarray(h["position"])
        ax[1].plot(pos[:, 0], pos[:, 1], label=label)
    ax[0].set(xlabel="time (s)", ylabel=f"{err} ({unit})", title=f"{task}: held-out seed {seed}")
    ax[1].set(xlabel="x east (m)", ylabel="y north (m)", title="plan view")
    ax[1].set_aspect("equal", adjustable="datalim")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _fmt(v, std=None) -> str:
    return "–" if v is None else f"{v:.3g}" + ("" if std is None else f" ± {std:.2g}")


def _cell(text: str) -> str:
    """``text`` inside a table cell: its bars escaped."""
    return text.replace("|", "\\|")


def _yes(flag: bool) -> str:
    return "**yes**" if flag else "no"


def seeds_section(seeds: list[dict], lines: list[dict], p) -> list[str]:
    """The runs trained from other seeds (``seeds``: :func:`~auv_mujoco.experiments.paper000.seed_table`), per
    seed and their mean, against PID's number of the task (in ``lines``)."""
    if not seeds:
        return []
    md = ["## Other seeds", "", "The runs that beat PID at seed 0, trained again from other seeds under the same "
          "plan and evaluated on the same held-out seeds:", "",
          "| task | policy | seed | judged number | ratio to PID | training clock (min) | release |",
          "|---|---|---|---|---|---|---|"]
    for task, policy in dict.fromkeys((s["task"], s["policy"]) for s in seeds):
        pid = next(ln["judged"] for ln in lines if ln["task"] == task and ln["policy"] == "PID")
        own = [s for s in seeds if (s["task"], s["policy"]) == (task, policy)]
        for s in own:
            clock = s["trained"].get("training_min")
            md.append(f"| `{task}` | {policy} | {s['seed']} | {_fmt(s['judged'], s['judged_std'])} | "
                      f"{s['judged'] / pid:.3g} | {'–' if clock is None else f'{clock:.1f}'} | `{s['release']}` |")
        mean = float(np.mean([s["judged"] for s in own]))
        md.append(f"| `{task}` | {policy} | mean of {len(own)} | {_fmt(mean)} | {mean / pid:.3g} | | |")
    md += ["", "Over its seeds, a mean ratio below 1 beats PID and one at most "
           f"{1 + p.WITHIN:g} is within the bar's {p.WITHIN:.0%}.", ""]
    return md


def markdown(lines: list[dict], runs, trained: dict, verdict: dict, quick: bool, figures, plan: dict, p,
             seeds: list[dict] | None = None) -> str:
    """The page; ``p``: the study's module (:mod:`~auv_mujoco.experiments.paper000`: its seeds, errors, judged
    numbers and bar); ``seeds``: the runs trained from other seeds (:func:`seeds_section`)."""
    n = lines[0]["episodes"]
    budgets = ", ".join(f"{a.upper()} {plan['timesteps'][a]:,}" for a in dict.fromkeys(r.algo for r in runs))
    others = " and ".join(str(s) for s in sorted({s["seed"] for s in seeds or []} - {0}))
    md = ["# Paper 000 reproduced: learned 6-DOF control of the ECA A9 against PID" + (" (--quick)" if quick else ""),
          "", "The paper's DDPG (configuration `paper000-ddpg`) on each task as written, then DDPG, TD3, SAC and PPO "
          "(`paper000-<algo>`: the same 400-300 network and observation normalisation) with each task's corrections "
          "(`task_kwargs.corrections`, `tasks/eca_a9/corrections.py`). Seed 0 each"
          f"{f' (and seeds {others} of the runs under Other seeds)' if others else ''}; budgets in environment steps, "
          f"with no wall-clock cap: {budgets}; {plan['n_envs']} batched worlds per run"
          f"{', off-policy algorithms in sbx (JAX)' if not quick else ''}. Each run keeps the model that did best on "
          f"the validation seeds 500000..; that model and PID are evaluated on the held-out seeds "
          f"{p.SEED_START}..{p.SEED_START + n - 1}. Numbers are means ± standard deviations over those episodes.", "",
          f"**The bar** (ours): a learned policy within {p.WITHIN:.0%} of PID's judged number on each task, and one "
          "algorithm better than PID on at least 2 of the 3. The judged numbers are errors, never rewards, since "
          "the corrections change the reward: " + "; ".join(f"`{t}`: {p.JUDGED[t]}" for t in p.TASKS) + ".", ""]
    md += ["## The bar", "", f"| task | PID | best learned | its number | ratio to PID | within {p.WITHIN:.0%} |",
           "|---|---|---|---|---|---|"]
    for task, v in verdict["tasks"].items():
        pid = next(ln for ln in lines if ln["task"] == task and ln["policy"] == "PID")
        best = next(ln for ln in lines if ln["task"] == task and ln["policy"] == v["best"])
        md.append(f"| `{task}` | {_fmt(pid['judged'])} | {v['best']} | {_fmt(best['judged'])} | {v['ratio']:.3g} | "
                  f"{_yes(v['within'])} |")
    md += ["", "Tasks on which each algorithm beats PID: " + "; ".join(
        f"{a.upper()} {len(set(ts))} ({', '.join(t.split('/')[1] for t in dict.fromkeys(ts)) or 'none'})"
        for a, ts in verdict["beats"].items()) + ".", "",
        f"**Verdict (seed 0): the bar is {'met' if verdict['met'] else 'not met'}.**", ""]
    md += seeds_section(seeds or [], lines, p)
    for task in dict.fromkeys(ln["task"] for ln in lines):
        err, unit = p.ERRORS[task]
        md += [f"## `{task}`", "", f"| policy | {_cell(p.JUDGED[task])} | max \\|{err.replace('_', ' ')}\\| ({unit}) "
               "| time to success (s) | success | failure | training steps | training clock (min) | release |",
               "|---|---|---|---|---|---|---|---|---|"]
        for ln in (x for x in lines if x["task"] == task):
            run = next((r for r in runs if r.label == ln["policy"] and r.task == task), None)
            t = trained.get(run.name) if run else None
            md.append("| " + " | ".join([
                ln["policy"], _fmt(ln["judged"], ln["judged_std"]),
                *(_fmt(ln[k], ln[f"{k}_std"]) for k in (f"{err}_max_abs", "time_to_success_s")),
                _fmt(ln["success_rate"]), _fmt(ln["failure_rate"]),
                f"{t['steps']:,}" if t else "–",
                "–" if not t or t["training_min"] is None else f"{t['training_min']:.1f}",
                f"`{run.release_name(plan)}`" if run else "–"]) + " |")
        md.append("")
    md += [f"Releases are in `{release.PUBLISHED}/`, each with its held-out evaluations and PID's.", "",
           "## Figures", ""] + [f"![{Path(f).stem}]({Path(f).name})" for f in figures]
    md += common.how_made(plan["command"])
    return "\n".join(md)
