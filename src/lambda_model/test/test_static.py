"""Static model of Ch. 4: matches, static lambda and its band, against the plant's equilibria."""

import math

import numpy as np
import pytest

from lambda_model.parameters import load_parameters
from lambda_model.static import RPM, Delta, StaticModel, lambda_band


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def sm(params):
    return StaticModel(params)


def test_fuel_flow_is_willans_closed_form(params, sm):
    # 4.16 with the dimensional correction: m_f = (M + M_loss) omega / (H_LV ew)
    w = 1600 * RPM
    V_d = params.engine.V_d
    M_loss = params.willans.p_ml * V_d / (4 * math.pi)  # at the reference speed c_m/c_m,ref = 1
    expected = (300.0 + M_loss) * w / (params.fuel.H_LV * params.willans.ew)
    assert sm.fuel_flow(w, 300.0) == pytest.approx(expected, rel=1e-12)
    up = StaticModel(params, Delta(delta_ew=0.1))
    assert up.fuel_flow(w, 300.0) == pytest.approx(expected / 1.1, rel=1e-12)
    assert sm.torque(w, expected) == pytest.approx(300.0, rel=1e-12)


@pytest.mark.parametrize("M", [100.0, 300.0, 500.0])
def test_balances_hold_and_lambda_is_the_air_fuel_ratio(sm, params, M):
    pt = sm.solve(1600.0, M_req=M)
    assert pt.converged and pt.in_map
    assert pt.m_c == pytest.approx(pt.m_e, rel=1e-9)  # 4.1/4.3
    assert pt.m_t == pytest.approx(pt.m_e + pt.m_f, rel=1e-6)  # 4.6
    assert pt.P_t == pytest.approx(pt.P_c, rel=1e-6)  # 4.5
    assert pt.T_im == pytest.approx(pt.T_ac, abs=1e-6)  # 4.2
    assert pt.lambda_ == pytest.approx(pt.m_e / (pt.m_f * params.fuel.AFR_st), rel=1e-12)  # 4.23
    assert pt.M_req == pytest.approx(M, rel=1e-9)


def test_static_model_reproduces_the_plant_equilibrium(params, sm):
    plant_mod = pytest.importorskip("lambda_model.plant")
    plant = plant_mod.HybridPlant(params, noise=False)
    for M in (150.0, 450.0):
        y = plant.steady_state(1600.0, M, 0.0)
        pt = sm.solve(1600.0, M_req=M)
        print(f"M={M}: N_tc {pt.N_tc / RPM:.1f} vs plant {y['N_tc'] / RPM:.1f} rpm, lambda {pt.lambda_:.4f}")
        assert pt.N_tc == pytest.approx(y["N_tc"], rel=1e-6)
        assert pt.p_im == pytest.approx(y["p_im"], rel=1e-6)
        assert pt.lambda_ == pytest.approx(y["lambda_cyl"], rel=1e-6)


def test_coem_quadratic_is_accurate(sm):
    # 4.4: the quadratic is "not even distinguishable" from the exact match (Fig. 4.1)
    N = np.linspace(2400.0, 3900.0, 9)
    c, err = sm.coem_quadratic(1600 * RPM, N)
    print(f"f_coem quadratic at 1600 rpm: coefficients {c}, max relative error {err:.2e}")
    assert err < 5e-3
    p = sm.f_coem(1600 * RPM, N)
    assert np.all(np.diff(p) > 0)  # more boost at higher turbo speed


def test_tcem_and_lambda_trends(params, sm):
    w = 1600 * RPM
    mf = np.array([2e-3, 3e-3, 4e-3, 5e-3])
    N_tc = np.array([sm.f_tcem(w, m) for m in mf])
    assert np.all(np.diff(N_tc) > 0)  # more fuel, more exhaust enthalpy, faster turbo (Fig. 4.2)
    worn = StaticModel(params, Delta(delta_eta_is_t=-0.1))
    assert worn.f_tcem(w, 4e-3) < sm.f_tcem(w, 4e-3)  # a deteriorated turbine spins slower (3.57)
    lam = sm.lambda_static(1600.0, [100.0, 250.0, 400.0, 550.0])
    assert np.all(np.diff(lam) < 0)  # lambda falls with load (Fig. 4.3)


def test_lambda_band_contains_the_nominal(params):
    M = np.array([150.0, 350.0, 500.0])
    nom, lo, hi = lambda_band(params, 1600.0, M)
    print("static lambda band at 1600 rpm:", np.c_[M, lo, nom, hi])
    assert np.all(lo < nom) and np.all(nom < hi)
    assert np.all((hi - lo) / nom > 0.05)  # +-10 % ew and +-20 % p_ml give a visible band
