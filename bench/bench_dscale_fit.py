"""D-scale fits: the project's Levenberg–Marquardt (:mod:`lambda_mu_controller.levmar`) against SciPy's lm.

Records every D-scale fit (:func:`lambda_mu_controller.dscale_fit.fit_log_magnitude`) that the
D-K iteration performs in ``synth`` on the shipped design models and in the tests' textbook
(distillation) and example problems, then solves each recorded fit again with both solvers:
today's :func:`~lambda_mu_controller.dscale_fit._solve` (``levenberg_marquardt``) and the one it
replaced, ``scipy.optimize.least_squares(method="lm")`` (MINPACK ``lmder``, which returns different
solutions for identical inputs depending on the heap; ``bench/minpack_heap_state.py``).  Both keep
the bounded ``trf`` fallback.  Printed: the weighted sum of squares of each fit, new / lm
(distribution, and how many are worse by more than 1e-9 relative), the weighted maximum log
error, and CPU seconds.  ``--round-off N`` also refits every fit N times with relative 1e-15 on
its inputs (frequencies, magnitudes, weights, starts) and prints, per solver, how many fits'
log magnitudes moved by more than 1e-6, 1e-4 and 1e-2 (nepers), and the largest move.

    python bench/bench_dscale_fit.py [--family 1600 ...] [--no-tests] [--round-off N]

CPU seconds (``time.process_time``) are read beside each other in one run; the machine's load
changes them.

Measured here on 2026-12-17 (273 fits, 221 of order > 0; default kernel, one BLAS thread): sums
of squares new / lm within [0.9984, 1 + 2.2e-7] on the three shipped families' fits (10 lower, 7 higher by
more than 1e-9); on the textbook's 70, 6 lower and 6 higher, from 0.30 to 4.3 -- the order-3
fits whose corner start has a cancelling pole–zero pair, where lm's answer is itself set by
round-off (its own results under 1e-15 span up to a factor 2.2).  Under 1e-15 on the inputs
(3 draws) 6 fits moved by more than 1e-6 with levmar (largest 4.8e-5), 59 with lm (6 by more
than 1e-4, 4 by more than 1e-2, largest 0.17).  CPU: levmar 1.1-1.7 x lm's (≈ 1.5 s of a
family's 6-7 s synth).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.optimize

from lambda_mu_controller import dkiteration, dscale_fit

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "src/lambda_model/config/design_models"
ARGS = ["--cmd-min", "0.0", "--cmd-max", "0.2", "--rate-limit", "1.0"]
ARGS += ["--reference-map", "lambda_ref_map_cat3176b.yaml"]


def lm_solve(fun, jac, t0, lo, hi, order):
    """The fit's start as it was solved up to 2026-12-17 (SciPy lm, bounded trf if it left the box)."""
    with np.errstate(over="ignore", invalid="ignore"):
        res = scipy.optimize.least_squares(fun, t0, jac=jac, method="lm", max_nfev=50 * (order + 1), xtol=1e-8)
        if np.any(res.x < lo) or np.any(res.x > hi) or not np.all(np.isfinite(res.x)):
            res = scipy.optimize.least_squares(
                fun, t0, jac=jac, method="trf", bounds=(lo, hi), max_nfev=30 * (order + 1), xtol=1e-8
            )
    return res.x


def record(families, tests):
    """Arguments of every fit_log_magnitude call of the D-K iterations, by source."""
    calls = []
    fit = dkiteration.fit_log_magnitude
    source = ["?"]

    def recording(*args, **kwargs):
        calls.append((source[0], args, kwargs))
        return fit(*args, **kwargs)

    dkiteration.fit_log_magnitude = recording
    try:
        if tests:
            from lambda_mu_controller.example_model import example_plant
            from lambda_mu_controller.textbook import distillation_problem
            from lambda_mu_controller.thesis_design import thesis_problem

            source[0] = "textbook"
            P, structure = distillation_problem()
            dkiteration.dk_iteration(P, 2, 2, structure, np.logspace(-3, 3, 61), progress=None)
            source[0] = "example"
            ex = example_plant()
            p = thesis_problem(ex["G_n"], ex["G_d_n"], ex["W_G"], ex["W_Gd"])
            dkiteration.dk_iteration(
                p.P, 1, 1, p.rp_structure, np.logspace(-3, 3, 40), max_iter=4, max_d_order=4, progress=None
            )
        from lambda_mu_controller.synth_cli import main as synth

        for fam in families:
            source[0] = fam
            with tempfile.TemporaryDirectory() as d:
                synth([str(MODELS / f"design_model_{fam}.yaml"), "-o", f"{d}/k.yaml", "--no-plots", "-q", *ARGS])
    finally:
        dkiteration.fit_log_magnitude = fit
    return calls


