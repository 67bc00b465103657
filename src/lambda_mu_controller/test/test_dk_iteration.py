"""D-K iteration, verified H∞ K-step, D-scale fits, reduction and discretisation."""

import control as ct
import numpy as np
import pytest

from lambda_mu_controller.dkiteration import dk_iteration, scaled_plant
from lambda_mu_controller.dscale_fit import fit_dscale, log_fit_error
from lambda_mu_controller.example_model import example_plant
from lambda_mu_controller.hinf import HinfError, closed_loop, hinf_synthesis, is_stable
from lambda_mu_controller.mu import frequency_response, full_block, mu_frequency
from lambda_mu_controller.postprocess import reduce_controller, sampled_loop_check
from lambda_mu_controller.thesis_design import thesis_problem

OMEGA = np.logspace(-3, 3, 40)


@pytest.fixture(scope="module")
def example_problem():
    ex = example_plant()
    return thesis_problem(ex["G_n"], ex["G_d_n"], ex["W_G"], ex["W_Gd"])


@pytest.fixture(scope="module")
def example_dk(example_problem):
    p = example_problem
    return dk_iteration(p.P, 1, 1, p.rp_structure, OMEGA, max_iter=4, max_d_order=4, progress=None)


def distillation_problem():
    """Skogestad & Postlethwaite's distillation column (Sec. 8.12): diagonal input uncertainty."""
    s = ct.tf("s")
    G = ct.ss(ct.tf([[[87.8], [-86.4]], [[108.2], [-109.6]]], [[[75, 1], [75, 1]], [[75, 1], [75, 1]]]))
    G = ct.minreal(G, verbose=False)
    wI = ct.ss((s + 0.2) / (0.5 * s + 1))
    wP = ct.ss((s / 2 + 0.05) / (s + 1e-4))
    WI = ct.append(wI, wI)
    WP = ct.append(wP, wP)
    Gs = ct.ss(G.A, G.B, G.C, G.D, inputs=["up0", "up1"], outputs=["y0", "y1"], name="G")
    blocks = [
        Gs,
        ct.ss(WI.A, WI.B, WI.C, WI.D, inputs=["u0", "u1"], outputs=["zi0", "zi1"], name="WI"),
        ct.ss(WP.A, WP.B, WP.C, WP.D, inputs=["e0", "e1"], outputs=["zp0", "zp1"], name="WP"),
        ct.summing_junction(["u0", "wi0"], "up0", name="s0"),
        ct.summing_junction(["u1", "wi1"], "up1", name="s1"),
        ct.summing_junction(["y0", "d0"], "e0", name="s2"),
        ct.summing_junction(["y1", "d1"], "e1", name="s3"),
        ct.summing_junction(["-e0"], "v0", name="s4"),
        ct.summing_junction(["-e1"], "v1", name="s5"),
    ]
    P = ct.interconnect(
        blocks,
        inplist=["wi0", "wi1", "d0", "d1", "u0", "u1"],
        outlist=["zi0", "zi1", "zp0", "zp1", "v0", "v1"],
    )
    # D12 = [W_I(∞) I; 0] and D21 = −I already have full rank: no regularisation needed
    return ct.ss(P.A, P.B, P.C, P.D), (full_block(1), full_block(1), full_block(2, 2))


def test_hinf_synthesis_stabilises_and_backs_off(example_problem):
    P = example_problem.P
    r = hinf_synthesis(P, 1, 1)
    assert is_stable(r.closed_loop)
    assert r.gamma == pytest.approx(ct.norm(closed_loop(P, r.K, 1, 1), "inf"), rel=1e-6)
    assert r.gamma <= r.gamma_synth * (1 + 1e-3)
    # demand a better-conditioned synthesis than the optimum gives: re-synthesis at a larger γ
    tight = 10 * float(np.min(r.rcond))
    try:
        r2 = hinf_synthesis(P, 1, 1, rcond_min=tight)
    except HinfError:
        pass
    else:
        assert r2.gamma_synth > r2.gamma_opt
        assert is_stable(r2.closed_loop)
        assert float(np.min(r2.rcond)) >= tight
        assert r2.attempts[0][1] == "ill-conditioned"
    with pytest.raises(HinfError):
        hinf_synthesis(P, 1, 1, rcond_min=2.0)


