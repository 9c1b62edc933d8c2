"""Paper 001's Table 2 measured as the paper defines it (section 4.2), with our settled-window figures beside it.

The paper's three MSEs, over the whole 600 s episode (its sums run over i = 1..n):

- control: the stern-plane signal (deg) against a smooth signal ``a + b sin(2 pi f t + phi)`` fitted to it
  (the paper fitted one such curve; we fit each episode's, with ``f`` solved for within a factor 2 of the
  seafloor's passing frequency: :func:`metrics.fit_sinusoid`);
- pitch: the pitch angle flown by the agent against the pitch flown by the smooth signal itself, replayed open
  loop from the same start (deg²);
- altitude: the altitude against the reference altitude (m²).

The paper states no units; its smooth signal's amplitude, 8.6279, is in degrees for stern planes limited to
+-20 deg, so deg² and m². Ours beside them, over the settled window (the last 300 s, where our criterion is
judged): the control MSE to its own fit (same band), its total variation (deg) and the fraction of its power
above 0.1 Hz.
Pure measurement: nothing here trains.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from auv_mujoco import policies
from auv_mujoco.tasks.seafloor_following.task import SEAFLOOR_K
from auv_mujoco.train import metrics

SETTLED_S = 300.0  # s: the window our criterion judges (the last half of the episode)
HIGH_HZ = 0.1  # Hz: 24 times the seafloor's 0.0042 Hz; the 400-300 bang-bang sits at ~0.05 Hz, its harmonics above
# (key, column label): the paper's quantities first, ours after
COLUMNS = (("control_mse", "control MSE (deg²)"), ("pitch_mse", "pitch MSE (deg²)"),
           ("altitude_mse", "altitude MSE (m²)"), ("control_mse_settled", "control MSE, last 300 s (deg²)"),
           ("control_tv_settled", "control total variation, last 300 s (deg)"),
           ("control_high_freq_settled", f"control power above {HIGH_HZ:g} Hz, last 300 s"))


def _replay_pitch(env, seed: int, stern_planes_rad) -> np.ndarray:
    """The pitch (rad) flown by ``stern_planes_rad`` (one per control step), open loop from the start of episode
    ``seed``, up to its end (a crash ends it early)."""
    env.reset(seed=seed)
    base = env.unwrapped
    pitch = []
    for u in stern_planes_rad:
        _, _, terminated, truncated, _ = env.step(base.to_normalised([u]))
        pitch.append(base.physics.euler()[1])
        if terminated or truncated:
            break
    return np.asarray(pitch)


def episode(env, policy, seed: int) -> dict:
    """Table 2's quantities for one episode of ``policy`` (see the module docstring)."""
    from auv_mujoco.train.evaluate import run_episode

    hist = run_episode(env, policy, seed)
    t = np.asarray(hist["t"], dtype=float)
    u = np.degrees(np.asarray(hist["action"], dtype=float)[:, 0])
    # The smooth signal a perfect follower flies is at the seafloor's passing frequency: the fit is held to half to
    # twice it, so a bang-bang signal is not "explained" by a sinusoid at its own switching frequency.
    x = np.asarray(hist["position"], dtype=float)[:, 0]
    forcing_hz = float(SEAFLOOR_K * abs(x[-1] - x[0]) / max(t[-1] - t[0], 1e-9) / (2 * np.pi))
    band = (0.5 * forcing_hz, 2.0 * forcing_hz)
    smooth, f = metrics.fit_sinusoid(t, u, band=band)
    smooth_pitch = np.degrees(_replay_pitch(env, seed, np.radians(smooth)))
    n = len(smooth_pitch)
    pitch = np.degrees(np.asarray(hist["euler"], dtype=float)[:n, 1])
    settled = t >= t[-1] - SETTLED_S
    shape = metrics.smoothness(t[settled], u[settled], cutoff_hz=HIGH_HZ)
    settled_fit, _ = metrics.fit_sinusoid(t[settled], u[settled], band=band)
    return dict(seed=seed, length=len(t), crash=bool(np.any(np.asarray(hist["signals"]["crash"]) > 0)),
                forcing_hz=forcing_hz, smooth_frequency_hz=f, smooth_mean_deg=float(smooth.mean()),
                smooth_amplitude_deg=float(np.sqrt(2.0) * np.std(smooth)),
                smooth_replay_steps=n, control_mse=float(np.mean((u - smooth) ** 2)),
                pitch_mse=float(np.mean((pitch - smooth_pitch) ** 2)),
                altitude_mse=float(np.mean(np.asarray(hist["signals"]["altitude_error"]) ** 2)),
                control_mse_settled=float(np.mean((u[settled] - settled_fit) ** 2)),
                control_tv_settled=shape["total_variation"],
                control_high_freq_settled=shape["high_freq_power_fraction"])


