"""Compressor map from first principles (Eqs. 2.22-2.56): MODEL II, MODEL I, validity."""

import math

import numpy as np
import pytest

from lambda_model.compressor import CompressorMap, OutOfMapError, model2_pressure_ratio
from lambda_model.parameters import load_parameters

RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def p():
    return load_parameters()


@pytest.fixture(scope="module")
def cmap(p):
    return CompressorMap.from_parameters(p)


def test_covers_20_to_40_krpm_without_nan(cmap):
    lo, hi = cmap.speed_range
    assert lo <= 20000 * RPM and hi >= 40000 * RPM
    N = np.linspace(20000, 40000, 41) * RPM
    Pi_lo, Pi_hi = cmap.pressure_ratio_range(N)
    for n, a, b in zip(N, Pi_lo, Pi_hi, strict=True):
        Pi = np.linspace(a, b, 25)
        m = cmap.mass_flow(Pi, np.full_like(Pi, n))  # raises if anything is outside
        assert np.all(np.isfinite(m)) and np.all(m > 0)
        assert np.all(np.diff(m) <= 1e-12)  # stable branch: flow falls as the pressure ratio rises
    assert np.all(np.diff(Pi_hi) > 0)  # speed lines rise with speed


def test_model1_inverts_model2(cmap):
    N = 30000 * RPM
    for Pi in (1.2, 1.3, 1.4):
        m = cmap.mass_flow(Pi, N)
        assert cmap.pressure_ratio(m, N) == pytest.approx(Pi, abs=2e-3)


def test_model2_table_matches_the_equations(p, cmap):
    m, N = 0.2, 33000 * RPM
    Pi, eta, _ = model2_pressure_ratio(m, N, p.compressor, p.gas, p.ambient, p.intake.A_duct)
    assert cmap.pressure_ratio(m, N) == pytest.approx(float(Pi), abs=3e-3)
    assert cmap.efficiency(m, N) == pytest.approx(float(eta), abs=5e-3)


def test_losses_and_efficiency_physical(p):
    c = p.compressor
    m = np.array([0.1, 0.2, 0.3])
    N = 35000 * RPM
    Pi, eta, parts = model2_pressure_ratio(m, N, c, p.gas, p.ambient, p.intake.A_duct)
    assert np.all((eta > 0.5) & (eta < 0.85))
    for k in ("dh_i", "dh_fil", "dh_mix", "dh_vld"):
        assert np.all(parts[k] >= 0), k
    # the real pressure ratio is below the loss-free, slip-free Euler compression (2.31, 2.49)
    U2 = N * c.D2 / 2
    g = p.gas.gamma_a
    Pi_euler = (1 + U2**2 / (p.gas.cp_a * p.ambient.T_amb)) ** (g / (g - 1))
    assert np.all((Pi > 1.0) & (Pi < Pi_euler))
    # efficiency (2.45) from the loss parts
    dh = parts["dh_ideal"]
    loss = parts["dh_i"] + parts["dh_fil"] + parts["dh_mix"] + parts["dh_vld"]
    expect = dh / (dh + loss) - c.d_eta_clearance - c.d_eta_backflow - c.d_eta_volute
    np.testing.assert_allclose(eta, expect, rtol=1e-6)
    # friction grows with the square of the flow (2.36-2.37), roughly
    assert parts["dh_fil"][2] > 4 * parts["dh_fil"][0]


def test_outside_the_map_is_flagged_not_extrapolated(cmap):
    N = 30000 * RPM
    lo, hi = cmap.pressure_ratio_range(N)
    with pytest.raises(OutOfMapError):
        cmap.mass_flow(float(hi) + 0.05, N)  # surge side
    with pytest.raises(OutOfMapError):
        cmap.mass_flow(float(lo) - 0.02, N)  # beyond the high-flow end
    with pytest.raises(OutOfMapError):
        cmap.mass_flow(1.1, 5000 * RPM)  # speed below the table
    m, ok = cmap.mass_flow_flagged(np.array([1.3, float(hi) + 0.05]), np.array([N, N]))
    assert ok.tolist() == [True, False]
    assert np.all(np.isfinite(m))
    assert np.isnan(cmap.mass_flow(float(hi) + 0.05, N, check=False))


def test_power_and_outlet_temperature(cmap, p):
    m, Pi, eta = 0.2, 1.5, 0.75
    g = p.gas.gamma_a
    T_c = p.ambient.T_amb * (1 + (Pi ** ((g - 1) / g) - 1) / eta)  # 2.16
    assert cmap.outlet_temperature(Pi, eta) == pytest.approx(T_c)
    assert cmap.power(m, Pi, eta) == pytest.approx(m * p.gas.cp_a * (T_c - p.ambient.T_amb))  # 2.56


def test_tables_cached(p):
    assert CompressorMap.from_parameters(p).tables is CompressorMap.from_parameters(p).tables
