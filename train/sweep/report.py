"""The sweep's table and plots, built only from the trials' ``result.json`` files (so the same for every backend).

``results.csv`` / ``results.md``: one row per trial (setting, seed, status, every evaluation metric: the mean over
the held-out episodes and ``*_std``, the error of a failed trial); ``summary.csv`` and the Markdown's first table:
per setting, mean, std (over seeds, ddof 1), min and max of each metric; ``plots/<metric>.png``: every seed's value
and the mean +- std per setting, for the sweep's report metrics.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from pathlib import Path

from auv_mujoco.train.rundir import atomic_write
from auv_mujoco.train.sweep.dirs import read_result, trial_dir

STATS = ("mean", "std", "min", "max")


def _trial_rows(sweep, sweep_dir: Path) -> tuple[list[dict], list[str]]:
    """One row per trial (file order) and every metric column that some trial reports."""
    rows, metric_cols = [], []
    for t in sweep.trials:
        res = read_result(trial_dir(sweep_dir, t.trial_id)) or dict(status="missing", metrics={}, error=None)
        metrics = res.get("metrics") or {}
        metric_cols += [k for k in metrics if k not in metric_cols]
        row = dict(trial_id=t.trial_id, setting=t.setting_label, seed=t.seed, status=res.get("status", "missing"),
                   timesteps=res.get("timesteps"), error=res.get("error") or "", metrics=metrics)
        row.update({k: t.spec["setting"].get(k, "") for k in sweep.varied})
        rows.append(row)
    return rows, metric_cols


def _number_text(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _episodes_text(n: int) -> str:
    return f"{n} episode" + ("" if n == 1 else "s")


def _stats(values) -> dict:
    n = len(values)
    if not n:
        return dict(n=0, mean=None, std=None, min=None, max=None)
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else None
    return dict(n=n, mean=mean, std=std, min=min(values), max=max(values))


def _mean_std_text(stats: dict | None) -> str:
    st = stats or _stats([])
    if st["mean"] is None:
        return ""
    return _number_text(st["mean"]) + ("" if st["std"] is None else f" ± {_number_text(st['std'])}")


def _per_setting(sweep, rows, metric_cols) -> list[dict]:
    """Per setting (file order): finished and failed seeds, the statistics and every seed's value of each metric."""
    out = []
    for label in dict.fromkeys(r["setting"] for r in rows):
        mine = [r for r in rows if r["setting"] == label]
        ok = [r for r in mine if r["status"] == "ok"]
        entry = dict(setting=label, seeds_ok=len(ok), failed=len(mine) - len(ok),
                     values={k: mine[0][k] for k in sweep.varied})
        entry["stats"] = {m: _stats([r["metrics"][m] for r in ok if isinstance(r["metrics"].get(m), (int, float))])
                          for m in metric_cols}
        entry["per_seed"] = {m: [(r["seed"], r["metrics"].get(m)) for r in ok] for m in metric_cols}
        out.append(entry)
    return out


def _write_csv(path: Path, header, lines) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(lines)
    atomic_write(path, buf.getvalue())


def _write_results_csv(path: Path, varied, rows, metric_cols) -> None:
    header = ["trial_id", "setting"] + varied + ["seed", "status", "timesteps"] + metric_cols + ["error"]
    _write_csv(path, header,
               [[r["trial_id"], r["setting"]] + [r[k] for k in varied] + [r["seed"], r["status"],
                _number_text(r["timesteps"])] + [repr(r["metrics"][m]) if m in r["metrics"] else ""
                                                 for m in metric_cols] + [r["error"]] for r in rows])


def _write_summary_csv(path: Path, varied, summary, metric_cols) -> None:
    header = ["setting"] + varied + ["seeds_ok", "failed"] + [f"{m}_{k}" for m in metric_cols for k in STATS]
    lines = []
    for s in summary:
        line = [s["setting"]] + [s["values"][k] for k in varied] + [s["seeds_ok"], s["failed"]]
        for m in metric_cols:
            line += ["" if s["stats"][m][k] is None else repr(s["stats"][m][k]) for k in STATS]
        lines.append(line)
    _write_csv(path, header, lines)


def _markdown_table(header, lines) -> str:
    esc = [[str(c).replace("|", "\\|") for c in line] for line in lines]
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] +
                     ["| " + " | ".join(line) + " |" for line in esc])