def measure(source: str, task: str, seed_start: int, episodes: int, json_path=None, task_kwargs=None) -> dict:
    """Table 2's quantities of ``source`` (a released folder, run directory or ``pid``) on ``episodes`` seeds from
    ``seed_start``: per episode and mean/std, written to ``json_path`` when given."""
    import gymnasium

    from auv_mujoco.train.envs import gym_id
    from auv_mujoco.train.policy import BASELINES, load_policy, source_task_kwargs

    trained = {} if source in BASELINES else source_task_kwargs(source)  # as `evaluate`: the run's task by default
    task_kwargs = dict(trained, **(task_kwargs or {})) or None
    env = gymnasium.make(gym_id(task), task_kwargs=task_kwargs)
    try:
        policy = load_policy(source, env, seed=seed_start)
        rows = [episode(env, policy, seed_start + k) for k in range(episodes)]
    finally:
        env.close()
    summary = {key: dict(mean=float(np.mean([r[key] for r in rows])), std=float(np.std([r[key] for r in rows])))
               for key, _ in COLUMNS}
    out = dict(policy=str(source), task=task, task_kwargs=task_kwargs, seed_start=seed_start, episodes=episodes,
               settled_s=SETTLED_S, high_freq_hz=HIGH_HZ, summary=summary, per_episode=rows)
    if json_path is not None:
        Path(json_path).write_text(json.dumps(out, indent=1))
    return out


def architecture_lines(per_trial: dict) -> list[dict]:
    """``{(arch, seed): measure() result}`` -> one line per architecture: mean ± std over seeds of the trials'
    means, and the median seed's value (seeds differ more than architectures)."""
    lines = []
    for arch in sorted({a for a, _ in per_trial}, key=lambda a: [int(x) for x in a.split("-")]):
        trials = [r for (a, _), r in sorted(per_trial.items()) if a == arch]
        line = dict(arch=arch, seeds=len(trials))
        for key, _ in COLUMNS:
            v = np.array([r["summary"][key]["mean"] for r in trials])
            line[key] = dict(mean=float(v.mean()), std=float(v.std()), median=float(np.median(v)), per_seed=v.tolist())
        lines.append(line)
    return lines


def total_variation_test(per_trial: dict, small: str = "64-64", large: str = "400-300") -> dict:
    """The paper's finding, larger networks oscillate more: a one-sided exact permutation test of the trials' mean
    settled-window total variation, ``large`` against ``small``. ``p``: the fraction of all relabellings of the
    trials into two groups of the same sizes whose difference is at least the observed one (p cannot fall below
    one over their number: 1/20 with 3 seeds each, 1/252 with 5)."""
    import itertools

    means = {a: [r["summary"]["control_tv_settled"]["mean"] for (aa, _), r in sorted(per_trial.items()) if aa == a]
             for a in (small, large)}
    pooled = means[small] + means[large]
    k = len(means[large])
    observed = float(np.mean(means[large]) - np.mean(means[small]))
    diffs = [np.mean([pooled[i] for i in idx]) - np.mean([pooled[i] for i in range(len(pooled)) if i not in idx])
             for idx in itertools.combinations(range(len(pooled)), k)]
    return dict(small=small, large=large, tv_small=means[small], tv_large=means[large], difference=observed,
                p_one_sided=float(np.mean([d >= observed - 1e-12 for d in diffs])), relabellings=len(diffs))


PUBLISHED = policies.folder()
TASK, SEED_START, EPISODES = "seafloor_following/fast", 100_000, 10


