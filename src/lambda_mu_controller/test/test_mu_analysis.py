"""Closed-loop analyses: NP, RS with a verified destabilising Δ(s), RP, degradation curve, sensitivity."""

import control as ct
import numpy as np
import pytest

from lambda_mu_controller.analysis import (
    block_sensitivity,
    close_loop_with,
    degradation_curve,
    destabilizing_perturbation,
    nominal_performance,
    partition,
    realize_complex_gain,
    robust_performance,
    robust_stability,
)
from lambda_mu_controller.hinf import closed_loop
from lambda_mu_controller.mu import full_block

OMEGA = np.logspace(-2, 2, 40)


@pytest.fixture(scope="module")
def siso_loop():
    """SISO loop with multiplicative input uncertainty; N inputs [w_I, d], outputs [z_I, z_P]."""
    s = ct.tf("s")
    G = 3.0 / ((2 * s + 1) * (0.1 * s + 1))
    K = ct.tf([1.5 * 0.8, 1.5 * 0.8 * 0.5], [1, 0.01]) * ct.tf([1], [0.02, 1])
    wI = (s + 0.2) / (0.5 * s + 1)
    wP = (s / 2 + 0.05) / (s + 0.01)
    S = ct.feedback(1, G * K)
    T = ct.feedback(G * K, 1)
    N = ct.ss(ct.combine_tf([[-wI * T, -wI * K * S], [wP * S * G, wP * S]]))
    N = ct.minreal(N, verbose=False)
    return {"N": N, "G": G, "K": K, "wI": wI, "wP": wP, "S": S, "T": T}


def test_realize_complex_gain_is_allpass_with_target_value():
    for c in (0.7 + 0.4j, -1.2 + 0.1j, -0.3 - 0.9j, 0.5 - 0.5j):
        d = realize_complex_gain(c, 2.0)
        assert complex(d(2.0j)) == pytest.approx(c, rel=1e-12)
        assert ct.norm(d, "inf") == pytest.approx(abs(c), rel=1e-6)
        assert np.all(d.poles().real < 0)


def test_robust_stability_margin_and_destabilising_perturbation(siso_loop):
    N = siso_loop["N"]
    rs = robust_stability(N, [full_block(1)], (1, 1), OMEGA)
    # SISO: μ(N11) = |w_I T|, margin = 1/‖w_I T‖∞
    wIT = ct.norm(siso_loop["wI"] * siso_loop["T"], "inf")
    assert rs.peak_upper == pytest.approx(wIT, rel=1e-4)
    assert rs.margin == pytest.approx(1 / rs.peak_upper)
    # Δ(s) of size 1/μ closes the loop with a pole at ±jω_c: robust stability is lost there
    assert rs.verified, rs.pole_distance
    assert ct.norm(rs.delta_sys, "inf") == pytest.approx(rs.margin_upper, rel=1e-6)
    cl = close_loop_with(partition(N, (1, 1))[0], rs.delta_sys)
    assert np.min(np.abs(cl.poles() - 1j * rs.omega_critical)) < 1e-5
    # a slightly smaller perturbation keeps the loop stable
    cl_small = close_loop_with(partition(N, (1, 1))[0], 0.9 * rs.delta_sys)
    assert np.max(cl_small.poles().real) < 0


def test_destabilising_perturbation_mimo_full_block():
    rng = np.random.default_rng(4)
    A = -np.diag([1.0, 2.0, 3.0])
    N11 = ct.ss(A, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), 0.5 * rng.standard_normal((2, 2)))
    rs = robust_stability(ct.ss(N11), [full_block(2, 2)], (2, 2), OMEGA)
    assert rs.verified
    assert rs.peak_upper == pytest.approx(rs.peak_lower, rel=1e-6)


def test_robust_and_nominal_performance(siso_loop):
    N = siso_loop["N"]
    rp = robust_performance(N, [full_block(1)], full_block(1), OMEGA)
    wIT = np.abs(np.asarray((siso_loop["wI"] * siso_loop["T"])(1j * rp.mu.omega)))
    wPS = np.abs(np.asarray((siso_loop["wP"] * siso_loop["S"])(1j * rp.mu.omega)))
    np.testing.assert_allclose(rp.mu.upper, wIT + wPS, rtol=1e-6)
    npf = nominal_performance(N, (1, 1), OMEGA)
    assert npf.hinf_norm == pytest.approx(ct.norm(siso_loop["wP"] * siso_loop["S"], "inf"), rel=1e-6)
    assert rp.peak_upper > npf.hinf_norm


def test_degradation_curve_meets_rp_margin(siso_loop):
    N = siso_loop["N"]
    rp = robust_performance(N, [full_block(1)], full_block(1), OMEGA, lower=False)
    rs = robust_stability(N, [full_block(1)], (1, 1), OMEGA, verify=False)
    om = np.unique(np.concatenate([OMEGA[::4], [rp.omega_peak]]))
    beta = np.array([0.0, 0.5 / rp.peak_upper, 1.0 / rp.peak_upper, 1.02 * rs.margin])
    b, g = degradation_curve(N, [full_block(1)], (1, 1), om, beta)
    # β = 0: nominal performance; monotone; crosses 1/β at β = 1/μ_RP; infinite beyond the RS margin
    assert g[0] == pytest.approx(nominal_performance(N, (1, 1), om).sigma.max(), rel=1e-4)
    assert np.all(np.diff(g[:3]) > 0)
    assert g[2] == pytest.approx(rp.peak_upper, rel=1e-4)
    assert np.isinf(g[3])


def test_block_sensitivity_two_blocks():
    """Enlarging a block can only shrink the RP margin; the unused block has no effect."""
    rng = np.random.default_rng(5)
    M = ct.ss(-np.diag([1.0, 3.0]), rng.standard_normal((2, 3)), rng.standard_normal((3, 2)), np.zeros((3, 3)))
    # make block 2 (second input/output) decoupled from everything
    D = np.asarray(M.D).copy()
    B = np.asarray(M.B).copy()
    C = np.asarray(M.C).copy()
    B[:, 1] = 0.0
    C[1, :] = 0.0
    M = ct.ss(M.A, B, C, D)
    res = block_sensitivity(M, [full_block(1), full_block(1)], full_block(1), (2, 2), OMEGA)
    assert res[0]["change"] < 0
    assert res[1]["change"] == pytest.approx(0.0, abs=1e-9)


def test_closed_loop_lft_convention():
    # F_l(P, K) with u = K y (positive feedback): P = [[0, 1], [1, -g]] gives K/(1 + gK)
    P = ct.ss([], [], [], [[0.0, 1.0], [1.0, -2.0]])
    K = ct.ss([], [], [], [[3.0]])
    assert float(closed_loop(P, K, 1, 1).D[0, 0]) == pytest.approx(3.0 / (1 + 6.0))
    assert destabilizing_perturbation(np.array([[0.5 + 0.5j]]), 1.0, [full_block(1)]).nstates >= 1
