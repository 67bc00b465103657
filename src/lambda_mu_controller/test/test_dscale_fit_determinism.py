"""The D-scale fit gives the same numbers for the same inputs, and round-off-sized changes for round-off.

SciPy's ``least_squares(method="lm")`` (MINPACK ``lmder``) returned different solutions for
identical inputs depending on the heap (``bench/minpack_heap_state.py``), and at a cancelling
pole–zero pair let round-off choose the local minimum; :mod:`lambda_mu_controller.levmar`
replaces it.  Cases: the 1600 rpm design's order-3 fit of ``bench/data`` (the heap reproducer's)
and three order-3 fits of the textbook D-K iteration (``test/data``).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from lambda_common.testing import stir_heap
from lambda_mu_controller.dscale_fit import fit_log_magnitude, logmag

ROOT = Path(__file__).resolve().parents[3]
CASE = json.loads((ROOT / "bench/data/dscale_fit_case_1600.json").read_text())
TEXTBOOK = json.loads((Path(__file__).resolve().parent / "data/dscale_fits_textbook.json").read_text())["fits"]


def _case_fit_args():
    """fit_log_magnitude's arguments that pose the case's problem (its start is one of the fit's)."""
    w, y, sw = (np.array(CASE[k]) for k in ("w", "y", "sw"))
    return (w, np.exp(y), int(CASE["order"])), {"weight": sw * sw, "theta0": [np.array(CASE["theta0"])]}


def _textbook_fit_args(case):
    return (np.array(case["omega"]), np.array(case["magnitude"]), case["order"]), {
        "weight": np.array(case["weight"]),
        "theta0": [np.array(t) for t in case["theta0"]],
    }


def _weighted_ss(fit, args, kwargs):
    omega, mag, order = args
    r = logmag(fit.theta, omega, order) - np.log(mag)
    return float(np.sum(kwargs["weight"] * r * r))


@pytest.mark.parametrize("case", ["1600", "textbook-0"])
def test_identical_inputs_give_bitwise_identical_fits_whatever_the_heap(case):
    args, kwargs = _case_fit_args() if case == "1600" else _textbook_fit_args(TEXTBOOK[0])
    rng = np.random.default_rng(15178)
    keep = []
    seen = set()
    for _ in range(60):
        stir_heap(rng, keep)
        f = fit_log_magnitude(*args, **{k: (list(v) if isinstance(v, list) else v.copy()) for k, v in kwargs.items()})
        seen.add((f.theta.tobytes(), f.error, f.sys.A.tobytes(), f.sys.C.tobytes()))
    assert len(seen) == 1


@pytest.mark.parametrize("case", ["1600", "textbook-0", "textbook-1", "textbook-2"])
def test_round_off_on_the_inputs_moves_the_fit_by_round_off(case):
    """Relative 1e-15 on every input (frequencies, magnitudes, weights, start): the fitted log
    magnitude moves by far less than the fits' tolerance (0.05) -- by the solver's convergence
    tolerance at most -- and the weighted sum of squares by round-off.  (SciPy's lm moved the
    textbook cases' log magnitudes by 0.13-0.34: a different local minimum.)"""
    args, kwargs = _case_fit_args() if case == "1600" else _textbook_fit_args(TEXTBOOK[int(case[-1])])
    omega, mag, order = args
    base = fit_log_magnitude(*args, **kwargs)
    L0 = logmag(base.theta, omega, order)
    ss0 = _weighted_ss(base, args, kwargs)
    rng = np.random.default_rng(int.from_bytes(case.encode(), "little") % 2**32)

    def f(x):
        return x * (1.0 + 1e-15 * rng.standard_normal(np.shape(x)))

    for _ in range(8):
        pa = (f(omega), f(mag), order)
        pk = {"weight": f(kwargs["weight"]), "theta0": [f(t) for t in kwargs["theta0"]]}
        p = fit_log_magnitude(*pa, **pk)
        assert np.max(np.abs(logmag(p.theta, omega, order) - L0)) < 1e-6
        assert _weighted_ss(p, args, kwargs) == pytest.approx(ss0, rel=1e-9)
        assert p.error == pytest.approx(base.error, rel=1e-5, abs=1e-7)
