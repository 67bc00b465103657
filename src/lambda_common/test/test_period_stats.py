"""Period statistics: rate, misses and lateness against hand-counted tick sequences."""

import math

import pytest

from lambda_common.period_stats import PeriodStats


def test_regular_ticks_are_ok_at_the_nominal_rate():
    s = PeriodStats(0.01, window_s=2.0)
    for k in range(1000):
        s.tick(k * 0.01)
    r = s.summary()
    assert r.level_name == "OK" and r.missed == 0
    assert r.rate_hz == pytest.approx(100.0, rel=1e-9)
    assert r.worst_lateness_s == pytest.approx(0.0, abs=1e-9)
    assert r.ticks == pytest.approx(200, abs=1)


def test_eighty_percent_rate_is_an_error_with_counts():
    # 4 of 5 periods served: every fifth period missing, as in the 79.7 Hz of 100
    s = PeriodStats(0.01, window_s=1.0)
    t = [k * 0.01 for k in range(1000) if k % 5 != 4]
    for x in t:
        s.tick(x)
    r = s.summary()
    assert r.rate_hz == pytest.approx(80.0, rel=0.02)
    assert r.miss_fraction == pytest.approx(0.2, rel=0.05)
    assert r.level_name == "ERROR" and "missing periods" in r.message
    assert r.total_missed == 200 - 1  # the last period of the sequence is not followed by a tick


def test_one_late_period_warns_on_lateness():
    s = PeriodStats(0.01, window_s=5.0, warn_lateness_periods=5.0)
    ts = [k * 0.01 for k in range(200)] + [1.99 + 0.06 + k * 0.01 for k in range(100)]
    for x in ts:
        s.tick(x)
    r = s.summary()
    assert r.missed == 5 and r.worst_lateness_s == pytest.approx(0.05, abs=1e-9)
    assert r.level_name == "OK"  # 5 of ~300 periods and lateness 5 periods: threshold is >=
    s.tick(ts[-1] + 0.07)
    assert s.summary().level_name in ("WARN",)


def test_clock_going_back_restarts_the_window():
    s = PeriodStats(0.01, window_s=1.0)
    for k in range(100):
        s.tick(5.0 + k * 0.01)
    assert s.tick(0.0) == 0
    assert s.summary().ticks == 0 and s.summary().message == "collecting"
    for k in range(1, 50):
        s.tick(k * 0.01)
    assert s.summary().missed == 0 and s.summary().ticks == 49


def test_values_and_invalid_arguments():
    s = PeriodStats(0.01)
    for k in range(20):
        s.tick(k * 0.01)
    v = s.summary().values()
    assert v["expected_rate_hz"] == "100" and v["missed_periods"] == "0"
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError):
            PeriodStats(bad)


def test_window_sums_kept_per_tick_equal_a_recount_of_the_window():
    # the window's missed count and longest interval are kept incrementally (O(1) per summary):
    # on irregular ticks, with gaps, equal intervals and a clock jump back, they equal a recount
    import random

    rng = random.Random(7)
    s = PeriodStats(0.01, window_s=0.5)
    t = 0.0
    for k in range(3000):
        t += rng.choice([0.01, 0.01, 0.01, 0.02, 0.05, 0.013, 0.3])
        if k == 1500:
            t -= 1.0  # backwards: the window restarts
        s.tick(t)
        r = s.summary()
        ticks = list(s._ticks)
        if not ticks:
            continue
        assert r.missed == sum(m for _, _, m in ticks)
        assert r.worst_lateness_s == pytest.approx(max(max(d for _, d, _ in ticks) - 0.01, 0.0), abs=1e-15)
