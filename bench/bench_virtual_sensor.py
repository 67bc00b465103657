"""Benchmark of the virtual lambda sensors: per-sample compute time and lag against the truth.

Plain script (not collected by pytest)::

    python bench/bench_virtual_sensor.py

Drives the plant (lambda_model.plant.HybridPlant, sensor noise on) through the brake steps
100 -> 500 -> 300 N*m at 1600 rpm in lock-step at 100 Hz and prints, for the four-input
estimator (several fuel-filter time constants: noise against delay, Sec. 2.6) and the N_tc-only
estimator (several power-balance filter constants, 4.30):

* compute time per sample [us] (median and 99th percentile),
* lag of the estimate behind the in-cylinder lambda [ms] (shift minimising the squared
  difference of the step responses), and the noise (std of the error over the settled parts),
* the excursion above its final value on the last step, 500 -> 300 N*m (the ECU's fuel cut), in
  % of the physical probe's spike; the N_tc-only estimator with and without its fuel-cut bridge.
"""

from __future__ import annotations

import math
import time

import numpy as np

from lambda_model.parameters import load_parameters
from lambda_model.plant import HybridPlant
from lambda_virtual_sensor.config import EstimatorConfig
from lambda_virtual_sensor.four_input import FourInputEstimator
from lambda_virtual_sensor.ntc_only import NtcOnlyEstimator

DT = 0.01
HOLD = 6.0
STEPS = (100.0, 200.0, 300.0, 400.0, 500.0, 300.0)


def record(params):
    plant = HybridPlant(params, noise=True, seed=5)
    plant.steady_state(1600.0, STEPS[0])
    rows = []
    for M in STEPS:
        for _ in range(int(HOLD / DT)):
            y = plant.step(DT, {"M_brake_set": M})
            rows.append(y)
    return rows


def run(est, rows):
    lam, dts = [], []
    for y in rows:
        t0 = time.perf_counter_ns()
        e = est.update(y["t"], y["N_e_meas"], y["N_tc_meas"], y["p_im_meas"], y["T_e_meas"], y["T_im_meas"])
        dts.append((time.perf_counter_ns() - t0) * 1e-3)
        lam.append(e.lambda_ if e.valid else math.nan)
    return np.asarray(lam), np.asarray(dts)


def lag_ms(est, truth):
    n = int(HOLD / DT)
    lags = []
    for k in range(1, len(STEPS)):
        a = truth[k * n : (k + 1) * n]
        b = est[k * n : (k + 1) * n]
        shifts = np.arange(0, 150)
        cost = [np.mean((a[: n - s] - b[s:]) ** 2) for s in shifts]
        lags.append(shifts[int(np.argmin(cost))] * DT * 1e3)
    return lags


def noise(est, truth):
    n = int(HOLD / DT)
    m = int(2.0 / DT)
    return float(
        np.mean(
            [
                np.std(est[(k + 1) * n - m : (k + 1) * n] - truth[(k + 1) * n - m : (k + 1) * n])
                for k in range(len(STEPS))
            ]
        )
    )


def excursion(est, sensor):
    """Excursion above the final value on the last step in % of the probe's spike there."""
    n = int(HOLD / DT)
    seg = slice((len(STEPS) - 1) * n, len(STEPS) * n)
    fin = slice(len(STEPS) * n - int(1.0 / DT), len(STEPS) * n)
    spike = sensor[seg].max() - sensor[fin].mean()
    return 100.0 * (est[seg].max() - est[fin].mean()) / spike


def main():
    p = load_parameters()
    rows = record(p)
    truth = np.array([y["lambda_cyl"] for y in rows])
    sensor = np.array([y["lambda_sensor_meas"] for y in rows])
    print(
        f"plant: {len(rows)} samples at {1 / DT:.0f} Hz; physical probe lag per step [ms]: "
        + ", ".join(f"{v:.0f}" for v in lag_ms(sensor, truth))
    )
    print(f"{'estimator':<40} {'median us':>9} {'p99 us':>8} {'noise':>7} {'exc %':>6}  lag per step [ms]")
    for tau in (0.02, 0.05, 0.1, 0.2):
        est = FourInputEstimator(p, EstimatorConfig(tau_fuel=tau))
        lam, dts = run(est, rows)
        print(
            f"{f'four-input tau_fuel={tau:.2f} s':<40} {np.median(dts):9.1f} {np.percentile(dts, 99):8.1f} "
            f"{noise(lam, truth):7.4f} {excursion(lam, sensor):6.1f}  "
            + ", ".join(f"{v:.0f}" for v in lag_ms(lam, truth))
        )
    tables = NtcOnlyEstimator(p).tables
    for tau in (0.1, 0.3, 0.6):
        for bridge in (True, False):
            est = NtcOnlyEstimator(p, EstimatorConfig(tau_ntc=tau), tables=tables, bridge_cuts=bridge)
            lam, dts = run(est, rows)
            name = f"N_tc-only tau_ntc={tau:.2f} s{'' if bridge else ' (no cut bridge)'}"
            print(
                f"{name:<40} {np.median(dts):9.1f} {np.percentile(dts, 99):8.1f} {noise(lam, truth):7.4f} "
                f"{excursion(lam, sensor):6.1f}  " + ", ".join(f"{v:.0f}" for v in lag_ms(lam, truth))
            )


if __name__ == "__main__":
    main()
