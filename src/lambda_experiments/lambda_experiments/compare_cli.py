"""``compare``: two bags -> time-aligned series, plateau steady-state errors, max deviation, RMS, plots.

Usage::

    compare BAG_A BAG_B --signal SPEC[=SPEC_B] [--signal ...] [--reference SPEC]
            [--tol [SPEC:]METRIC=VALUE ...] [--out DIR] [--dt S] [--shift-b S]
            [--time log|header] [--interp linear|hold] [--plateau-tol X]
            [--plateau-min-s S] [--settle-fraction F] [--names A,B] [--no-plots]

``SPEC`` is ``/topic[:field]`` (see :mod:`lambda_experiments.series`), e.g.
``/testbed/joint_states:velocity[engine]``; ``SPEC=SPEC_B`` compares a signal
of bag A with a differently named one of bag B.  Times are relative to each
bag's start (``--shift-b`` moves B).  The error is B - A.  Plateaus come from
the reference signal of bag A (default: the water-brake torque set-point if
recorded).  Tolerance metrics: ``rms``, ``max`` (max |deviation|), ``ss``
(max |steady-state error| over the plateaus); without ``SPEC:`` a tolerance
applies to every signal.

Exit status: 0 every metric within its tolerance, 1 some metric outside,
2 usage or I/O error (message on stderr).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from lambda_common import contract
from lambda_experiments import bag_reader
from lambda_experiments.compare import compare_signals, find_plateaus, resample
from lambda_experiments.series import parse_signal, read_series

__all__ = ["main", "run_compare", "parse_tolerances"]

METRICS = {"rms": "rms", "max": "max_deviation", "ss": "max_steady_state_error"}


class UsageError(Exception):
    """A command-line or input problem (exit status 2)."""


def parse_tolerances(items: list[str]) -> dict[str | None, dict[str, float]]:
    """Parse ``[SPEC:]METRIC=VALUE`` items into ``{spec or None: {metric: value}}``.

    Parameters
    ----------
    items : list of str
        Command-line values of ``--tol``.

    Returns
    -------
    dict
        ``None`` holds the tolerances for every signal.
    """
    out: dict[str | None, dict[str, float]] = {}
    for item in items:
        head, sep, value = item.rpartition("=")
        if not sep:
            raise UsageError(f"--tol {item!r}: expected [SPEC:]METRIC=VALUE")
        spec, _, metric = head.rpartition(":") if head.startswith("/") else ("", "", head)
        if metric not in METRICS:
            raise UsageError(f"--tol {item!r}: metric must be one of {sorted(METRICS)}")
        try:
            limit = float(value)
        except ValueError:
            raise UsageError(f"--tol {item!r}: {value!r} is not a number") from None
        if not limit >= 0:
            raise UsageError(f"--tol {item!r}: tolerance must be >= 0")
        out.setdefault(spec or None, {})[metric] = limit
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="compare",
        description="Compare signals of two bags (e.g. a test-bed run and its simulated twin).",
        epilog="exit status: 0 within tolerances, 1 outside, 2 usage or I/O error",
    )
    p.add_argument("bag_a", type=Path, help="bag A (e.g. the test-bed run)")
    p.add_argument("bag_b", type=Path, help="bag B (e.g. the simulation)")
    p.add_argument("--signal", "-s", action="append", required=True, metavar="SPEC[=SPEC_B]")
    p.add_argument("--reference", metavar="SPEC", help="plateau reference in bag A ('none' for no plateaus)")
    p.add_argument("--tol", action="append", default=[], metavar="[SPEC:]METRIC=VALUE")
    p.add_argument("--out", type=Path, help="report folder (summary.json, summary.md, PNGs)")
    p.add_argument("--dt", type=float, help="time step of the common grid [s]")
    p.add_argument("--shift-b", type=float, default=0.0, help="add this to bag B's times [s]")
    p.add_argument("--time", choices=("log", "header"), default="log")
    p.add_argument("--interp", choices=("linear", "hold"), default="linear")
    p.add_argument("--plateau-tol", type=float, help="reference band of a plateau (default 1%% of range)")
    p.add_argument("--plateau-min-s", type=float, default=2.0, help="shortest plateau [s]")
    p.add_argument("--settle-fraction", type=float, default=0.5, help="averaged end part of a plateau")
    p.add_argument("--names", default="a,b", help="legend names of A and B, comma separated")
    p.add_argument("--no-plots", action="store_true")
    return p


def _relative(series, start_ns: int, shift_s: float = 0.0):
    return (series.t_ns - start_ns) * 1e-9 + shift_s, series.y


def run_compare(args: argparse.Namespace) -> dict:
    """Run a comparison from parsed arguments; return the JSON-ready summary.

    Parameters
    ----------
    args : argparse.Namespace
        As produced by the ``compare`` parser.

    Returns
    -------
    dict
        Summary with ``within_tolerances`` and per-signal metrics (see ``summary.json``).

    Raises
    ------
    UsageError
        On unreadable bags, missing topics or fields, or bad options.
    """
    if args.dt is not None and not args.dt > 0:
        raise UsageError("--dt must be > 0")
    if not 0 < args.settle_fraction <= 1:
        raise UsageError("--settle-fraction must be in (0, 1]")
    names = tuple(args.names.split(",", 1)) if "," in args.names else ("a", "b")
    tolerances = parse_tolerances(args.tol)
    pairs = []
    for item in args.signal:
        a_text, _, b_text = item.partition("=")
        try:
            pairs.append((parse_signal(a_text), parse_signal(b_text or a_text)))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    known = {a.text for a, _ in pairs}
    unknown = [s for s in tolerances if s is not None and s not in known]
    if unknown:
        raise UsageError(f"--tol for signals not compared: {unknown}")
    try:
        info_a, info_b = bag_reader.bag_info(args.bag_a), bag_reader.bag_info(args.bag_b)
        ref = args.reference
        if ref is None:
            default = contract.WATERBRAKE_TORQUE_SETPOINT.name
            ref = default if default in info_a.topics else None
        elif ref.lower() == "none":
            ref = None
        ref_sig = parse_signal(ref) if ref else None
        sigs_a = [a for a, _ in pairs] + ([ref_sig] if ref_sig else [])
        series_a = read_series(args.bag_a, sigs_a, time=args.time)
        series_b = read_series(args.bag_b, [b for _, b in pairs], time=args.time)
    except (OSError, KeyError, ValueError) as exc:
        raise UsageError(str(exc).strip("'\"")) from None

    plateaus = []
    if ref_sig is not None:
        t_r, y_r = _relative(series_a[ref_sig.text], info_a.start_ns)
        if t_r.size >= 1:
            step = args.dt or 0.01
            grid = np.arange(t_r[0], max(t_r[-1], info_a.duration_ns * 1e-9) + step / 2, step)
            y_grid = resample(t_r, y_r, grid, "hold")
            span = float(np.ptp(y_r)) if y_r.size else 0.0
            tol = args.plateau_tol if args.plateau_tol is not None else (0.01 * span if span > 0 else 1e-9)
            plateaus = find_plateaus(grid, y_grid, tol, args.plateau_min_s)

    comparisons = {}
    signals = []
    within_all = True
    for a, b in pairs:
        ta, ya = _relative(series_a[a.text], info_a.start_ns)
        tb, yb = _relative(series_b[b.text], info_b.start_ns, args.shift_b)
        try:
            comp = compare_signals(
                ta,
                ya,
                tb,
                yb,
                dt=args.dt,
                method=args.interp,
                plateaus=plateaus,
                settle_fraction=args.settle_fraction,
            )
        except ValueError as exc:
            raise UsageError(f"{a.text} vs {b.text}: {exc}") from None
        comparisons[a.text] = comp
        entry = {"a": a.text, "b": b.text, **comp.summary()}
        limits = {**tolerances.get(None, {}), **tolerances.get(a.text, {})}
        violations = []
        for metric, limit in limits.items():
            value = getattr(comp, METRICS[metric])
            if metric == "ss" and not comp.steady_state:
                violations.append("ss: no plateau to evaluate")
            elif not (value <= limit) or math.isnan(value):
                violations.append(f"{metric} {value:.6g} > {limit:.6g}")
        entry.update(tolerances=limits, violations=violations, within_tolerances=not violations)
        within_all &= not violations
        signals.append(entry)
    return {
        "bags": {"a": str(args.bag_a), "b": str(args.bag_b)},
        "names": list(names),
        "time": args.time,
        "shift_b_s": args.shift_b,
        "reference": ref,
        "plateaus": [{"t_start": p.t_start, "t_end": p.t_end, "value": p.value} for p in plateaus],
        "signals": signals,
        "within_tolerances": within_all,
        "_comparisons": comparisons,
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``compare`` console script; returns the exit status."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors exit 2, --help exits 0
        return int(exc.code or 0)
    try:
        summary = run_compare(args)
        comparisons = summary.pop("_comparisons")
        if args.out is not None:
            from lambda_experiments.compare_report import write_report

            write_report(args.out, summary, comparisons, plots=not args.no_plots)
    except UsageError as exc:
        print(f"compare: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"compare: error: cannot write the report: {exc}", file=sys.stderr)
        return 2
    for s in summary["signals"]:
        ss = s["max_steady_state_error"]
        print(
            f"{s['a']} vs {s['b']}: rms {s['rms']:.6g}, "
            f"max {s['max_deviation']:.6g} at {s['t_max_deviation']:.3f} s"
            + ("" if ss is None else f", max steady-state {ss:.6g} over {len(s['steady_state'])} plateaus")
            + ("" if s["within_tolerances"] else "  OUTSIDE: " + "; ".join(s["violations"]))
        )
    if args.out is not None:
        print(f"report: {args.out / 'summary.md'}")
    return 0 if summary["within_tolerances"] else 1


if __name__ == "__main__":
    sys.exit(main())
