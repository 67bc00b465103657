"""Tick schedule of the wall timer: one period per tick in accelerated mode, catch-up in real time."""

import pytest

from lambda_plant_sim.schedule import TickSchedule


def test_accelerated_advances_one_period_per_tick_and_counts_late_ticks():
    s = TickSchedule(wall_period_s=0.001, sim_period_s=0.01, accelerated=True)
    # on time, on time, 4 periods late, on time after the restart, 1.4 periods late, 0.3 late (not late)
    ticks = [0.0, 0.001, 0.006, 0.007, 0.0094, 0.0107]
    assert [s.tick(t) for t in ticks] == [1] * len(ticks)
    assert s.late_ticks == 2 and s.missed == 0
    assert s.periods_advanced == s.ticks == 6
    # closed form: 6 periods of 10 ms in 0.0107 s + one wall period
    assert s.achieved_rate_factor() == pytest.approx(0.06 / 0.0117)


def test_accelerated_rate_factor_is_requested_rate_when_on_time():
    s = TickSchedule(wall_period_s=0.002, sim_period_s=0.01, accelerated=True)
    for k in range(100):
        assert s.tick(k * 0.002) == 1
    assert s.late_ticks == 0
    assert s.achieved_rate_factor() == pytest.approx(5.0)
    assert s.window_rate_factor() == pytest.approx(5.0)


def test_real_time_catches_up_whole_periods():
    s = TickSchedule(wall_period_s=0.01, sim_period_s=0.01, accelerated=False)
    assert s.tick(0.0) == 1
    assert s.tick(0.01) == 1
    assert s.tick(0.041) == 3  # two periods without a tick of their own
    assert s.missed == 2 and s.late_ticks == 0
    assert s.tick(0.05) == 1
    assert s.achieved_rate_factor() == pytest.approx(1.0, rel=1e-9)  # locked to the wall clock


def test_bad_periods_are_rejected():
    with pytest.raises(ValueError):
        TickSchedule(0.0, 0.01, True)
