"""Experiment reports: per-step λ figures, steady-state errors, emission peaks and Figs. 7.1-7.9.

The report is computed from the recorded bag alone (so a test-bed bag and a simulated one are
treated the same), optionally against an ICE-only baseline run of the same profile:

* steps are the changes of the water-brake set-point; for each, over the window from the step to
  the next one (at most ``window_s``): the minimum λ, the λ deficit ∫ max(0, λ_ref − λ) dt, the
  peak |command|, the NOx and opacity peaks.  λ_ref is the controlled run's ``/lambda/reference``
  held per plateau from each run's own set-point steps (both runs' deficits against the same
  values, blind to the log-time offset between two recordings); the deficit reduction against the
  baseline is given for load increases (on a reduction λ rises: lean, no emission concern);
* per plateau of the set-point, the settled N_tc and p_im and — when the static model of
  :mod:`lambda_model.static` is available — their errors against it;
* PNG plots equivalent to the thesis' Figs. 7.1 (torques of ICE, EM and brake), 7.2/7.7 (λ virtual
  vs simulated in-cylinder, command), 7.3/7.8 (p_im, N_tc) and 7.4/7.6/7.9 (opacity and NOx,
  physical λ), each overlaid with the baseline when one is given.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from lambda_common import contract as c
from lambda_experiments import compare, series

__all__ = ["SIGNALS", "RunSeries", "StepFigures", "load_run", "step_figures", "summarise", "write_report"]

_JS = c.JOINT_STATES.name

#: Signals of a report: key -> (topic[:field], unit, label).
SIGNALS: dict[str, tuple[str, str, str]] = {
    "brake_setpoint": (c.WATERBRAKE_TORQUE_SETPOINT.name, "N·m", "brake set-point"),
    "brake_torque": (c.WATERBRAKE_TORQUE.name, "N·m", "brake torque"),
    "engine_torque": (f"{_JS}:effort[{c.JOINT_ENGINE}]", "N·m", "ICE torque"),
    "em_torque": (f"{_JS}:effort[{c.JOINT_ELECTRIC_MOTOR}]", "N·m", "EM torque"),
    "N_e": (f"{_JS}:velocity[{c.JOINT_ENGINE}]", "rad/s", "engine speed N_e"),
    "N_tc": (f"{_JS}:velocity[{c.JOINT_TURBOCHARGER}]", "rad/s", "turbocharger speed N_tc"),
    "p_im": (c.INTAKE_PRESSURE.name, "Pa", "intake-manifold pressure p_im"),
    "command": (c.EM_COMMAND.name, "V", "EM inverter command"),
    "lambda_virtual": (c.LAMBDA_VIRTUAL.name, "1", "λ virtual sensor"),
    "lambda_cyl": (c.SIM_LAMBDA_CYLINDER.name, "1", "λ in-cylinder (simulated)"),
    "lambda_physical": (c.EXHAUST_LAMBDA.name, "1", "λ physical sensor"),
    "lambda_ref": (c.LAMBDA_REFERENCE.name, "1", "λ_ref"),
    "nox": (c.EXHAUST_NOX.name, "ppm", "NOx"),
    "opacity": (c.EXHAUST_OPACITY.name, "%", "opacity"),
}


@dataclass
class RunSeries:
    """The report signals of one run, in seconds from its first test-bed (joint-state) sample.

    Parameters
    ----------
    t : dict of str to numpy.ndarray
        Sample times per signal key [s].
    y : dict of str to numpy.ndarray
        Values per signal key (units of :data:`SIGNALS`).
    """

    t: dict
    y: dict

    def has(self, key: str) -> bool:
        """Return True if the run has samples of ``key``."""
        return key in self.y and self.y[key].size > 1

    def on(self, key: str, grid: np.ndarray, method: str = "linear") -> np.ndarray:
        """Return ``key`` resampled onto ``grid`` [s]."""
        return compare.resample(self.t[key], self.y[key], grid, method)


def load_run(bag: Path | str) -> RunSeries:
    """Read every report signal present in a bag.

    Parameters
    ----------
    bag : path-like
        rosbag2 bag directory.

    Returns
    -------
    RunSeries
    """
    from lambda_experiments import bag_reader

    present = set(bag_reader.bag_info(bag).topics)
    wanted = {k: spec for k, (spec, _, _) in SIGNALS.items() if spec.partition(":")[0] in present}
    raw = series.read_series(bag, list(wanted.values())) if wanted else {}
    # time origin: the first test-bed sample (the plant's first period in simulation), so runs of
    # one profile line up; messages logged before the simulated clock started (at time 0) do not
    # shift it
    origin = raw.get(SIGNALS["N_e"][0]) if "N_e" in wanted else None
    if origin is not None and origin.t_ns.size:
        t0 = int(origin.t_ns[0])
    else:
        starts = [s.t_ns[0] for s in raw.values() if s.t_ns.size]
        t0 = min(starts) if starts else 0
    t, y = {}, {}
    for key, spec in wanted.items():
        s = raw[spec]
        finite = np.isfinite(s.y)
        t[key] = (s.t_ns[finite] - t0) * 1e-9
        y[key] = s.y[finite]
    return RunSeries(t, y)


@dataclass
class StepFigures:
    """Figures of one load step (thesis Ch. 7 quantities).

    Parameters
    ----------
    t_step : float
        Time of the set-point change [s].
    torque_from, torque_to : float
        Set-point before and after [N·m].
    window_s : float
        Length of the evaluation window [s].
    lambda_source : str
        Signal key the λ figures use (``lambda_cyl`` in simulation, else virtual or physical).
    lambda_min : float
        Minimum λ in the window.
    lambda_deficit : float
        ∫ max(0, λ_ref − λ) dt over the window [s].
    command_peak_v : float
        Peak |EM command| in the window [V] (NaN without a command topic).
    nox_peak_ppm, opacity_peak_pct : float
        Emission peaks in the window (NaN without analysers).
    """

    t_step: float
    torque_from: float
    torque_to: float
    window_s: float
    lambda_source: str
    lambda_min: float
    lambda_deficit: float
    command_peak_v: float
    nox_peak_ppm: float
    opacity_peak_pct: float


def _lambda_key(run: RunSeries) -> str:
    for key in ("lambda_cyl", "lambda_virtual", "lambda_physical"):
        if run.has(key):
            return key
    raise ValueError("the run has no λ signal (in-cylinder, virtual or physical)")


def _peak(run: RunSeries, key: str, t0: float, t1: float, absolute: bool = False) -> float:
    if not run.has(key):
        return math.nan
    m = (run.t[key] >= t0) & (run.t[key] <= t1)
    if not m.any():
        return math.nan
    v = np.abs(run.y[key][m]) if absolute else run.y[key][m]
    return float(v.max())


def step_times(run: RunSeries, min_change_nm: float = 20.0) -> list[tuple[float, float, float]]:
    """Return ``(t, torque_from, torque_to)`` of every set-point step of at least ``min_change_nm``."""
    if not run.has("brake_setpoint"):
        return []
    t, y = run.t["brake_setpoint"], run.y["brake_setpoint"]
    out = []
    i = 0
    for j in range(1, y.size):
        if abs(y[j] - y[i]) >= min_change_nm:
            out.append((float(t[j]), float(y[i]), float(y[j])))
            i = j
        elif abs(y[j] - y[j - 1]) < 1e-9:
            i = j
    return out


def step_figures(
    run: RunSeries, window_s: float = 10.0, lambda_ref: float | None = None, dt: float = 0.01
) -> list[StepFigures]:
    """Compute the per-step figures of a run.

    Parameters
    ----------
    run : RunSeries
    window_s : float
        Longest evaluation window after each step [s] (cut at the next step).
    lambda_ref : float, optional
        Constant λ_ref when the run has no ``/lambda/reference`` topic; default: the new steady
        state, λ settled over the last 20 % of the plateau after the step (with the EM back at
        rest that is the map value λ_ref(T_demand, N_e) of Sec. 6.3).
    dt : float
        Integration grid [s].

    Returns
    -------
    list of StepFigures
    """
    key = _lambda_key(run)
    steps = step_times(run)
    out = []
    for k, (ts, tf, tt) in enumerate(steps):
        t_end = min(ts + window_s, steps[k + 1][0] if k + 1 < len(steps) else math.inf)
        t_end = min(t_end, float(run.t[key][-1]))
        grid = np.arange(ts, t_end, dt)
        if grid.size < 2:
            continue
        lam = run.on(key, grid)
        if run.has("lambda_ref"):
            ref = run.on("lambda_ref", grid, "hold")
        elif lambda_ref is not None:
            ref = np.full_like(grid, lambda_ref)
        else:  # the new steady state: λ settled over the last 20 % of the plateau after the step
            t_next = steps[k + 1][0] if k + 1 < len(steps) else float(run.t[key][-1])
            settled = (run.t[key] >= t_next - 0.2 * (t_next - ts)) & (run.t[key] < t_next)
            ref = np.full_like(grid, float(run.y[key][settled].mean()) if settled.any() else lam[-1])
        deficit = float(np.trapezoid(np.maximum(0.0, ref - lam), grid))
        out.append(
            StepFigures(
                ts,
                tf,
                tt,
                float(grid[-1] - grid[0]),
                key,
                float(lam.min()),
                deficit,
                _peak(run, "command", ts, t_end, absolute=True),
                _peak(run, "nox", ts, t_end),
                _peak(run, "opacity", ts, t_end + 10.0),
            )
        )
    return out


_STATIC_MODEL = []


def _static_prediction(N_e: float, M: float):
    """Return (N_tc [rad/s], p_im [Pa]) of the static model at (N_e [rad/s], brake torque [N·m]).

    The static model is Ch. 4's with the nominal CAT 3176B parameters; None where it has no solution.
    """
    try:
        from lambda_model.parameters import load_parameters
        from lambda_model.static import StaticModel

        if not _STATIC_MODEL:
            _STATIC_MODEL.append(StaticModel(load_parameters()))
        op = _STATIC_MODEL[0].solve(N_e * 60.0 / (2.0 * math.pi), M_req=M)
        return float(op.N_tc), float(op.p_im)
    except Exception:  # outside the model's range: the report shows no error for that plateau
        return None


def plateau_states(run: RunSeries, use_static_model: bool = True) -> list[dict]:
    """Settled N_tc, p_im (and their static-model errors) per set-point plateau."""
    if not run.has("brake_setpoint"):
        return []
    grid = np.arange(0.0, float(run.t["brake_setpoint"][-1]), 0.05)
    sp = run.on("brake_setpoint", grid, "hold")
    rows = []
    for p in compare.find_plateaus(grid, sp, tol=1.0, min_duration_s=5.0):
        t_from = p.t_end - 0.3 * (p.t_end - p.t_start)
        row = {"t_start": p.t_start, "t_end": p.t_end, "brake_setpoint_Nm": p.value}
        for key in ("N_tc", "p_im", "N_e"):
            if run.has(key):
                m = (run.t[key] >= t_from) & (run.t[key] < p.t_end)
                row[key] = float(run.y[key][m].mean()) if m.any() else math.nan
        if use_static_model and all(k in row for k in ("N_e", "N_tc", "p_im")):
            pred = _static_prediction(row["N_e"], p.value)
            if pred is not None:
                row["N_tc_static"], row["p_im_static"] = pred
                row["N_tc_error"] = row["N_tc"] - pred[0]
                row["p_im_error"] = row["p_im"] - pred[1]
        rows.append(row)
    return rows


def _reference_on_steps_of(run: RunSeries, other: RunSeries) -> tuple[np.ndarray, np.ndarray]:
    """Return the λ_ref of ``run`` re-timed to the set-point steps of ``other`` (the same profile).

    Each plateau's value (median of ``run``'s λ_ref from 0.5 s after its step to the next one) is
    held from ``other``'s own step.  The two recordings log the same step tens of ms apart (log
    time on a loaded machine); λ_ref copied with ``run``'s times would charge that offset to the
    other run's deficit.  Falls back to the copy when the step sequences differ.
    """
    t_ref, y_ref = run.t["lambda_ref"], run.y["lambda_ref"]
    mine, theirs = step_times(run), step_times(other)
    same = len(mine) == len(theirs) and all(abs(a[2] - b[2]) < 1e-6 for a, b in zip(mine, theirs, strict=False))
    if not mine or not same:
        return t_ref, y_ref
    edges = [-math.inf] + [s[0] for s in mine] + [math.inf]
    values = []
    for k in range(len(edges) - 1):
        lo = edges[k] + (0.5 if k else 0.0)
        m = (t_ref >= lo) & (t_ref < edges[k + 1])
        values.append(float(np.median(y_ref[m])) if m.any() else math.nan)
    if not all(math.isfinite(v) for v in values):
        return t_ref, y_ref
    t0 = min(float(np.min(v)) for v in other.t.values() if len(v))
    return np.array([t0] + [s[0] for s in theirs]), np.array(values)


def summarise(run: RunSeries, baseline: RunSeries | None = None, window_s: float = 10.0) -> dict:
    """Summary of a run (and its ICE-only baseline) as a JSON-ready dict.

    The λ deficits of both runs are taken against the controlled run's λ_ref held per plateau from
    each run's own set-point steps (:func:`_reference_on_steps_of`), so that the log-time jitter of
    the recordings does not enter the comparison.
    """
    recorded = run  # its lambda_ref as logged
    if run.has("lambda_ref"):
        t_ref, y_ref = _reference_on_steps_of(recorded, run)
        run = RunSeries({**run.t, "lambda_ref": t_ref}, {**run.y, "lambda_ref": y_ref})
    steps = step_figures(run, window_s)
    out = {
        "lambda_source": steps[0].lambda_source if steps else None,
        "window_s": window_s,
        "steps": [asdict(s) for s in steps],
        "plateaus": plateau_states(run),
        "command_peak_v": _peak(run, "command", -math.inf, math.inf, absolute=True),
        "nox_peak_ppm": _peak(run, "nox", -math.inf, math.inf),
        "opacity_peak_pct": _peak(run, "opacity", -math.inf, math.inf),
    }
    if baseline is not None:
        if recorded.has("lambda_ref"):
            # one λ_ref for both runs (the same profile): the controlled run's, on the baseline's steps
            t_ref, y_ref = _reference_on_steps_of(recorded, baseline)
            baseline = RunSeries({**baseline.t, "lambda_ref": t_ref}, {**baseline.y, "lambda_ref": y_ref})
        bsteps = step_figures(baseline, window_s)
        out["baseline_steps"] = [asdict(s) for s in bsteps]
        cmp_rows = []
        for s, b in zip(steps, bsteps, strict=False):
            cmp_rows.append(
                {
                    "t_step": s.t_step,
                    "torque_from": s.torque_from,
                    "torque_to": s.torque_to,
                    "lambda_min": s.lambda_min,
                    "lambda_min_baseline": b.lambda_min,
                    "lambda_deficit": s.lambda_deficit,
                    "lambda_deficit_baseline": b.lambda_deficit,
                    # load increases only: there lambda dips and the EM assist is for that dip.  On a
                    # reduction lambda rises; its "deficit" is only its lag behind the new, higher
                    # lambda_ref (lean, no emission concern) and small against the jitter of the runs
                    "deficit_reduction_pct": (
                        100.0 * (1.0 - s.lambda_deficit / b.lambda_deficit)
                        if b.lambda_deficit > 0 and s.torque_to > s.torque_from
                        else math.nan
                    ),
                    "nox_peak_ppm": s.nox_peak_ppm,
                    "nox_peak_ppm_baseline": b.nox_peak_ppm,
                }
            )
        out["versus_baseline"] = cmp_rows
    from lambda_experiments import assist_figures  # issue 18: the assist's reach, speed and energy per step

    out["assist"] = assist_figures.per_step(
        run, baseline, out["steps"], out.get("versus_baseline"), window_s, out.get("baseline_steps")
    )
    return out


def _fmt(v, nd=3) -> str:
    if isinstance(v, float):
        return "–" if not math.isfinite(v) else f"{v:.{nd}f}"
    return str(v)


def _markdown(title: str, summary: Mapping, plots: list[str], meta: Mapping) -> str:
    lines = [f"# {title}", ""]
    for k, v in meta.items():
        lines.append(f"- **{k}**: {v}")
    lines += ["", f"## Load steps (window {summary['window_s']} s, λ from `{summary['lambda_source']}`)", ""]
    lines.append(
        "| t [s] | step [N·m] | λ min | ∫ λ deficit [s] | command peak [V] | NOx peak [ppm] | opacity peak [%] |"
    )
    lines.append("|---|---|---|---|---|---|---|")
    for s in summary["steps"]:
        lines.append(
            f"| {s['t_step']:.1f} | {s['torque_from']:.0f} → {s['torque_to']:.0f} | {_fmt(s['lambda_min'])} | "
            f"{_fmt(s['lambda_deficit'], 4)} | {_fmt(s['command_peak_v'], 4)} | {_fmt(s['nox_peak_ppm'], 0)} | "
            f"{_fmt(s['opacity_peak_pct'], 1)} |"
        )
    if "versus_baseline" in summary:
        lines += ["", "## Against the ICE-only baseline", ""]
        lines.append(
            "| step [N·m] | λ min | λ min (ICE only) | ∫ deficit | ∫ deficit (ICE only) | reduction [%] |"
        )
        lines.append("|---|---|---|---|---|---|")
        for r in summary["versus_baseline"]:
            lines.append(
                f"| {r['torque_from']:.0f} → {r['torque_to']:.0f} | {_fmt(r['lambda_min'])} | "
                f"{_fmt(r['lambda_min_baseline'])} | {_fmt(r['lambda_deficit'], 4)} | "
                f"{_fmt(r['lambda_deficit_baseline'], 4)} | {_fmt(r['deficit_reduction_pct'], 1)} |"
            )
        lines += [
            "",
            "Reduction for load increases only: on a load reduction λ rises, and its ∫ deficit is only its "
            "lag behind the new, higher λ_ref (lean: no emission concern). λ_ref is the controlled run's, "
            "held per plateau from each run's own set-point steps.",
        ]
    if summary.get("assist"):
        from lambda_experiments import assist_figures

        lines += assist_figures.markdown_lines(summary["assist"], summary.get("g_elm_step_times"))
    if summary["plateaus"]:
        lines += ["", "## Plateaus (settled last 30 %)", ""]
        lines.append(
            "| set-point [N·m] | N_tc [rpm] | p_im [bar] | N_tc − static [rpm] | p_im − static [bar] |"
        )
        lines.append("|---|---|---|---|---|")
        rpm = 60.0 / (2.0 * math.pi)
        for p in summary["plateaus"]:
            lines.append(
                f"| {p['brake_setpoint_Nm']:.0f} | {_fmt(p.get('N_tc', math.nan) * rpm, 0)} | "
                f"{_fmt(p.get('p_im', math.nan) * 1e-5)} | {_fmt(p.get('N_tc_error', math.nan) * rpm, 0)} | "
                f"{_fmt(p.get('p_im_error', math.nan) * 1e-5, 4)} |"
            )
    from lambda_experiments import sensor_report

    lines += sensor_report.markdown(summary)
    lines += ["", "## Figures", ""]
    lines += [f"![{Path(p).stem}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def _plot(path: Path, panels: list, run: RunSeries, baseline: RunSeries | None, title: str) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [[k for k in keys if run.has(k)] for keys, _ in panels], [ylabel for _, ylabel in panels]
    keys_per_panel, ylabels = panels
    if not any(keys_per_panel):
        return False
    n = len(keys_per_panel)
    fig, axes = plt.subplots(n, 1, figsize=(9, 2.8 * n), sharex=True, squeeze=False)
    for ax, keys, ylabel in zip(axes[:, 0], keys_per_panel, ylabels, strict=True):
        for key in keys:
            scale = 60 / (2 * math.pi) if key in ("N_tc", "N_e") else (1e-5 if key == "p_im" else 1.0)
            ax.plot(run.t[key], run.y[key] * scale, label=SIGNALS[key][2], lw=1.0)
            if baseline is not None and baseline.has(key) and key not in ("brake_setpoint",):
                ax.plot(
                    baseline.t[key],
                    baseline.y[key] * scale,
                    "--",
                    lw=0.8,
                    alpha=0.8,
                    label=f"{SIGNALS[key][2]} (ICE only)",
                )
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if keys:
            ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


#: Figure files and their panels: (keys, y label) per panel.
FIGURES = {
    "fig_torques.png": (
        "Torques of ICE, EM and brake (Fig. 7.1)",
        [(["brake_setpoint", "brake_torque", "engine_torque", "em_torque"], "torque [N·m]")],
    ),
    "fig_lambda_command.png": (
        "λ virtual vs simulated, controller command (Figs. 7.2, 7.7)",
        [(["lambda_virtual", "lambda_cyl", "lambda_ref"], "λ [-]"), (["command"], "command [V]")],
    ),
    "fig_pim_ntc.png": (
        "Intake pressure and turbocharger speed (Figs. 7.3, 7.8)",
        [(["p_im"], "p_im [bar]"), (["N_tc"], "N_tc [rpm]")],
    ),
    "fig_emissions_lambda.png": (
        "Opacity and NOx; physical λ (Figs. 7.4, 7.6, 7.9)",
        [(["nox"], "NOx [ppm]"), (["opacity"], "opacity [%]"), (["lambda_physical"], "λ physical [-]")],
    ),
}


def write_report(
    out_dir: Path | str,
    bag: Path | str,
    baseline_bag: Path | str | None = None,
    title: str = "Experiment report",
    meta: Mapping | None = None,
    window_s: float = 10.0,
) -> dict:
    """Write ``summary.json``, ``summary.md`` and the PNG figures of a run.

    Parameters
    ----------
    out_dir : path-like
        Report folder (created).
    bag : path-like
        The run's bag.
    baseline_bag : path-like, optional
        The ICE-only baseline run of the same profile.
    title : str
        Report title.
    meta : mapping, optional
        Extra lines for the report head (experiment file, controller, seed, ...).
    window_s : float
        Evaluation window after each step [s].

    Returns
    -------
    dict
        The summary, with ``figures`` (file names written).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from lambda_experiments import sensor_report

    run = load_run(bag)
    base = load_run(baseline_bag) if baseline_bag is not None else None
    if not sensor_report.has_reference(run):  # no EM commanded: steps against each plateau's own λ
        run = sensor_report.without_reference(run)
    summary = summarise(run, base, window_s)
    try:  # the EM's own 10 %/63 % times for the assist section (needs the plant's parameters)
        from lambda_experiments.assist_figures import g_elm_step_times

        summary["g_elm_step_times"] = list(g_elm_step_times())
    except Exception:  # the report without that sentence
        pass
    sensor_report.extend_summary(summary, run, out, dict(meta or {}), window_s)
    plots = []
    for name, (fig_title, panels) in FIGURES.items():
        if _plot(out / name, panels, run, base, fig_title):
            plots.append(name)
    summary["figures"] = plots
    summary["bag"] = str(bag)
    if baseline_bag is not None:
        summary["baseline_bag"] = str(baseline_bag)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float, allow_nan=True) + "\n")
    (out / "summary.md").write_text(_markdown(title, summary, plots, dict(meta or {})))
    return summary
