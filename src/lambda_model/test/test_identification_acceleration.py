"""Acceleration model family from load steps and its multiplicative weight (Sec. 3.9, 3.10.3)."""

import control
import numpy as np
import pytest
import scipy.signal as sig

from lambda_model.identification import identify_acceleration_model, relative_errors, uncertainty_cover
from lambda_model.identification.acceleration import segment_load_steps, uncertain_step_responses

DT = 0.01  # s
# "True" responses dN_e/dt / Delta M_req = -b s / (s^2 + 2 zeta w s + w^2) [rad/s^2 per N*m]:
# the governor restores the speed, so the acceleration returns to zero; larger steps respond
# more slowly and less damped (the non-linearity the family stands for)
TRUE = [(0.30, 2.0, 0.70), (0.33, 1.8, 0.60), (0.37, 1.6, 0.50), (0.42, 1.45, 0.45)]
STEPS_NM = [50.0, 100.0, 150.0, 200.0]


def _true_tf(b, w, z):
    return control.tf([-b, 0.0], [1.0, 2 * z * w, w * w])


@pytest.fixture(scope="module")
def run():
    """One run, 300 N*m base load, four steps of 10 s each, measured acceleration at 40 dB SNR."""
    rng = np.random.default_rng(5)
    t = np.arange(4 * 1200) * DT
    M = np.full_like(t, 300.0)
    a = np.zeros_like(t)
    for k, ((b, w, z), dM) in enumerate(zip(TRUE, STEPS_NM, strict=True)):
        lo, hi = k * 1200, (k + 1) * 1200
        tk = t[lo:hi] - t[lo]
        u = np.where(tk >= 2.0, dM, 0.0)
        _, y, _ = sig.lsim(([-b, 0.0], [1.0, 2 * z * w, w * w]), u, tk, interp=False)
        M[lo:hi] = 300.0 + u
        a[lo:hi] = y + rng.normal(0.0, np.std(y) / 100.0, len(y))
        # between steps the brake returns to the base load at the next segment's start;
        # the segment boundary itself is a (negative) jump that segment_load_steps must skip
    return t, M, a


def test_segmentation_and_family_cover_every_member(run):
    t, M, a = run
    steps = [s for s in segment_load_steps(t, M, a, min_step_Nm=10.0, pre_s=1.9) if s.step_Nm > 0]
    assert [s.step_Nm for s in steps] == pytest.approx(STEPS_NM)
    omega = np.logspace(-2, 2, 200)
    model = identify_acceleration_model(steps, 2, 1, zeros_at_origin=1, weight_order=4, omega=omega)
    # every member is identified: poles within 2 % of the truth
    for g, true in zip(model.family, TRUE, strict=True):
        assert np.sort_complex(g.poles) == pytest.approx(np.sort_complex(_true_tf(*true).poles()), rel=0.02)
        assert g.num[-1] == 0.0  # the zero at the origin is structural
    # the nominal is a middle member (not an extreme one), as the thesis chooses
    assert model.nominal_index in (1, 2)
    W = model.weight
    assert np.all(W.poles().real < 0) and np.all(W.zeros().real < 0)  # stable, minimum phase
    Wm = np.abs(W(1j * omega))
    l = relative_errors([g.tf() for g in model.family], model.nominal, omega)
    assert np.all(Wm >= l.max(axis=0))
    # and not a trivially large bound: within a factor 1.5 of the largest relative error
    print("weight/bound: max", (Wm / l.max(axis=0)).max(), "median", np.median(Wm / l.max(axis=0)))
    assert np.median(Wm / l.max(axis=0)) < 1.5
    # Eq. (3.58): each member is G_nom (1 + W Delta_k) with |Delta_k(jw)| <= 1 on the grid
    g0 = model.nominal(1j * omega)
    for g in model.family:
        delta = (g.tf()(1j * omega) / g0 - 1.0) / W(1j * omega)
        assert np.all(np.abs(delta) <= 1.0)
    # Fig. 3.12 helper: delta = 0 is the nominal's step response, the others spread around it
    ts = np.arange(0, 10, DT)
    env = uncertain_step_responses(model, ts, deltas=[-1.0, 0.0, 1.0])
    y0 = control.step_response(model.nominal, ts).outputs.reshape(-1)
    assert env[1] == pytest.approx(y0, abs=1e-9)
    assert np.all(env.min(axis=0) <= y0 + 1e-12) and np.all(env.max(axis=0) >= y0 - 1e-12)


def test_cover_of_a_family_with_resonances():
    nom = control.tf([4.0], [1.0, 0.8, 4.0])
    fam = [
        control.tf([4.0 * k], [1.0, 2 * z * w, w * w])
        for k, w, z in ((0.9, 1.8, 0.15), (1.1, 2.3, 0.25), (1.05, 2.0, 0.1))
    ]
    omega = np.logspace(-2, 2, 300)
    l = relative_errors(fam + [nom], nom, omega).max(axis=0)
    weights = {}
    for order in (0, 3, 5):
        W = weights[order] = uncertainty_cover(fam + [nom], nom, order, omega)
        Wm = np.abs(W(1j * omega))
        assert np.all(Wm >= l)
        if order:
            assert np.all(W.poles().real < 0) and np.all(W.zeros().real < 0)
    # a higher order hugs the bound more tightly than a constant
    W0, W5 = weights[0], weights[5]
    assert np.max(np.abs(W5(1j * omega)) / l) < 1.5
    assert np.mean(np.log(np.abs(W5(1j * omega)) / l)) < 0.5 * np.mean(np.log(np.abs(W0(1j * omega)) / l))


def test_cover_accepts_frequency_responses():
    omega = np.logspace(-1, 1, 50)
    g0 = 1.0 / (1j * omega + 1.0)
    fam = [1.2 / (1j * omega + 1.0), 0.9 / (0.5j * omega + 1.0)]
    W = uncertainty_cover(fam, g0, 2, omega)
    assert np.all(np.abs(W(1j * omega)) >= relative_errors(fam, g0, omega).max(axis=0))