def measure_releases(out_json, releases=None, workers: int = 1, task: str = TASK, seed_start: int = SEED_START,
                     episodes: int = EPISODES, task_kwargs=None) -> dict:
    """Table 2 of every released paper-001 sweep trial (``paper001-ddpg-<arch>-s<seed>`` in ``releases``, default
    the published ones) and PID on the held-out seeds, each written beside its release
    (``table2_<start>_<n>.json``) and all into ``out_json``."""
    import re

    from auv_mujoco.experiments.common import run_all

    pattern = re.compile(r"paper001-ddpg-(\d+(?:-\d+)*)-s(\d+)$")
    folders = sorted(p for p in (releases or PUBLISHED.iterdir()) if pattern.match(Path(p).name))
    # beside each release in a clone (committed with it); from an installed package, under out_json's folder
    in_clone = (PUBLISHED.parents[1] / ".git").exists()

    def record(p):
        folder = Path(p) if in_clone or releases else Path(out_json).parent / "releases" / Path(p).name
        folder.mkdir(parents=True, exist_ok=True)
        return str(folder / f"table2_{seed_start}_{episodes}.json")

    same = dict(task=task, seed_start=seed_start, episodes=episodes, task_kwargs=task_kwargs)
    jobs = {Path(p).name: dict(same, source=str(p), json_path=record(p)) for p in folders}
    jobs["pid"] = dict(same, source="pid", json_path=None)
    results = run_all(measure, jobs, workers)
    per_trial = {}
    for name, r in results.items():
        m = pattern.match(name)
        if m:
            per_trial[(m.group(1), int(m.group(2)))] = r
    out = dict(task=task, seed_start=seed_start, episodes=episodes, task_kwargs=task_kwargs,
               trials={f"{a} seed {s}": dict(summary=r["summary"], policy=Path(r["policy"]).name)
                       for (a, s), r in sorted(per_trial.items())},
               lines=architecture_lines(per_trial), pid=results["pid"],
               oscillation_test=total_variation_test(per_trial))
    Path(out_json).write_text(json.dumps(out, indent=1))
    return out


def _ms(st, digits=3) -> str:
    return f"{st['mean']:.{digits}g} ± {st['std']:.2g} (median {st['median']:.{digits}g})"


def section(data: dict, paper_table: dict, paper_altitude: float) -> list[str]:
    """The page's Table 2 section (markdown lines) from :func:`measure_releases`' record ``data``."""
    head = ["architecture", "seeds"] + [name for _, name in COLUMNS] + ["paper: control MSE", "paper: pitch MSE",
                                                                      "paper: altitude MSE"]
    md = ["## Table 2, measured as the paper measures it", "",
          f"Each trial's released model on the held-out seeds {data['seed_start']}.."
          f"{data['seed_start'] + data['episodes'] - 1} (`{data['task']}`); per architecture the mean ± std over its "
          "seeds of the trials' means, and the median seed. The first three columns are the paper's quantities over "
          "the whole 600 s episode: the stern-plane signal against a sinusoid fitted to it (frequency solved for, "
          "within a factor 2 of the seafloor's passing frequency, 0.0042 Hz at cruise), the pitch flown against "
          "the pitch that sinusoid flies open loop from the same start, and the altitude error (units: deg², deg², "
          "m², as the paper's 8.6279 deg amplitude implies; the paper states none). The next three are ours, over "
          "the last 300 s (the settled window), which separate smooth policies: the control's residual to its own "
          f"fit, its total variation, and the fraction of its power above {HIGH_HZ:g} Hz. Stored in "
          "`paper001_table2.json` and beside each release (`table2_*.json`); `auv-mujoco reproduce paper001 "
          "--from-releases --docs docs/results` measures the published releases again and rewrites this section.",
          "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ln in data["lines"]:
        paper = paper_table.get(ln["arch"])
        cells = [ln["arch"], str(ln["seeds"])] + [_ms(ln[key]) for key, _ in COLUMNS]
        cells += [str(paper[0]), str(paper[1]), str(paper_altitude)] if paper else ["–", "–", "–"]
        md.append("| " + " | ".join(cells) + " |")
    pid = data["pid"]["summary"]
    md.append("| PID | | " + " | ".join(f"{pid[key]['mean']:.3g} ± {pid[key]['std']:.2g}" for key, _ in COLUMNS)
              + " | | | |")
    test = data["oscillation_test"]
    md += ["", f"**Do larger networks oscillate more?** Total variation over the settled window, trial means: "
           f"{test['large']} {', '.join(f'{v:.3g}' for v in test['tv_large'])} deg against {test['small']} "
           f"{', '.join(f'{v:.3g}' for v in test['tv_small'])} deg; difference of the means {test['difference']:.3g} "
           f"deg, one-sided exact permutation p = {test['p_one_sided']:.3g} over {test['relabellings']} "
           f"relabellings of the trials (the smallest p {len(test['tv_large'])} against {len(test['tv_small'])} "
           f"seeds can give is {1 / test['relabellings']:.2g})."]
    return md


def update_page(page: Path, data: dict, paper_table: dict, paper_altitude: float) -> None:
    """Replace (or add before ``## Figures``) the Table 2 section of the results page ``page``."""
    text = Path(page).read_text()
    new = "\n".join(section(data, paper_table, paper_altitude)) + "\n"
    title = "## Table 2, measured as the paper measures it"
    if title in text:
        head, rest = text.split(title, 1)
        tail = rest.split("\n## ", 1)
        text = head + new + ("\n## " + tail[1] if len(tail) > 1 else "")
    else:
        head, sep, tail = text.partition("## Figures")
        text = head + new + "\n" + sep + tail
    Path(page).write_text(text)
