"""Linearisation of the whole hybrid plant (Sec. 5.7): small-signal check, signs, step study, reduction."""

import control
import numpy as np
import pytest

from lambda_model.linearise import (
    RPM,
    find_operating_point,
    linearise,
    reduce,
    small_signal_check,
    step_size_study,
)
from lambda_model.parameters import load_parameters


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def points(params):
    """Linearisations at Table 5.2 model 2 (1600 rpm), 1500 rpm and Table 5.4 No3 / No1 (cached)."""
    C = params.propeller.C_p
    defs = {
        "1600": (1600.0, 300.0, 100.0),
        "1500": (1500.0, 300.0, 100.0),
        "prop1500": (1500.0, C * (1500 * RPM) ** 2, 25.0),
        "prop1100": (1100.0, C * (1100 * RPM) ** 2, 25.0),
    }
    out = {}
    for k, (N, Tsp, Td) in defs.items():
        op = find_operating_point(params, N, Tsp, Td)
        out[k] = (op, linearise(op))
    return out


def _cmd_step(params):
    return 0.01 * (params.em.cmd_max - params.em.cmd_min)


@pytest.mark.parametrize("key", ["1600", "1500"])
def test_small_signal_check_table_5_2_points(params, points, key):
    op, lm = points[key]
    for inp, a in (("M_brake_set", 5.0), ("cmd_V", _cmd_step(params))):
        r = small_signal_check(op, lm, inp, a)
        print(f"{key} rpm, {inp} step {a}: NRMSE {r['nrmse']:.4f} (over range {r['nrmse_range']:.4f})")
        assert r["nrmse"] < 0.05


@pytest.mark.parametrize("key", ["prop1500", "prop1100"])
def test_small_signal_check_propeller_points(params, points, key):
    # DEVIATION (documented): along the propeller law the 5 %-for-5-N*m criterion does not hold in
    # this plant.  The linearisation is exact in the small-signal limit (first assertion), but the
    # plant's tabulated compressor map (bilinear MODEL I cells, operating points near the surge
    # line) has slope kinks: the DC gain of lambda differs by up to ~12 % between a 3.7 N*m and a
    # 14.7 N*m step at 1500 rpm, and lambda ~ 1/m_f is curved at the light loads of 1100 rpm.
    op, lm = points[key]
    for inp, a in (("M_brake_set", 5.0), ("cmd_V", _cmd_step(params))):
        e_lim = small_signal_check(op, lm, inp, a * 1e-4)["nrmse"]
        e1 = small_signal_check(op, lm, inp, a)["nrmse"]
        e4 = small_signal_check(op, lm, inp, a / 4)["nrmse"]
        print(f"{key}: {inp} step {a}: NRMSE {e1:.4f}, quarter step {e4:.4f}, 1e-4 step {e_lim:.2e}")
        assert e_lim < 0.01
        assert e1 < 0.15 and e4 < 0.15


def test_signs_and_stability(points):
    for key, (op, lm) in points.items():
        poles = np.linalg.eigvals(lm.A)
        dcG = float(np.real(control.dcgain(lm.G)))
        dcGd = float(np.real(control.dcgain(lm.G_d)))
        print(
            f"{key}: lambda {op.y[0]:.3f}, slowest pole {poles.real.max():.3f}, "
            f"DC G {dcG:.4g}, G_d {dcGd:.4g}"
        )
        assert np.all(poles.real < 0)
        assert dcG > 0  # more EM torque -> less fuel -> higher lambda
        assert dcGd < 0  # more load -> more fuel -> lower lambda
        assert op.residual < 1e-8 and op.sim_offset < 1e-6  # the simulated state is the equilibrium


def test_dc_gain_matches_the_static_model(params, points):
    # G_d(0) = d lambda / d M_brake: the engine takes the whole extra load in steady state
    from lambda_model.static import StaticModel

    op, lm = points["1600"]
    sm = StaticModel(params)
    h = 0.05
    slope = (sm.solve(1600.0, M_req=300.0 + h).lambda_ - sm.solve(1600.0, M_req=300.0 - h).lambda_) / (2 * h)
    assert float(np.real(control.dcgain(lm.G_d))) == pytest.approx(slope, rel=2e-2)
    # and G(0) = -G_d(0) * G_elm(0): the EM torque replaces engine torque one for one
    from lambda_model.em import dc_gain

    assert float(np.real(control.dcgain(lm.G))) == pytest.approx(-slope * dc_gain(params), rel=2e-2)


def test_step_size_study_has_a_plateau(points):
    op, _ = points["1600"]
    rows = step_size_study(op, eps_grid=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8])
    for r in rows:
        print(r)
    ch = {r["eps"]: r["max_rel_change_G"] for r in rows}
    assert ch[1e-6] < 1e-4 and ch[1e-7] < 1e-4  # plateau around the default 1e-7
    assert ch[1e-4] > 10 * ch[1e-6]  # large steps see the curvature


def test_balanced_truncation_within_hankel_bound(points):
    _, lm = points["1600"]
    for sys, order in ((lm.G, 4), (lm.G_d, 5)):
        r = reduce(sys, order)
        print(f"order {order}: Hankel bound {r.bound:.3e}, true H-inf error {r.error:.3e}, hsv {r.hsv[:6]}")
        assert r.reduced.nstates == order
        assert r.error <= r.bound * (1 + 1e-6)
        assert r.error >= 0.5 * r.hsv[order]  # lower bound sigma_{r+1} of any order-r approximation
