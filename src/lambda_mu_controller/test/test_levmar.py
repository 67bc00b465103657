"""lambda_mu_controller.levmar: MINPACK's Levenberg–Marquardt, deterministic, rank-deficiency-safe."""

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from lambda_common.testing import stir_heap
from lambda_mu_controller import levmar
from lambda_mu_controller.dscale_fit import logmag, logmag_jacobian

ROOT = Path(__file__).resolve().parents[3]
#: bench/minpack_heap_state.py's problem: an order-3 D-scale fit of the 1600 rpm design
CASE = json.loads((ROOT / "bench/data/dscale_fit_case_1600.json").read_text())


def test_levenberg_marquardt_is_bitwise_deterministic_on_the_heap_reproducer():
    """The solver alone on bench/minpack_heap_state.py's problem (lmder gave 3 answers in 200 calls)."""
    x0, sw, w, y = (np.array(CASE[k]) for k in ("theta0", "sw", "w", "y"))
    order = int(CASE["order"])

    def fun(t):
        return sw * (logmag(t, w, order) - y)

    def jac(t):
        return sw[:, None] * logmag_jacobian(t, w, order)

    rng = np.random.default_rng(1)
    keep = []
    seen = set()
    for _ in range(60):
        stir_heap(rng, keep)
        r = levmar.levenberg_marquardt(fun, jac, x0.copy(), max_nfev=200, xtol=1e-8)
        seen.add((r.x.tobytes(), r.cost, r.nfev, r.status))
    assert len(seen) == 1
    assert r.success
    # as good as MINPACK's lmder on the same problem (its cost varies with the heap by ~1e-13)
    ref = scipy.optimize.least_squares(fun, x0.copy(), jac=jac, method="lm", max_nfev=200, xtol=1e-8)
    assert r.cost <= ref.cost * (1 + 1e-9)


def test_rank_deficient_gauss_newton_step_is_the_least_norm_one():
    """Two parameters that enter only as their sum (a cancelling pair): MINPACK's basic solution
    moves whichever the pivoting put first; the least-norm step moves both alike, whatever their
    order, so the result does not depend on a tie broken by round-off."""
    t = np.linspace(0.0, 1.0, 20)
    y = 2.0 + 0.5 * t

    def fun(x):
        return x[0] + x[1] + x[2] * t - y

    def jac(x):
        return np.column_stack([np.ones_like(t), np.ones_like(t), t])

    r = levmar.levenberg_marquardt(fun, jac, np.zeros(3))
    assert r.success and r.cost < 1e-20
    assert r.x[0] == pytest.approx(1.0, abs=1e-12) and r.x[1] == pytest.approx(1.0, abs=1e-12)
    assert r.x[2] == pytest.approx(0.5, abs=1e-12)


def test_levenberg_marquardt_reaches_minpacks_minimum_on_a_nonlinear_fit():
    """Exponential decay fit from a poor start: the same minimum as MINPACK (x and cost), and the
    evaluation limit and a non-finite start are reported, not raised."""
    t = np.linspace(0.0, 4.0, 30)
    y = 3.0 * np.exp(-1.3 * t) + 0.5 + 0.01 * np.sin(7.0 * t)

    def fun(x):
        return x[0] * np.exp(-x[1] * t) + x[2] - y

    def jac(x):
        e = np.exp(-x[1] * t)
        return np.column_stack([e, -x[0] * t * e, np.ones_like(t)])

    x0 = np.array([1.0, 0.1, 0.0])
    r = levmar.levenberg_marquardt(fun, jac, x0)
    ref = scipy.optimize.least_squares(fun, x0, jac=jac, method="lm")
    assert r.success
    np.testing.assert_allclose(r.x, ref.x, rtol=1e-7)
    assert r.cost <= ref.cost * (1 + 1e-10)
    short = levmar.levenberg_marquardt(fun, jac, x0, max_nfev=3)
    assert short.status == 5 and not short.success and short.nfev == 3
    assert short.cost <= 0.5 * np.sum(fun(x0) ** 2)  # never moves uphill
    bad = levmar.levenberg_marquardt(lambda x: np.full(3, np.nan), jac, x0)
    assert bad.status == -1 and not bad.success
