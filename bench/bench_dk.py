"""D-K iteration benchmark: lambda_mu_controller vs. the PyPI package dkpy (benchmark-only dependency).

Runs both on (1) the thesis-style λ design (example design model, Fig. 6.8 plant, Table 6.1 weights)
and (2) the 2×2 distillation-column problem of Skogestad & Postlethwaite (Table 8.1, dkpy's own
example), and prints wall time and final peak μ of each. Both final controllers are re-analysed
with the same μ upper bound (SLICOT AB13MD) on the same grid, so the μ figures are comparable.

    python bench/bench_dk.py [--iterations N] [--fit-order K] [--n-omega M]

dkpy: ``pip install -r requirements/bench.txt`` (not part of requirements/lock.txt).
"""

import argparse
import time

import control as ct
import numpy as np

from lambda_mu_controller.dkiteration import dk_iteration
from lambda_mu_controller.example_model import example_plant
from lambda_mu_controller.hinf import closed_loop, is_stable
from lambda_mu_controller.mu import full_block, mu_frequency
from lambda_mu_controller.thesis_design import thesis_problem


def problems():
    ex = example_plant()
    th = thesis_problem(ex["G_n"], ex["G_d_n"], ex["W_G"], ex["W_Gd"])
    out = [
        (
            "thesis-style λ design (example model)",
            th.P,
            1,
            1,
            th.rp_structure,
            [[1, 1], [1, 1], [3, 2]],
            np.logspace(-3, 3, 0),
        )
    ]
    try:
        import dkpy

        sk = dkpy.example_skogestad2006_p325()
        P = ct.ss(sk["P"])
    except ImportError:
        P = None
    if P is not None:
        out.append(
            (
                "2x2 distillation column (Skogestad 2006, p. 325)",
                P,
                2,
                2,
                (full_block(1), full_block(1), full_block(2, 2)),
                [[1, 1], [1, 1], [2, 2]],
                None,
            )
        )
    return out


def peak_mu(P, K, nmeas, ncon, structure, omega):
    N = closed_loop(P, ct.ss(K), nmeas, ncon)
    if not is_stable(N):
        return float("inf")
    return mu_frequency(N, structure, omega, lower=False).peak_upper


def run_ours(P, nmeas, ncon, structure, omega, iterations, fit_order):
    t = time.perf_counter()
    r = dk_iteration(P, nmeas, ncon, structure, omega, max_iter=iterations, max_d_order=fit_order, rtol=0.0)
    return time.perf_counter() - t, r.K, r.mu_peak


def run_dkpy(P, nmeas, ncon, blk, omega, iterations, fit_order):
    import dkpy

    dk = dkpy.DkIterFixedOrder(
        controller_synthesis=dkpy.HinfSynSlicot(),
        structured_singular_value=dkpy.SsvLmiBisection(n_jobs=1),
        d_scale_fit=dkpy.DScaleFitSlicot(),
        n_iterations=iterations,
        fit_order=fit_order,
    )
    t = time.perf_counter()
    K, _N, mu, _res, _info = dk.synthesize(P, nmeas, ncon, omega, blk)
    return time.perf_counter() - t, K, float(mu)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=4)
    ap.add_argument("--fit-order", type=int, default=4)
    ap.add_argument("--n-omega", type=int, default=60)
    a = ap.parse_args()
    omega = np.logspace(-3, 3, a.n_omega)
    rows = []
    for name, P, nmeas, ncon, structure, blk, _ in problems():
        print(f"\n=== {name}: {P.nstates} states, {P.ninputs} inputs, {P.noutputs} outputs ===")
        print("-- lambda_mu_controller.dk_iteration")
        t1, K1, mu1 = run_ours(P, nmeas, ncon, structure, omega, a.iterations, a.fit_order)
        rows.append((name, "lambda_mu_controller", t1, mu1, peak_mu(P, K1, nmeas, ncon, structure, omega), K1.nstates))
        print("-- dkpy 0.1.9")
        try:
            t2, K2, mu2 = run_dkpy(P, nmeas, ncon, blk, omega, a.iterations, a.fit_order)
            K2 = ct.ss(K2)
            rows.append((name, "dkpy", t2, mu2, peak_mu(P, K2, nmeas, ncon, structure, omega), K2.nstates))
        except Exception as exc:
            rows.append(
                (
                    name,
                    f"dkpy FAILED: {type(exc).__name__}: {str(exc)[:80]}",
                    float("nan"),
                    float("nan"),
                    float("nan"),
                    0,
                )
            )
    print("\nproblem | tool | wall time [s] | final peak μ (own) | peak μ re-analysed (AB13MD) | K order")
    for r in rows:
        print(f"{r[0]} | {r[1]} | {r[2]:.2f} | {r[3]:.4f} | {r[4]:.4f} | {r[5]}")


if __name__ == "__main__":
    main()
