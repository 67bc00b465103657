"""Comparison report files: ``summary.json``, ``summary.md`` and one PNG per signal (matplotlib Agg)."""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path

__all__ = ["write_report", "plot_comparison", "slug"]


def slug(text: str) -> str:
    """File-name-safe form of a signal specification."""
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_") or "signal"


def plot_comparison(path: Path, label: str, comparison, plateaus: Sequence, names: tuple[str, str]) -> Path:
    """Plot both signals (top) and their error with the plateau windows (bottom) into a PNG.

    Parameters
    ----------
    path : pathlib.Path
        Output file.
    label : str
        Signal name for the title.
    comparison : lambda_experiments.compare.SignalComparison
        Result to plot.
    plateaus : sequence of Plateau
        Shaded on both axes.
    names : (str, str)
        Legend names of a and b.

    Returns
    -------
    pathlib.Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6), constrained_layout=True)
    ax1.plot(comparison.t, comparison.a, label=names[0], lw=1.2)
    ax1.plot(comparison.t, comparison.b, label=names[1], lw=1.2, ls="--")
    ax1.set_title(label)
    ax1.legend(loc="best")
    ax1.grid(True, alpha=0.3)
    ax2.plot(comparison.t, comparison.error, color="C3", lw=1.0)
    ax2.set_ylabel(f"{names[1]} - {names[0]}")
    ax2.set_xlabel("t [s]")
    ax2.grid(True, alpha=0.3)
    for p in comparison.steady_state:
        for ax in (ax1, ax2):
            ax.axvspan(p.t_from, p.plateau.t_end, color="0.85", zorder=0)
        ax2.hlines(p.error, p.t_from, p.plateau.t_end, color="k", lw=2)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _markdown(summary: dict) -> str:
    lines = [
        "# Bag comparison",
        "",
        f"- a: `{summary['bags']['a']}` ({summary['names'][0]})",
        f"- b: `{summary['bags']['b']}` ({summary['names'][1]})",
        f"- time base: {summary['time']} time relative to each bag's start, "
        f"b shifted by {summary['shift_b_s']} s",
        f"- reference for plateaus: `{summary['reference'] or 'none'}`",
        f"- result: **{'within tolerances' if summary['within_tolerances'] else 'OUTSIDE tolerances'}**",
        "",
        "| signal (a = b) | samples | RMS | max deviation | at t [s] | mean error | max steady-state error"
        " | ok |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary["signals"]:
        ss = s["max_steady_state_error"]
        lines.append(
            f"| `{s['a']}` = `{s['b']}` | {s['samples']} | {s['rms']:.6g} | {s['max_deviation']:.6g} | "
            f"{s['t_max_deviation']:.3f} | {s['mean_error']:.6g} | {'-' if ss is None else f'{ss:.6g}'} | "
            f"{'yes' if s['within_tolerances'] else 'NO: ' + '; '.join(s['violations'])} |"
        )
    for s in summary["signals"]:
        if not s["steady_state"]:
            continue
        lines += [
            "",
            f"## Steady state: `{s['a']}`",
            "",
            "| plateau [s] | reference | mean a | mean b | error b - a |",
            "|---|---|---|---|---|",
        ]
        for p in s["steady_state"]:
            lines.append(
                f"| {p['t_start']:.2f} - {p['t_end']:.2f} | {p['value']:.6g} | {p['mean_a']:.6g} | "
                f"{p['mean_b']:.6g} | {p['error']:.6g} |"
            )
    plots = [s["plot"] for s in summary["signals"] if s.get("plot")]
    if plots:
        lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def write_report(out_dir: Path | str, summary: dict, comparisons: dict, plots: bool = True) -> dict:
    """Write ``summary.json``, ``summary.md`` and (optionally) PNGs into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Report folder (created).
    summary : dict
        JSON-ready summary (as built by :mod:`lambda_experiments.compare_cli`); each
        signal entry gets its ``plot`` file name.
    comparisons : dict of str to SignalComparison
        Keyed by the a-signal specification.
    plots : bool
        Write PNG plots.

    Returns
    -------
    dict
        Paths written: ``{"json": ..., "markdown": ..., "plots": [...]}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for s in summary["signals"]:
        if plots:
            name = f"{slug(s['a'])}.png"
            plot_comparison(out / name, f"{s['a']}  vs  {s['b']}", comparisons[s["a"]], (), summary["names"])
            s["plot"] = name
            written.append(out / name)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n")
    (out / "summary.md").write_text(_markdown(summary))
    return {"json": out / "summary.json", "markdown": out / "summary.md", "plots": written}