def test_dscale_fit_recovers_a_rational_magnitude():
    s = ct.tf("s")
    true = 2.0 * (s + 0.5) * (s + 8) / ((s + 2) * (s + 20))
    mag = np.abs(np.asarray(true(1j * OMEGA)))
    fit = fit_dscale(OMEGA, mag, max_order=5, tol=0.01)
    assert fit.order <= 2
    assert log_fit_error(fit.sys, OMEGA, mag) < 0.01
    assert np.all(fit.sys.poles().real < 0) and np.all(fit.sys.zeros().real < 0)
    # a constant needs order 0
    assert fit_dscale(OMEGA, np.full(OMEGA.size, 3.0)).order == 0


def test_scaled_plant_with_unit_scales_is_the_plant(example_problem):
    p = example_problem
    Ps = scaled_plant(p.P, p.rp_structure, [1.0, 1.0, 1.0], 1, 1)
    np.testing.assert_allclose(frequency_response(Ps, [0.3]), frequency_response(p.P, [0.3]), rtol=1e-12)


def test_dk_on_example_design_model(example_problem, example_dk, capsys):
    p, r = example_problem, example_dk
    first = r.iterations[0].mu_peak
    assert r.mu_peak <= first * (1 + 1e-9)
    assert r.mu_peak < 0.95 * first  # D scales actually help on this problem
    N = closed_loop(p.P, r.K, 1, 1)
    assert is_stable(N)
    # the reported peak is the μ of the unscaled loop
    assert mu_frequency(N, p.rp_structure, r.mu.omega, lower=False, refine=False).peak_upper == pytest.approx(
        r.mu_peak, rel=1e-6
    )
    assert r.gamma >= r.mu_peak * (1 - 1e-3)  # γ of the scaled problem bounds μ
    with capsys.disabled():
        print("\nexample D-K:", [(round(i.gamma, 4), round(i.mu_peak, 4), i.d_orders, i.k_order) for i in r.iterations])


def test_dk_prints_progress(example_problem, capsys):
    p = example_problem
    dk_iteration(p.P, 1, 1, p.rp_structure, OMEGA[::2], max_iter=1)
    out = capsys.readouterr().out
    assert "gamma=" in out and "mu_peak=" in out and "D orders=" in out and "K order=" in out and "time=" in out


def test_dk_on_textbook_mimo_problem():
    P, structure = distillation_problem()
    om = np.logspace(-3, 2, 30)
    r = dk_iteration(P, 2, 2, structure, om, max_iter=3, max_d_order=3, progress=None)
    assert is_stable(closed_loop(P, r.K, 2, 2))
    assert r.mu_peak <= r.iterations[0].mu_peak * (1 + 1e-9)
    # Skogestad & Postlethwaite report μ_RP ≈ 0.97 after D-K; a short run must be near
    assert r.iterations[0].mu_peak == pytest.approx(1.18, abs=0.01)  # textbook: 1.1818
    assert r.mu_peak < 1.06  # textbook (Skogestad & Postlethwaite, Table 8.2): 1.024 after one D-step
    print("distillation D-K:", [(round(i.gamma, 3), round(i.mu_peak, 3)) for i in r.iterations])


def test_reduction_and_sampled_loop(example_problem, example_dk):
    p = example_problem
    red = reduce_controller(p.P, example_dk.K, 1, 1, p.rp_structure, OMEGA)
    assert red.order < example_dk.K.nstates
    assert red.mu_peak <= red.mu_peak_full * 1.02 + 1e-12
    assert is_stable(closed_loop(p.P, red.K, 1, 1))
    samp = sampled_loop_check(p.P, red.K, 1, 1, p.rp_structure, OMEGA, 0.01)
    assert samp.stable and samp.ok
    assert samp.K_d.dt == 0.01
    # Tustin keeps the low-frequency controller gain
    k_c = complex(red.K(1j * 0.05))
    k_d = complex(samp.K_d(np.exp(1j * 0.05 * 0.01)))
    assert k_d == pytest.approx(k_c, rel=1e-3)
