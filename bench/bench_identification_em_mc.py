"""Monte Carlo of the identification end-to-end design (offline, no ROS): accuracy of G_elm from the applied command.

The design of src/lambda_experiments/test/test_identification_end_to_end.py: PRBS register 6, clock 0.3 s,
+/-0.1 V about 0.1 V, 5 s settling, three 18.9 s periods, EM torque of Eq. 3.48 with sigma 2 N*m noise,
the command applied 1 or 2 plant periods (10 ms) after its source tick (30 % late); equilibrium offset from
the settling, fit on the first half.  Prints median / p90 / p99 / largest relative errors of poles, zero, DC gain.
Run: python bench_identification_em_mc.py [N_SEEDS]
"""

import sys

import control
import numpy as np
import scipy.signal as sig

from lambda_model.identification import prbs
from lambda_model.identification.validation import fit_and_validate

NUM, DEN, DT = [1485.7, 7345.2], [1, 3.1475, 6.6877, 3.0062], 0.01
G = control.tf(NUM, DEN)


def one(seed, reg=6, tc=0.3, amp=0.1, off=0.1, periods=3, sigma=2.0, settle=5.0):
    rng = np.random.default_rng(seed)
    p = prbs(reg, clock_period_s=tc, amplitude=amp, offset=off, seed=1, dt=DT, duration_s=periods * (2**reg - 1) * tc)
    n = len(p.t)
    arrive = np.arange(n) + 1 + (rng.uniform(size=n) < 0.3)
    latest = np.full(n, -1)
    for k, a in enumerate(arrive):
        if a < n:
            latest[a] = max(latest[a], k)
    latest = np.maximum.accumulate(latest)
    u = np.r_[np.full(int(settle / DT), off), np.where(latest >= 0, p.u[np.maximum(latest, 0)], off)]
    t = np.arange(len(u) + 1) * DT
    _, dy, _ = sig.lsim((NUM, DEN), np.r_[u - off, 0.0], t, interp=False)
    y = (G.dcgain() * off + dy + rng.normal(0.0, sigma, len(dy)))[:-1]
    k = int(0.9 * settle / DT)
    m, _ = fit_and_validate(u - u[:k].mean(), y - y[:k].mean(), DT, 3, 1, split=0.5)
    pt = np.sort_complex(G.poles())
    return (
        float(np.max(np.abs(np.sort_complex(m.poles) - pt) / np.abs(pt))),
        float(abs(m.zeros[0] - G.zeros()[0]) / abs(G.zeros()[0])),
        float(abs(m.dc_gain - G.dcgain()) / G.dcgain()),
    )


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    e = np.array([one(s) for s in range(n)])
    for i, name in enumerate(("poles", "zero", "DC gain")):
        q = np.percentile(e[:, i], [50, 90, 99, 100]) * 100
        print(f"{name:8s} median {q[0]:.2f} %  p90 {q[1]:.2f} %  p99 {q[2]:.2f} %  largest {q[3]:.2f} %  ({n} seeds)")