def _plot_metric(sweep, summary, metric: str, path: Path) -> None:
    """Every seed's value and the mean ± std per setting of ``metric``, as ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [s["setting"] for s in summary]
    seeds = sweep.spec["seeds"]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(labels) + 2), 4.0))
    any_value = False
    for i, s in enumerate(summary):
        pts = [(seed, v) for seed, v in s["per_seed"].get(metric, []) if isinstance(v, (int, float))]
        if not pts:
            continue
        any_value = True
        offs = [(seeds.index(seed) - (len(seeds) - 1) / 2) * 0.08 for seed, _ in pts]
        ax.scatter([i + o for o in offs], [v for _, v in pts], s=18, alpha=0.6, color="tab:blue",
                   label="seeds" if i == 0 else None, zorder=2)
        st = s["stats"][metric]
        ax.errorbar([i], [st["mean"]], yerr=[[st["std"] or 0.0], [st["std"] or 0.0]], fmt="s", color="k",
                    capsize=6, ms=6, label="mean ± std" if i == 0 else None, zorder=3)
    long_labels = max(map(len, labels or [""])) > 12
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=20 if long_labels else 0, ha="right" if long_labels else "center", fontsize=8)
    ax.set(ylabel=metric, xlim=(-0.6, len(labels) - 0.4))
    ax.set_title(f"{sweep.name}\n{metric} per setting ({len(seeds)} seeds)", fontsize=10)
    if not any_value:
        ax.text(0.5, 0.5, "no finished trial reports this metric", transform=ax.transAxes, ha="center")
    else:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write_plots(sweep, summary, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{metric}.png" for metric in sweep.report_metrics()]
    for metric, path in zip(sweep.report_metrics(), paths):
        _plot_metric(sweep, summary, metric, path)
    return paths


def _results_markdown(sweep, rows, summary, failed, plot_paths) -> str:
    rep, spec, t0 = sweep.report_metrics(), sweep.spec, sweep.trials[0].spec
    md = [f"# Sweep `{sweep.name}`" + (" (--quick)" if sweep.quick else ""), "",
          f"Task `{spec['task']}`, {spec['algo']}, configuration `{spec['config']}`"
          + (f", set {', '.join(t0['overrides'])}" if t0["overrides"] else "") + f"; {t0['timesteps']} steps per "
          f"trial; evaluation: {_episodes_text(spec['evaluation']['episodes'])} from seed "
          f"{spec['evaluation']['seed_start']}; "
          f"seeds {', '.join(map(str, spec['seeds']))}. {len(rows) - len(failed)}/{len(rows)} trials finished, "
          f"{len(failed)} failed. Ranked by `{sweep.metric}` ({sweep.mode}).", "",
          "## Per setting (mean ± std over seeds)", ""]
    lines = [[s["setting"], f"{s['seeds_ok']}/{s['seeds_ok'] + s['failed']}"]
             + [_mean_std_text(s["stats"].get(m)) for m in rep] for s in summary]
    md += [_markdown_table(["setting", "seeds"] + rep, lines), "", "## Trials", ""]
    lines = [[r["trial_id"], str(r["seed"]), r["status"]] + [_number_text(r["metrics"].get(m)) for m in rep]
             + [r["error"]] for r in rows]
    md += [_markdown_table(["trial", "seed", "status"] + rep + ["error"], lines), "",
           "All metrics: `results.csv` (per trial), `summary.csv` (per setting).", ""]
    md += [f"![{p.stem}](plots/{p.name})" for p in plot_paths] + [""]
    return "\n".join(md)


def build(sweep, sweep_dir) -> dict:
    """Write results.csv, results.md, summary.csv and plots/; return the rows, summary and paths."""
    sweep_dir = Path(sweep_dir)
    rows, metric_cols = _trial_rows(sweep, sweep_dir)
    summary = _per_setting(sweep, rows, metric_cols)
    varied = list(sweep.varied)
    _write_results_csv(sweep_dir / "results.csv", varied, rows, metric_cols)
    _write_summary_csv(sweep_dir / "summary.csv", varied, summary, metric_cols)
    plot_paths = _write_plots(sweep, summary, sweep_dir / "plots")
    failed = [r for r in rows if r["status"] != "ok"]
    atomic_write(sweep_dir / "results.md", _results_markdown(sweep, rows, summary, failed, plot_paths))
    return dict(sweep=sweep, rows=rows, summary=summary, metric_columns=metric_cols, failed=failed,
                csv=sweep_dir / "results.csv", md=sweep_dir / "results.md", summary_csv=sweep_dir / "summary.csv",
                plots=plot_paths)


def print_summary(report: dict) -> None:
    """The per-setting table, the failed trials and the files written, on the terminal."""
    from rich.console import Console
    from rich.table import Table

    sweep = report["sweep"]
    rep = sweep.report_metrics()
    t = Table(title=f"sweep {sweep.name}: mean ± std over seeds")
    for col in ["setting", "seeds"] + rep:
        t.add_column(col, justify="left" if col == "setting" else "right")
    for s in report["summary"]:
        t.add_row(s["setting"], f"{s['seeds_ok']}/{s['seeds_ok'] + s['failed']}",
                  *[_mean_std_text(s["stats"].get(m)) for m in rep])
    console = Console(width=None if sys.stdout.isatty() else 160)
    console.print(t)
    for r in report["failed"]:
        console.print(f"[red]failed[/red] {r['trial_id']}: {r['error']}")
    print(f"{len(report['rows']) - len(report['failed'])}/{len(report['rows'])} trials finished "
          f"({report.get('ran', 0)} run, {report.get('skipped', 0)} skipped)")
    for key in ("csv", "md", "summary_csv"):
        print(f"wrote {report[key]}")
    for p in report["plots"]:
        print(f"wrote {p}")
