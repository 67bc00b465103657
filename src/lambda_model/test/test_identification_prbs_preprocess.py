"""PRBS design (Sec. 3.7.1) and preprocessing (Sec. 3.7.2)."""

import numpy as np
import pytest

from lambda_model.identification.prbs import crest_factor, prbs, prbs_sequence
from lambda_model.identification.preprocess import (
    bandlimit,
    detrend,
    flag_outliers,
    offset_alpha,
    remove_equilibrium,
    remove_means,
    replace_outliers,
    resample,
)


def test_prbs_is_maximal_length_and_balanced():
    for n in (5, 8, 10):
        s = prbs_sequence(n, seed=11)
        assert len(s) == 2**n - 1
        assert s.sum() == 1  # one more +1 than -1 in an m-sequence
        # two-valued periodic autocorrelation: N at lag 0, -1 elsewhere
        r = np.array([np.dot(s, np.roll(s, k)) for k in range(len(s))])
        assert r[0] == len(s) and np.all(r[1:] == -1)


def test_prbs_levels_clock_period_crest_factor_and_band():
    p = prbs(7, clock_period_s=0.05, amplitude=0.02, offset=0.04, seed=2, dt=0.01, duration_s=10.0)
    assert set(np.round(p.u, 12)) == {0.02, 0.06}
    assert len(p.u) == 1000
    changes = np.nonzero(np.diff(p.u))[0] + 1
    assert np.all(changes % 5 == 0)  # levels change only on clock edges (0.05 s / 0.01 s)
    assert p.crest_factor == pytest.approx(1.0)
    assert crest_factor(p.u) > 1.0  # about zero the offset raises it
    assert p.period_s == pytest.approx(127 * 0.05)
    assert p.band_hz == pytest.approx((1 / (127 * 0.05), 0.4429 / 0.05))
    # the seed reproduces the signal, another seed shifts it
    assert np.array_equal(p.u, prbs(7, 0.05, 0.02, 0.04, seed=2, dt=0.01, duration_s=10.0).u)
    assert not np.array_equal(p.u, prbs(7, 0.05, 0.02, 0.04, seed=3, dt=0.01, duration_s=10.0).u)


def test_prbs_spectrum_is_flat_within_3db_inside_the_band():
    p = prbs(9, clock_period_s=0.1, amplitude=1.0, dt=0.01)  # one period
    spec = np.abs(np.fft.rfft(p.u - p.u.mean())) ** 2
    f = np.fft.rfftfreq(len(p.u), 0.01)
    inband = (f >= p.band_hz[0] * 0.99) & (f <= p.band_hz[1])
    lines = spec[inband][spec[inband] > 1e-6 * spec.max()]
    assert 10 * np.log10(lines.max() / lines.min()) < 3.1


def test_prbs_rejects_bad_design():
    with pytest.raises(ValueError):
        prbs(7, clock_period_s=0.015, amplitude=1.0, dt=0.01)
    with pytest.raises(ValueError):
        prbs(1, clock_period_s=0.1, amplitude=1.0)
    with pytest.raises(ValueError):
        prbs(7, clock_period_s=0.1, amplitude=0.0)


def test_offsets_means_and_alpha():
    y = np.array([3.0, 5.0, 7.0])
    assert remove_equilibrium(y, 5.0) == pytest.approx([-2, 0, 2])
    u2, y2 = remove_means([1.0, 2.0, 3.0], y)
    assert u2.mean() == pytest.approx(0) and y2 == pytest.approx([-2, 0, 2])
    # (3.34) with A(0)=3, B(0)=6: alpha = 3*y_bar - 6*u_bar; zero on the static line y = 2u
    assert offset_alpha([1, 6], [1, 2, 3], y_bar=4.0, u_bar=2.0) == pytest.approx(0.0)
    assert offset_alpha([1, 6], [1, 2, 3], y_bar=5.0, u_bar=2.0) == pytest.approx(3.0)


def test_detrend_bandlimit_outliers():
    t = np.arange(2000) * 0.01
    x = np.sin(2 * np.pi * 0.5 * t)
    drift = 0.3 + 0.05 * t
    assert detrend(x + drift) == pytest.approx(detrend(x), abs=1e-9)
    noisy = x + 0.5 * np.sin(2 * np.pi * 20 * t)
    y = bandlimit(noisy, 0.01, f_high_hz=5.0)
    assert np.max(np.abs(y[200:-200] - x[200:-200])) < 0.01  # 20 Hz gone, 0.5 Hz kept without lag
    z = x.copy()
    z[[300, 1200]] += [5.0, -4.0]
    mask = flag_outliers(z)
    assert set(np.nonzero(mask)[0]) == {300, 1200}
    assert replace_outliers(z, mask) == pytest.approx(x, abs=2e-3)


def test_resample_onto_one_time_base():
    # a held command at 10 Hz and a torque at irregular times
    tc = np.arange(0, 5.01, 0.1)
    c = np.floor(tc * 10) % 2
    rng = np.random.default_rng(0)
    ty = np.sort(rng.uniform(0.05, 4.95, 400))
    yv = 2.0 * ty
    t, d = resample({"cmd": (tc, c), "torque": (ty, yv)}, 0.01, hold={"cmd"})
    assert t[0] == pytest.approx(ty[0]) and t[-1] <= ty[-1]
    assert np.allclose(np.diff(t), 0.01)
    assert d["torque"] == pytest.approx(2.0 * t)
    # zero-order hold: the last command sent before (or at) each time
    k = np.floor(t * 10 + 1e-6).astype(int)
    assert d["cmd"] == pytest.approx(c[k])
    with pytest.raises(ValueError):
        resample({"a": ([0, 1], [0, 1]), "b": ([2, 3], [0, 1])}, 0.1)


def test_identification_experiment_file_matches_its_schema():
    from pathlib import Path

    import yaml

    from lambda_common import contract as c

    path = (
        Path(__file__).resolve().parents[2] / "lambda_experiments" / "config" / "identification_em_prbs.yaml"
    )
    doc = yaml.safe_load(path.read_text())
    assert {"name", "speed_rpm", "brake_setpoint_Nm", "prbs", "duration_s", "record_topics"} <= set(doc)
    assert doc.get("controller_active", False) is False
    pr = doc["prbs"]
    p = prbs(
        pr["register_length"],
        pr["clock_period_s"],
        pr["amplitude_V"],
        pr["offset_V"],
        pr["seed"],
        duration_s=doc["duration_s"],
    )
    # whole periods, and the band spans the EM poles of Eq. (3.48) (0.58 and 2.3 rad/s)
    assert doc["duration_s"] / p.period_s == pytest.approx(round(doc["duration_s"] / p.period_s))
    assert p.band_rad_s[0] < 0.58 and p.band_rad_s[1] > 3 * 2.3
    assert c.EM_COMMAND.name in doc["record_topics"] and c.JOINT_STATES.name in doc["record_topics"]
    known = {getattr(c, k).name for k in dir(c) if isinstance(getattr(c, k), c.Topic)}
    assert set(doc["record_topics"]) <= known
