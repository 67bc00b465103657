"""Identification of the EM transfer function of Eq. (3.48) from simulated PRBS data (Sec. 3.7)."""

import control
import numpy as np
import pytest
import scipy.signal as sig

from lambda_model.identification import (
    NotPersistentlyExcitingError,
    fit_and_validate,
    order_reduction_test,
    prbs,
    tfest,
)
from lambda_model.identification.preprocess import remove_means

# Eq. (3.48): command [V] -> EM torque [N*m]
NUM = np.array([1485.7, 7345.2])
DEN = np.array([1.0, 3.1475, 6.6877, 3.0062])
G_ELM = control.tf(NUM, DEN)
DT = 0.01  # s
SNR_DB = 30.0  # signal-to-noise power ratio of the measured torque


@pytest.fixture(scope="module")
def em_data():
    # PRBS on the command: 8-bit register, 0.2 s clock (band up to 2.2 Hz = 14 rad/s, above
    # the EM's poles at 0.58 and 2.3 rad/s), +/-0.02 V about 0, 200 s
    p = prbs(
        register_length=8, clock_period_s=0.2, amplitude=0.02, offset=0.0, seed=3, dt=DT, duration_s=200.0
    )
    _, y0, _ = sig.lsim((NUM, DEN), p.u, p.t, interp=False)  # the command is held between samples
    rng = np.random.default_rng(7)
    noise_std = np.std(y0) / 10 ** (SNR_DB / 20)
    y = y0 + rng.normal(0.0, noise_std, len(y0))
    return p, y0, y


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b))


def test_prbs_design_covers_the_em_band(em_data):
    p, _, _ = em_data
    assert p.crest_factor == pytest.approx(1.0)  # (3.26): optimal for a binary signal
    lo, hi = p.band_rad_s
    poles = np.abs(G_ELM.poles())
    assert lo < poles.min() and hi > 3 * poles.max()


def test_three_pole_one_zero_fit_recovers_eq_3_48(em_data):
    p, _, y = em_data
    model, report = fit_and_validate(p.u, y, DT, n_poles=3, n_zeros=1)
    true_poles = np.sort_complex(G_ELM.poles())
    est_poles = np.sort_complex(model.poles)
    print("poles", est_poles, "zero", model.zeros, "DC gain", model.dc_gain)
    print(f"validation fit {report.fit_percent:.2f} %, S1 {report.s1:.3g}, S2 {report.s2:.3g}")
    print(
        f"Q_e {report.residuals.q_e:.1f} <= {report.residuals.limit_e:.1f}, "
        f"Q_eu {report.residuals.q_eu:.1f} <= {report.residuals.limit_eu:.1f}"
    )
    assert np.all(_rel(est_poles, true_poles) < 0.02)
    assert _rel(model.zeros, G_ELM.zeros()).max() < 0.02
    assert _rel(model.dc_gain, G_ELM.dcgain()) < 0.02
    assert report.fit_percent > 90.0
    assert report.residuals.white and report.residuals.independent
    # S2 is the noise variance within a few percent when the model is right
    noise_var = np.var(y - em_data[1])
    assert report.s2 == pytest.approx(noise_var, rel=0.1)
    # Table 3.1 and the reduction test (3.49): no state of the 3rd-order model can go
    assert report.order.hsv == pytest.approx([1443.1, 294.3, 72.9], rel=0.02)
    assert report.order.minimal_order == 3
    assert np.all(report.order.hinf_errors[1:] <= report.order.bounds[1:] * (1 + 1e-6))


def test_one_pole_fit_fails_the_residual_tests(em_data):
    p, _, y = em_data
    model, report = fit_and_validate(p.u, y, DT, n_poles=1, n_zeros=0)
    print(
        f"1-pole: fit {report.fit_percent:.1f} %, "
        f"Q_e {report.residuals.q_e:.0f}, Q_eu {report.residuals.q_eu:.0f}"
    )
    assert not report.residuals.white
    assert not report.residuals.independent
    assert report.fit_percent < 90.0


def test_noise_free_data_give_the_parameters_to_1e_6(em_data):
    p, y0, _ = em_data
    model = tfest(p.u, y0, DT, 3, 1)
    assert model.method == "oe"
    assert np.all(_rel(model.den[1:], DEN[1:]) < 1e-6)
    assert np.all(_rel(model.num, NUM) < 1e-6)


def test_offset_term_and_mean_removal(em_data):
    p, y0, _ = em_data
    # the command at 0.04 V +/- 0.02 V from rest at 0 V, a torque-sensor offset of 25 N*m:
    # physical units kept, offset term (3.33) estimated with the model
    u = p.u + 0.04
    _, y_step, _ = sig.lsim((NUM, DEN), np.full_like(u, 0.04), p.t, interp=False)
    y = y0 + y_step + 25.0  # plus a sensor offset [N*m]
    model = tfest(u, y, DT, 3, 1, offset=True)
    assert model.offset == pytest.approx(25.0, rel=1e-4)
    assert model.alpha == pytest.approx(DEN[-1] * 25.0, rel=1e-4)  # (3.34)
    assert np.all(_rel(model.den, DEN) < 1e-4)
    # mean removal (3.31-3.32) of a record that starts in the equilibrium at the offset
    uc, yc = remove_means(p.u, y0)
    m2 = tfest(uc, yc, DT, 3, 1)
    assert _rel(m2.dc_gain, G_ELM.dcgain()) < 0.02


def test_input_delay_is_estimated(em_data):
    p, y0, _ = em_data
    d = 7  # samples
    y = np.concatenate([np.zeros(d), y0[:-d]])
    model = tfest(p.u, y, DT, 3, 1, delay_s="estimate", max_delay_s=0.1)
    assert model.delay_s == pytest.approx(d * DT)
    assert np.all(_rel(model.den[1:], DEN[1:]) < 1e-5)


def test_constant_input_is_refused_as_not_persistently_exciting():
    u = np.full(5000, 0.04)
    y = G_ELM.dcgain() * u + np.random.default_rng(0).normal(0, 1, 5000)
    with pytest.raises(NotPersistentlyExcitingError, match="not persistently exciting"):
        tfest(u, y, DT, 3, 1)
    with pytest.raises(NotPersistentlyExcitingError, match="not persistently exciting"):
        tfest(*remove_means(u, y), DT, 3, 1)


def test_hankel_singular_values_of_eq_3_48_are_table_3_1():
    r = order_reduction_test(G_ELM)
    assert r.hsv == pytest.approx([1440, 294, 73], abs=4)
    assert not r.reducible
