"""MINPACK's lmder in SciPy returns different solutions for identical inputs, depending on the heap.

Found while looking for why ``synth`` wrote controllers that differ from run to run (the D-K
iteration's D-scale fits, :func:`lambda_mu_controller.dscale_fit.fit_log_magnitude`).  This is one
of its Levenberg–Marquardt problems, an order-3 log-magnitude fit on 112 frequencies, exactly as
the 1600 rpm design's fourth D step poses it.  It is solved many times in one process, with
allocations of random sizes in between.  The script prints how many distinct solutions each
entry point gives: ``least_squares(method="lm", jac=...)`` and ``leastsq(Dfun=...)`` both call
``scipy.optimize._minpack._lmder``; ``least_squares(method="trf")`` and the project's
``levenberg_marquardt`` are the controls.

Measured here (SciPy 1.17.1, NumPy 2.4.6, default and Prescott OpenBLAS kernels, one BLAS
thread): ``least_squares`` lm gives 3 distinct solutions in 200 calls, up to 4e-10 apart, and
trf gives 1.  ``leastsq`` gave 1 here.  Inside the D step, though, it also varied: about 1 of 30
identical ``_d_step`` calls after it replaced ``least_squares`` there.  The function and Jacobian
values are bitwise equal at equal points (checked), and memoising them changes nothing.  So the
variation comes from ``lmder`` or from how SciPy hands it its arrays, probably memory read before
it is written.  Upstream has an open report of the symptom (scipy/scipy#15178, "least_squares
for method='lm' with jac sometimes cannot get correct result").

The project no longer calls ``lmder``: since 2026-12-17 the D-scale fit solves with
:func:`lambda_mu_controller.levmar.levenberg_marquardt` (MINPACK's algorithm in NumPy/LAPACK,
rank-truncated, least-norm Gauss–Newton step), which this script runs as well: one solution in
every run, and the same cost as lmder's to 1e-10 (``bench/bench_dscale_fit.py`` compares the two
on every fit of the D-K iterations).  The script stays as the upstream reproducer.

Tried before and not kept: trf instead of lm in ``fit_log_magnitude``, bounded, or unbounded
with a bounded fallback.  ``_d_step`` gave one answer in 90 heap-perturbed calls, and ``synth``'s
output files were byte-identical over four runs under Prescott.  All three shipped controllers
still reproduced, within 5.8e-5, 3.6e-4 and 4e-6 of their frequency responses.  But the D-K
invariant test on the textbook distillation problem failed
(``test_every_iterate_is_stable_and_gamma_consistent``: at iterate 6, with order-5 D fits, γ was
4 % above the previous controller's scaled norm).

Run: ``. env.sh && python bench/minpack_heap_state.py [calls]``.
"""

import collections
import json
import sys
from pathlib import Path

import numpy as np
import scipy
import scipy.optimize

from lambda_mu_controller.dscale_fit import logmag, logmag_jacobian
from lambda_mu_controller.levmar import levenberg_marquardt

CASE = json.loads((Path(__file__).resolve().parent / "data/dscale_fit_case_1600.json").read_text())
X0, SW, W, Y = (np.array(CASE[k]) for k in ("theta0", "sw", "w", "y"))
ORDER = int(CASE["order"])


def fun(t):
    return SW * (logmag(t, W, ORDER) - Y)


def jac(t):
    return SW[:, None] * logmag_jacobian(t, W, ORDER)


def main(calls: int = 200) -> None:
    solvers = {
        'least_squares(method="lm", jac=jac)': lambda: (
            scipy.optimize.least_squares(fun, X0.copy(), jac=jac, method="lm", max_nfev=200, xtol=1e-8).x
        ),
        "leastsq(Dfun=jac)": lambda: scipy.optimize.leastsq(fun, X0.copy(), Dfun=jac, xtol=1e-8, maxfev=200)[0],
        'least_squares(method="trf", jac=jac)': lambda: (
            scipy.optimize.least_squares(fun, X0.copy(), jac=jac, method="trf", max_nfev=200, xtol=1e-8).x
        ),
        "levmar.levenberg_marquardt (project)": lambda: (
            levenberg_marquardt(fun, jac, X0.copy(), max_nfev=200, xtol=1e-8).x
        ),
    }
    print(f"SciPy {scipy.__version__}, NumPy {np.__version__}; {calls} identical calls each")
    for name, solve in solvers.items():
        rng = np.random.default_rng(1)
        keep, seen = [], collections.Counter()
        for _ in range(calls):
            keep.extend(np.empty(int(rng.integers(1, 400))) for _ in range(int(rng.integers(1, 20))))
            seen[solve().tobytes()] += 1
        spread = max(np.max(np.abs(np.frombuffer(a) - np.frombuffer(b))) for a in seen for b in seen)
        print(f"  {name:40s} {len(seen)} distinct solution(s) {sorted(seen.values())}, largest difference {spread:.2e}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
