"""EM transfer function (Eq. 3.48, Table 3.1, Sec. 5.7), determinism and NaN-freedom of runs."""

import numpy as np
import pytest

from lambda_model import em
from lambda_model.parameters import load_parameters
from lambda_model.plant import RPM, HybridPlant
from lambda_model.simulate import Schedule, experiment_one_schedule, simulate


@pytest.fixture(scope="module")
def p():
    return load_parameters()


def test_hankel_singular_values_table_3_1(p):
    hsv = em.hankel_singular_values(p)
    np.testing.assert_allclose(hsv, [1440.0, 294.0, 73.0], rtol=0.01)
    import control

    np.testing.assert_allclose(control.hsvd(control.ss(em.g_elm(p))), hsv, rtol=1e-6)


def test_0041_volt_gives_100_nm(p):
    assert em.dc_gain(p) * 0.041 == pytest.approx(100.0, rel=0.01)
    plant = HybridPlant(p, noise=False)
    plant.steady_state(1600.0, 300.0)
    plant.set_inputs(cmd_V=0.041)
    plant.advance(int(20.0 / plant.dt))
    y = plant.outputs()
    assert y["M_em"] == pytest.approx(100.0, rel=0.01)  # through the simulated G_elm dynamics
    assert y["T_e"] == pytest.approx(200.0, rel=0.01)  # the engine is relieved by the EM torque
    assert plant.steady_state(1600.0, 300.0, cmd_V=0.041)["M_em"] == pytest.approx(100.0, rel=0.01)


def test_em_rating_limits_torque(p):
    plant = HybridPlant(p, noise=False)
    plant.steady_state(1600.0, 800.0)
    plant.set_inputs(cmd_V=0.3)  # 733 N*m linear
    plant.advance(int(15.0 / plant.dt))
    limit = min(p.em.M_rated, p.em.P_rated / (1600.0 * RPM))  # 110 kW at 1600 rpm: 656.5 N*m
    assert plant.outputs()["M_em"] == pytest.approx(limit, rel=0.01)


def test_same_seed_same_outputs_bit_for_bit(p):
    sch = Schedule.steps([0.0, 0.5, 1.5], [300.0, 450.0, 300.0], cmd_V=[0.0, 0.02, 0.0])
    a = simulate(p, sch, 3.0, dt_out_s=0.002, seed=7)
    b = simulate(p, sch, 3.0, dt_out_s=0.002, seed=7)
    c = simulate(p, sch, 3.0, dt_out_s=0.002, seed=8)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert not np.array_equal(a["lambda_sensor_meas"], c["lambda_sensor_meas"])
    assert np.array_equal(a["lambda_cyl"], c["lambda_cyl"])  # the noise does not feed back
    # the lock-step API is deterministic too
    runs = []
    for _ in range(2):
        plant = HybridPlant(p, seed=3)
        plant.steady_state(1600.0, 300.0)
        runs.append([plant.step(0.01, {"M_brake_set": 350.0})["N_e_meas"] for _ in range(30)])
    assert runs[0] == runs[1]


def test_noise_statistics(p):
    r = simulate(p, Schedule.steps([0.0], [300.0]), 2.0, dt_out_s=0.001, seed=1)
    d = r["p_im_meas"] - r["p_im"]
    assert np.std(d) == pytest.approx(p.sensors.sigma_p_im, rel=0.1)
    assert abs(np.mean(d)) < 0.1 * p.sensors.sigma_p_im


def test_experiment_one_profile_is_finite(p):
    r = simulate(p, experiment_one_schedule(duration_s=60.0), 60.0, dt_out_s=0.01, seed=0)
    assert r.ok
    for k, v in r.items():
        assert np.all(np.isfinite(v)), k
    assert r["compressor_in_map"].min() == 1.0
    assert r["M_brake_set"].max() == 500.0


def test_non_finite_state_is_detected(p):
    plant = HybridPlant(p, noise=False)
    plant.steady_state(1600.0, 300.0)
    plant._x[2] = np.nan  # corrupt p_im
    plant.advance(5)
    assert not plant.finite
    with pytest.raises(FloatingPointError):
        plant.advance(1)
    plant.steady_state(1600.0, 300.0)
    assert plant.finite


def test_bad_inputs_rejected(p):
    plant = HybridPlant(p, noise=False)
    with pytest.raises(ValueError, match="cmd_V"):
        plant.set_inputs(cmd_V=float("nan"))
    plant.set_inputs(M_brake_set=1e9, cmd_V=5.0)
    assert plant.inputs["M_brake_set"] == p.waterbrake.M_max and plant.inputs["cmd_V"] == p.em.cmd_max
    with pytest.raises(ValueError, match="dt_out_s"):
        simulate(p, Schedule.steps([0.0], [300.0]), 1.0, dt_out_s=0.0015)
    with pytest.raises(ValueError, match="not finite"):
        Schedule.steps([0.0, 1.0], [300.0, float("inf")])
