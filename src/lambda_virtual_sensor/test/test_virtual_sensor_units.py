"""Observer bounds, input rejection and configuration validation of the pure cores."""

from __future__ import annotations

import functools
import math

import pytest

from lambda_model.parameters import load_parameters
from lambda_virtual_sensor.config import EstimatorConfig, validate_config
from lambda_virtual_sensor.filters import DelayLine, FilteredDerivative, LowPass
from lambda_virtual_sensor.four_input import FourInputEstimator
from lambda_virtual_sensor.observer import EtaVObserver


@functools.lru_cache(maxsize=1)
def _est():
    return FourInputEstimator(load_parameters())


@pytest.mark.parametrize("eta_true", [1.6, 0.2])
def test_observer_never_leaves_its_bounds(eta_true):
    """A manifold that 'needs' eta_v outside [0.5, 1.1]: the estimate sits on the bound."""
    obs = EtaVObserver(b=23.6, a_scale=10.0, eta_v0=0.9)
    p = 1.5e5
    seen = []
    for k in range(3000):
        seen.append(obs.update(k * 0.01, p, u=10.0 * eta_true * p / 23.6, a=10.0, P_w=1.0))
    assert min(seen) >= 0.5 and max(seen) <= 1.1
    assert seen[-1] == pytest.approx(1.1 if eta_true > 1.1 else 0.5)
    assert obs.projected


def test_observer_converges_to_the_equilibrium_value_with_covariance_resetting():
    obs = EtaVObserver(b=23.6, a_scale=10.0, eta_v0=0.6, P_min=0.5)
    p = 1.5e5
    for k in range(3000):
        obs.update(k * 0.01, p, u=10.0 * 0.93 * p / 23.6, a=10.0, P_w=1.0)
    assert obs.eta_v == pytest.approx(0.93, abs=1e-4)  # dp/dt = 0 <=> b u = a p eta_v (2.21)
    assert obs.resets >= 1 and obs.P >= obs.P_min


def test_filters_closed_forms():
    lp = LowPass(0.1)
    lp.update(0.0, 0.0)
    assert lp.update(0.1, 1.0) == pytest.approx(1.0 - math.exp(-1.0))
    d = FilteredDerivative(0.05)
    y = 0.0
    for k in range(200):
        y = d.update(k * 0.01, 3.0 * k * 0.01)  # ramp of slope 3
    assert y == pytest.approx(3.0, rel=1e-6)
    line = DelayLine(1.0)
    for k in range(100):
        line.push(k * 0.01, 2.0 * k * 0.01)
    assert line.read(0.99, 0.255) == pytest.approx(2.0 * (0.99 - 0.255))


@pytest.mark.parametrize(
    "kwargs, what",
    [
        ({"N_e": math.nan}, "non-finite"),
        ({"T_e": math.inf}, "non-finite"),
        ({"p_im": -1.0}, "must be > 0"),
        ({"N_e": 10.0}, "engine not running"),
    ],
)
def test_bad_inputs_are_rejected_without_touching_the_state(kwargs, what):
    est = _est()
    est.reset()
    good = {"N_e": 167.55, "N_tc": 3149.0, "p_im": 145100.0, "T_e": 300.0}
    first = est.update(0.0, **good)
    assert first.valid
    bad = est.update(0.01, **{**good, **kwargs})
    assert not bad.valid and what in bad.reason and math.isnan(bad.lambda_)
    again = est.update(0.01, **good)  # the rejected sample did not advance the time
    assert again.valid
    old = est.update(0.005, **good)
    assert not old.valid and "out-of-order" in old.reason


def test_config_validation_names_the_field():
    assert validate_config(EstimatorConfig()) == []
    assert validate_config(EstimatorConfig(g_p=-1.0))[0].startswith("g_p: value -1.0 outside")
    assert any("P_min" in r for r in validate_config(EstimatorConfig(P_min=5.0)))
    with pytest.raises(ValueError, match="eta_v_min"):
        FourInputEstimator(load_parameters(), EstimatorConfig(eta_v_min=1.2))
