"""Validation of identified models (thesis Sec. 3.7.4).

* cross validation: fit on one half of the record, simulate the whole record and score
  the other half (fit %, and S1, S2 of Eq. 3.51 on the residuals 3.50);
* residual analysis at 99 %: whiteness of the residual autocorrelation (3.53) and
  independence of residuals and past inputs (3.52);
* model simplicity: Hankel singular values and the balanced-truncation bound (3.49).

The residual tests are joint chi-square tests over lags 1..M (autocorrelation, the
Ljung-Box form) and 0..M (cross-correlation, Ljung's ``N r^T (lambda R_u)^-1 r``
statistic, which stays valid for coloured inputs such as an oversampled PRBS); the
per-lag 99 % bands returned with them are those to plot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from .ctfit import IdentifiedTF, tfest

__all__ = [
    "OrderReduction",
    "ResidualTest",
    "ValidationReport",
    "fit_and_validate",
    "fit_percent",
    "order_reduction_test",
    "residual_statistics",
    "residual_tests",
    "validate",
]


def fit_percent(y, y_hat) -> float:
    """Normalised root-mean-square fit in percent (100 is a perfect fit).

    Parameters
    ----------
    y, y_hat : array_like
        Measured and simulated output.

    Returns
    -------
    float
        ``100 * (1 - ||y - y_hat|| / ||y - mean(y)||)``.
    """
    y = np.asarray(y, dtype=float)
    y_hat = np.asarray(y_hat, dtype=float)
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean())))


def residual_statistics(e) -> tuple[float, float]:
    """Largest and mean-square residual, S1 and S2 of Eq. (3.51).

    Parameters
    ----------
    e : array_like
        Residuals (3.50).

    Returns
    -------
    tuple of float
        ``(S1, S2) = (max |e|, mean e**2)``.
    """
    e = np.asarray(e, dtype=float)
    return float(np.max(np.abs(e))), float(np.mean(e**2))


def _xcorr(a: np.ndarray, b: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """(1/N) sum_t a(t) b(t - tau) for the given lags (b is zero outside the record)."""
    n = len(a)
    out = np.empty(len(lags))
    for i, tau in enumerate(lags):
        if tau >= 0:
            out[i] = np.dot(a[tau:], b[: n - tau]) / n
        else:
            out[i] = np.dot(a[: n + tau], b[-tau:]) / n
    return out


@dataclass(frozen=True)
class ResidualTest:
    """Residual correlation tests of Eqs. (3.52)-(3.53).

    Attributes
    ----------
    lags : ndarray
        Lags ``0..M`` [samples] of the autocorrelation.
    r_e : ndarray
        Normalised residual autocorrelation ``R_e(tau)/R_e(0)``, (3.53).
    bound_e : float
        Per-lag 99 % band of ``r_e`` for white residuals.
    cross_lags : ndarray
        Lags ``-M..M`` of the cross-correlation (positive: input leads the residual).
    r_eu : ndarray
        Normalised residual-input cross-correlation, (3.52).
    bound_eu : float
        Per-lag 99 % band of ``r_eu`` for residuals independent of the input.
    q_e, q_eu : float
        Test statistics (chi-square with ``M`` and ``M + 1`` degrees of freedom).
    limit_e, limit_eu : float
        Their 99 % quantiles.
    """

    lags: np.ndarray
    r_e: np.ndarray
    bound_e: float
    cross_lags: np.ndarray
    r_eu: np.ndarray
    bound_eu: float
    q_e: float
    q_eu: float
    limit_e: float
    limit_eu: float

    @property
    def white(self) -> bool:
        """The residuals pass the whiteness (autocorrelation) test."""
        return bool(self.q_e <= self.limit_e)

    @property
    def independent(self) -> bool:
        """The residuals pass the independence-of-past-inputs (cross-correlation) test."""
        return bool(self.q_eu <= self.limit_eu)

    @property
    def passed(self) -> bool:
        """Both tests pass."""
        return self.white and self.independent


def residual_tests(e, u, max_lag: int = 25, confidence: float = 0.99) -> ResidualTest:
    """Whiteness and input-independence tests of the residuals, Eqs. (3.52)-(3.53).

    Parameters
    ----------
    e : array_like
        Residuals (3.50) on the validation data.
    u : array_like
        Input on the same samples (the delayed input if the model has a delay).
    max_lag : int, optional
        Largest lag ``M`` [samples].
    confidence : float, optional
        Confidence level of the bands and tests.

    Returns
    -------
    ResidualTest
        Correlations, bands, statistics and verdicts.
    """
    e = np.asarray(e, dtype=float) - np.mean(e)
    u = np.asarray(u, dtype=float) - np.mean(u)
    n = len(e)
    m = int(max_lag)
    if n <= 4 * m:
        raise ValueError(f"{n} residuals are too few for {m} lags")
    z = stats.norm.ppf(0.5 + confidence / 2)
    lags = np.arange(m + 1)
    re = _xcorr(e, e, lags)
    ru = _xcorr(u, u, lags)
    if re[0] == 0 or ru[0] == 0:
        raise ValueError("residuals or input are identically zero")
    r_e = re / re[0]
    r_u = ru / ru[0]
    q_e = float(n * np.sum(r_e[1:] ** 2))
    cross_lags = np.arange(-m, m + 1)
    r_eu = _xcorr(e, u, cross_lags) / np.sqrt(re[0] * ru[0])
    # Ljung: r = (1/N) sum phi(t) e(t), phi = [u(t) .. u(t-M)]; N r^T (lambda R_N)^-1 r ~ chi2(M+1)
    r = _xcorr(e, u, lags)
    idx = np.abs(lags[:, None] - lags[None, :])
    R_u = ru[idx]
    q_eu = float(n * r @ np.linalg.solve(re[0] * R_u, r))
    p = 1.0 + 2.0 * float(np.sum(r_e[1:] * r_u[1:]))
    return ResidualTest(
        lags=lags,
        r_e=r_e,
        bound_e=float(z / np.sqrt(n)),
        cross_lags=cross_lags,
        r_eu=r_eu,
        bound_eu=float(z * np.sqrt(max(p, 0.0) / n)),
        q_e=q_e,
        q_eu=q_eu,
        limit_e=float(stats.chi2.ppf(confidence, m)),
        limit_eu=float(stats.chi2.ppf(confidence, m + 1)),
    )


@dataclass(frozen=True)
class OrderReduction:
    """Hankel singular values and the order-reduction test of Eq. (3.49).

    Attributes
    ----------
    hsv : ndarray
        Hankel singular values ``sigma_1 >= ... >= sigma_n``.
    bounds : ndarray
        ``bounds[k] = 2 (sigma_{k+1} + ... + sigma_n)`` for ``k = 0 .. n-1``.
    hinf_errors : ndarray
        ``||G - G_k||_inf`` of the balanced truncation to order ``k`` (``k = 0`` is ``G``'s norm).
    hinf_norm : float
        ``||G||_inf``.
    minimal_order : int
        Smallest ``k`` whose truncation error is within ``rtol * ||G||_inf``; equal to ``n``
        when no state can be removed (the model is not unnecessarily complex).
    rtol : float
        The tolerance used.
    """

    hsv: np.ndarray
    bounds: np.ndarray
    hinf_errors: np.ndarray
    hinf_norm: float
    minimal_order: int
    rtol: float

    @property
    def order(self) -> int:
        """Order ``n`` of the model."""
        return len(self.hsv)

    @property
    def reducible(self) -> bool:
        """True when a lower order describes the input-output behaviour within ``rtol``."""
        return self.minimal_order < self.order


def _hinf(sys, omega=None) -> float:
    import control

    try:
        return float(control.norm(sys, p="inf"))
    except Exception:  # fall back to a dense frequency grid
        if omega is None:
            omega = np.logspace(-4, 4, 4000)
        return float(np.max(np.abs(sys(1j * omega))))


def order_reduction_test(g, rtol: float = 0.05) -> OrderReduction:
    """Hankel singular values and balanced-truncation errors, Eq. (3.49).

    Parameters
    ----------
    g : control.TransferFunction or control.StateSpace or IdentifiedTF
        Stable model.
    rtol : float, optional
        Relative H-infinity error below which a truncation counts as equivalent.

    Returns
    -------
    OrderReduction
        Singular values, bounds, actual errors and the smallest adequate order.
    """
    import control

    if isinstance(g, IdentifiedTF):
        g = g.tf()
    sys = control.minreal(control.ss(g), verbose=False)
    hsv = np.sort(np.asarray(control.hankel_singular_values(sys), dtype=float))[::-1]
    n = len(hsv)
    bounds = np.array([2.0 * hsv[k:].sum() for k in range(n)])
    norm = _hinf(sys)
    errs = [norm]
    for k in range(1, n):
        gk = control.balred(sys, k, method="truncate")
        errs.append(_hinf(sys - gk))
    errs = np.asarray(errs)
    ok = np.nonzero(errs <= rtol * norm)[0]
    return OrderReduction(hsv, bounds, errs, norm, int(ok[0]) if len(ok) else n, float(rtol))


@dataclass(frozen=True)
class ValidationReport:
    """Cross-validation figures of a model (Sec. 3.7.4).

    Attributes
    ----------
    fit_percent : float
        Fit on the validation samples.
    s1, s2 : float
        S1 and S2 of (3.51) on the validation samples.
    residuals : ResidualTest
        Residual tests (3.52)-(3.53) on the validation samples.
    order : OrderReduction
        Hankel singular values and the reduction test (3.49).
    y_hat : ndarray
        Simulated output over the whole record.
    start : int
        First validation sample.
    """

    fit_percent: float
    s1: float
    s2: float
    residuals: ResidualTest
    order: OrderReduction
    y_hat: np.ndarray
    start: int

    def as_dict(self) -> dict:
        """Plain figures for a model file.

        Returns
        -------
        dict
            Fit, S1, S2, residual statistics and verdicts, Hankel singular values.
        """
        r = self.residuals
        return {
            "fit_percent": self.fit_percent,
            "S1": self.s1,
            "S2": self.s2,
            "validation_start_sample": self.start,
            "residual_whiteness": {
                "q": r.q_e,
                "limit_99": r.limit_e,
                "passed": r.white,
                "max_lag": int(r.lags[-1]),
            },
            "residual_input_independence": {"q": r.q_eu, "limit_99": r.limit_eu, "passed": r.independent},
            "hankel_singular_values": self.order.hsv.tolist(),
            "reduction_error_bounds": self.order.bounds.tolist(),
            "reduction_hinf_errors": self.order.hinf_errors.tolist(),
            "minimal_order": self.order.minimal_order,
        }


def validate(
    model: IdentifiedTF, u, y, start: int = 0, max_lag: int = 25, rtol: float = 0.05
) -> ValidationReport:
    """Score a model on the samples from ``start`` on.

    The model is simulated over the whole record from rest (it sees only the input), so the
    validation samples start from the state the record has reached.

    Parameters
    ----------
    model : IdentifiedTF
        Identified model.
    u, y : array_like
        Input and output record at the model's ``dt``.
    start : int, optional
        First validation sample (e.g. ``len(u) // 2`` when the first half was used to fit).
    max_lag : int, optional
        Largest lag of the residual tests.
    rtol : float, optional
        Tolerance of the order-reduction test.

    Returns
    -------
    ValidationReport
        Figures of merit.
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    y_hat = model.simulate(u)
    e = y[start:] - y_hat[start:]
    u_d = np.concatenate([np.zeros(int(round(model.delay_s / model.dt))), u])[: len(u)]
    s1, s2 = residual_statistics(e)
    return ValidationReport(
        fit_percent=fit_percent(y[start:], y_hat[start:]),
        s1=s1,
        s2=s2,
        residuals=residual_tests(e, u_d[start:], max_lag=max_lag),
        order=order_reduction_test(model, rtol=rtol),
        y_hat=y_hat,
        start=int(start),
    )


def fit_and_validate(u, y, dt: float, n_poles: int, n_zeros: int, *, split: float = 0.5, **kwargs):
    """Fit on the first part of a record and validate on the rest (thesis: halves).

    Parameters
    ----------
    u, y : array_like
        Preprocessed input and output.
    dt : float
        Sample period [s].
    n_poles, n_zeros : int
        Model structure.
    split : float, optional
        Fraction of the record used for the fit.
    **kwargs
        Passed to :func:`~lambda_model.identification.ctfit.tfest`.

    Returns
    -------
    model : IdentifiedTF
        Fitted on ``[0, split*N)``.
    report : ValidationReport
        Scored on ``[split*N, N)``.
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    k = int(round(split * len(u)))
    model = tfest(u[:k], y[:k], dt, n_poles, n_zeros, **kwargs)
    return model, validate(model, u, y, start=k)
