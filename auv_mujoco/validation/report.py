"""The validation table on a terminal (rich) and as a figure (matplotlib): what ``auv-mujoco validate`` shows."""

from __future__ import annotations


def _num(x: float) -> str:
    return f"{x:.4g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def print_table(table: dict) -> None:
    """One table per form, one row per quantity: ours, the reference's, the error against its tolerance."""
    from rich.console import Console
    from rich.table import Table

    console = Console()
    if not console.is_terminal:  # a log or a pipe: wide enough that no cell wraps
        console = Console(width=150)
    options = f", reference options {table['reference_options']}" if table["reference_options"] else ""
    for form in dict.fromkeys(r["form"] for r in table["rows"]):
        t = Table(title=f"{table['vehicle']}, {form} form, against {table['reference']}{options}")
        for col in ("manoeuvre", "quantity", "unit", "ours", "reference", "error", "tolerance", "pass"):
            t.add_column(col, justify="left" if col in ("manoeuvre", "quantity", "unit") else "right")
        for r in (r for r in table["rows"] if r["form"] == form):
            rel = r["error_kind"] == "rel"
            err = (f"{100 * r['error']:+.3f} %" if abs(r["error"]) >= 1e-5 else f"{100 * r['error']:+.1e} %") if rel \
                else f"{r['error']:+.3g}"
            tol = f"{100 * r['tolerance']:.3g} %" if rel else f"{r['tolerance']:.3g}"
            t.add_row(r["manoeuvre"], r["quantity"], r["unit"], _num(r["ours"]), _num(r["reference"]), err, tol,
                      "[green]pass[/green]" if r["passed"] else "[red]FAIL[/red]")
        console.print(t)
    for name in table["skipped_forms"]:
        console.print(f"form '{name}' skipped: this tree's load_model does not take its keywords")
    failed = sum(not r["passed"] for r in table["rows"])
    console.print(f"{len(table['rows']) - failed} of {len(table['rows'])} rows pass"
                  + (f", {failed} FAIL" if failed else ""))


def plot_table(table: dict, path: str) -> None:
    """Turning tracks, zig-zag headings, pull-out yaw rates and plane-step pitch: ours solid, reference dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    panels = {"turning_circle": (axes[0, 0], "y", "x", "east (m)", "north (m)", "turning circles"),
              "zigzag": (axes[0, 1], "t", "psi_deg", "time (s)", "heading (deg)", "zig-zag"),
              "pull_out": (axes[1, 0], "t", "r_deg_s", "time (s)", "yaw rate (deg/s)", "pull-out"),
              "plane_step": (axes[1, 1], "t", "theta_deg", "time (s)", "pitch, bow up (deg)", "stern-plane step")}
    for i, (name, tr) in enumerate(table["traces"].items()):
        ax, xk, yk, *_ = panels[tr["kind"]]
        colour = f"C{i % 10}"
        ax.plot(tr["ours"][xk], tr["ours"][yk], "-", color=colour, label=f"{name} (ours)")
        ax.plot(tr["reference"][xk], tr["reference"][yk], "--", color=colour, lw=2.5, alpha=0.5)
    for ax, _, _, xl, yl, title in panels.values():
        ax.set(xlabel=xl, ylabel=yl, title=f"{title}: ours solid, reference dashed")
        if ax.lines:
            ax.legend(fontsize=7)
    axes[0, 0].set_aspect("equal", adjustable="datalim")
    failed = sum(not r["passed"] for r in table["rows"])
    fig.suptitle(f"auv-mujoco validate {table['vehicle']}: {len(table['rows']) - failed}/{len(table['rows'])} "
                 "rows pass")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