def run(calls, solve):
    """Fits of ``calls`` with ``solve`` as the start's solver: (sum of squares, max error) each, CPU s."""
    keep = dscale_fit._solve
    dscale_fit._solve = solve
    out = []
    t = time.process_time()
    try:
        for _, args, kwargs in calls:
            omega, mag, order = args
            f = dscale_fit.fit_log_magnitude(*args, **kwargs)
            wt = kwargs.get("weight")
            wt = np.ones(len(omega)) if wt is None else np.asarray(wt)
            r = dscale_fit.logmag(f.theta, np.asarray(omega), order) - np.log(np.asarray(mag))
            out.append((float(np.sum(wt * r * r)), f.error))
    finally:
        dscale_fit._solve = keep
    return np.array(out), time.process_time() - t


def round_off(calls, solve, draws, seed=5):
    """Largest move of each fit's log magnitude under relative 1e-15 on its inputs (``draws`` times)."""
    keep = dscale_fit._solve
    dscale_fit._solve = solve
    rng = np.random.default_rng(seed)

    def f(x):
        x = np.asarray(x, dtype=float)
        return x * (1.0 + 1e-15 * rng.standard_normal(x.shape))

    out = []
    try:
        for _, (omega, mag, order), kwargs in calls:
            if order == 0:
                continue
            om = np.asarray(omega)
            L0 = dscale_fit.logmag(dscale_fit.fit_log_magnitude(omega, mag, order, **kwargs).theta, om, order)
            worst = 0.0
            for _ in range(draws):
                kw = dict(kwargs)
                if kw.get("weight") is not None:
                    kw["weight"] = f(kw["weight"])
                if kw.get("theta0") is not None:
                    kw["theta0"] = [f(t) for t in kw["theta0"]]
                p = dscale_fit.fit_log_magnitude(f(omega), f(mag), order, **kw)
                worst = max(worst, float(np.max(np.abs(dscale_fit.logmag(p.theta, om, order) - L0))))
            out.append(worst)
    finally:
        dscale_fit._solve = keep
    return np.array(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--family", nargs="*", default=["1600", "1500", "propeller"])
    ap.add_argument("--no-tests", action="store_true", help="skip the textbook and example D-K runs")
    ap.add_argument("--round-off", type=int, default=0, metavar="N", help="refits under 1e-15 relative per fit")
    a = ap.parse_args(argv)
    calls = record(a.family, not a.no_tests)
    new, t_new = run(calls, dscale_fit._solve)
    old, t_old = run(calls, lm_solve)
    src = np.array([c[0] for c in calls])
    orders = np.array([c[1][2] for c in calls])
    print(f"{len(calls)} D-scale fits recorded ({', '.join(f'{s}: {np.sum(src == s)}' for s in dict.fromkeys(src))})")
    print("source      fits  SS new/lm: min      median   max      worse>1e-9  better<-1e-9  max err new/lm: max")
    for s in [*dict.fromkeys(src), "all"]:
        m = (src == s) if s != "all" else np.ones(src.size, bool)
        m &= orders > 0
        rel = new[m, 0] / np.maximum(old[m, 0], 1e-300)
        er = new[m, 1] / np.maximum(old[m, 1], 1e-300)
        print(
            f"{s:10s} {int(m.sum()):5d}  {rel.min():17.12f} {np.median(rel):8.6f} {rel.max():.12f}"
            f" {int(np.sum(rel > 1 + 1e-9)):6d} {int(np.sum(rel < 1 - 1e-9)):12d}   {er.max():.6f}"
        )
    print(f"CPU seconds of all fits: levenberg_marquardt {t_new:.2f}, SciPy lm {t_old:.2f} (ratio {t_new / t_old:.2f})")
    if a.round_off:
        print(f"relative 1e-15 on the inputs, {a.round_off} draws per fit: fits whose log magnitude moved by")
        for name, solve in (("levenberg_marquardt", dscale_fit._solve), ("SciPy lm", lm_solve)):
            d = round_off(calls, solve, a.round_off)
            print(
                f"  {name:20s} > 1e-6: {int(np.sum(d > 1e-6)):3d}  > 1e-4: {int(np.sum(d > 1e-4)):3d}"
                f"  > 1e-2: {int(np.sum(d > 1e-2)):3d}  of {d.size}; largest {d.max():.2e}"
            )


if __name__ == "__main__":
    sys.exit(main())
