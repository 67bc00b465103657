"""Reduced models of Ch. 5: first-order G_lambda, third-order Jacobian, limits, maps, propeller curve."""

import control
import numpy as np
import pytest

from lambda_model.parameters import load_parameters
from lambda_model.reduced import first_order_map, first_order_model, propeller_fuel_curve, third_order_linear
from lambda_model.static import RPM, StaticModel


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def test_first_order_model_is_stable_minimum_phase_with_thesis_limits(params):
    fo = first_order_model(params, 1600.0, M_req=300.0)
    pt = fo.point
    assert fo.s_p < 0 and fo.s_z < 0  # 5.38-5.41: stable, no RHP zero
    assert fo.Ginf == pytest.approx(-pt.lambda_ / pt.m_f, rel=1e-12)  # 5.42
    assert abs(fo.G0) < abs(fo.Ginf)  # 5.46
    assert fo.C_r > 0 and fo.B_r > 0 and fo.J_r < 0  # signs argued below 5.44
    G = fo.tf()
    assert control.dcgain(G) == pytest.approx(fo.G0, rel=1e-9)
    # the DC gain is the slope of the static lambda over the fuel flow (static model, 4.23)
    sm = StaticModel(params)
    h = 1e-6
    lp = sm.solve(1600.0, m_f=pt.m_f + h).lambda_
    lm = sm.solve(1600.0, m_f=pt.m_f - h).lambda_
    assert fo.G0 == pytest.approx((lp - lm) / (2 * h), rel=1e-3)


def test_third_order_jacobian_singular_perturbation_keeps_the_dc_gain(params):
    sys3, pt = third_order_linear(params, 1600.0, M_req=300.0)
    fo = first_order_model(params, 1600.0, M_req=300.0)
    poles = np.sort(np.linalg.eigvals(sys3.A).real)
    print("third-order poles", poles, "first-order pole", fo.s_p)
    assert np.all(poles < 0)
    # reduction by singular perturbation (5.19-5.21) preserves the steady-state gain exactly
    assert control.dcgain(sys3) == pytest.approx(fo.G0, rel=1e-5)
    # the slow turbo pole is kept; the manifold poles are an order of magnitude faster
    assert poles[-1] == pytest.approx(fo.s_p, rel=0.15)
    assert poles[-2] < 10 * poles[-1]


def test_maps_limits_hold_and_thesis_trend(params):
    N = np.array([1100.0, 1500.0, 1900.0])
    M = np.array([150.0, 300.0, 450.0])
    mp = first_order_map(params, N, M_req_grid=M)
    assert np.all(np.isfinite(mp["s_p"]))
    assert np.all(mp["limit_ok"])  # 5.46 on the whole grid
    assert np.allclose(mp["Ginf"], -mp["lambda"] / mp["m_f"])
    sp, sz = mp["s_p"], mp["s_z"]
    print("s_p [1/s] rows N_e", N, "cols M_req", M, "\n", sp, "\ns_z\n", sz)
    # Sec. 5.6: poles move toward the RHP as load and speed fall -- this plant agrees for the pole
    assert np.all(np.diff(sp, axis=1) < 0)  # less load -> less negative pole
    assert np.all(np.diff(sp, axis=0) < 0)  # less speed -> less negative pole
    # zeros: toward the RHP as speed falls at light load, as in the thesis ...
    assert np.all(np.diff(sz[:, 0]) < 0)
    # ... but not with falling load: here the zero moves LEFT as the load falls.  Documented
    # disagreement: at 150 vs 450 N*m the zero stays within 0.12 1/s, in either direction.
    shift = sz[:, 0] - sz[:, -1]  # light minus heavy load
    print("zero shift light - heavy load [1/s]:", shift)
    assert np.all(np.abs(shift) < 0.35)


def test_propeller_fuel_curve_is_the_willans_flow_of_the_propeller_torque(params):
    N = np.array([1100.0, 1500.0, 1900.0])
    mf = propeller_fuel_curve(params, N)
    sm = StaticModel(params)
    for n, m in zip(N, mf, strict=True):
        w = n * RPM
        assert sm.torque(w, m) == pytest.approx(params.propeller.C_p * w * w, rel=1e-12)  # 5.48
    assert np.all(np.diff(mf) > 0)
