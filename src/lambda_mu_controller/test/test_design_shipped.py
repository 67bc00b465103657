"""The shipped controllers against the design models they were synthesised from (thesis Ch. 6).

scripts/design-controllers.sh writes config/mu_controller_*.yaml from
lambda_model/config/design_models/*.yaml; these tests close the loop again from the files alone:
the sampled loop (ZOH plant, the node's discrete controller) is stable and meets the robust
performance the metadata claims, and D-K on the thesis design never ends above its first iterate.
"""

from pathlib import Path

import control as ct
import numpy as np
import pytest

from lambda_model.design_model import read_design_model
from lambda_mu_controller.controller_params import read_params_file
from lambda_mu_controller.dkiteration import dk_iteration
from lambda_mu_controller.hinf import closed_loop, is_stable
from lambda_mu_controller.mu import mu_frequency
from lambda_mu_controller.thesis_design import thesis_problem

ROOT = Path(__file__).resolve().parents[3]
MODELS = ROOT / "src/lambda_model/config/design_models"
CONFIG = ROOT / "src/lambda_mu_controller/config"


def _problem(model_file):
    dm = read_design_model(model_file)
    return dm, thesis_problem(dm.G_n, dm.G_d_n, dm.W_G, dm.W_Gd)


def _discrete_controller(path):
    v = read_params_file(path)
    nx, nu, ny = v["ss.nx"], v["ss.nu"], v["ss.ny"]
    A = np.reshape(v["ss.A"], (nx, nx))
    B = np.reshape(v["ss.B"], (nx, ny))
    C = np.reshape(v["ss.C"], (nu, nx))
    D = np.reshape(v["ss.D"], (nu, ny))
    return ct.ss(A, B, C, D, v["ss.dt"]), v


@pytest.mark.parametrize("family,name", [("1600", "1600rpm"), ("1500", "1500rpm")])
def test_shipped_controller_meets_robust_performance_in_the_sampled_loop(family, name):
    dm, prob = _problem(MODELS / f"design_model_{family}.yaml")
    Kd, v = _discrete_controller(CONFIG / f"mu_controller_{name}.yaml")
    assert v["metadata.design_model_sha256"] == dm.sha256, "controller not made from this design model"
    # the node's loop: e = lambda_ref - lambda in, cmd out; the generalized plant's v is the same error
    Pd = ct.ss(ct.sample_system(prob.P, Kd.dt, method="zoh"))
    Nd = closed_loop(Pd, Kd, prob.nmeas, prob.ncon)
    assert is_stable(Nd)
    omega = np.logspace(-3, np.log10(0.9 * np.pi / Kd.dt), 60)
    rp = mu_frequency(Nd, prob.rp_structure, omega, lower=False, refine=False)
    claimed = float(v["metadata.mu_rp_peak"])
    assert rp.peak_upper < 1.0  # robust performance (Eq. 6.13)
    assert rp.peak_upper == pytest.approx(claimed, rel=0.05)


def test_propeller_design_is_documented_as_not_robustly_stable():
    """Sec. 5.9: the propeller family's uncertainty is far larger; with Table 6.1's weights the
    design misses robust stability, which the shipped file's metadata must say."""
    _, v = _discrete_controller(CONFIG / "mu_controller_propeller.yaml")
    assert float(v["metadata.rs_margin"]) < 1.0
    assert float(v["metadata.gamma"]) > float(read_params_file(CONFIG / "mu_controller_1600rpm.yaml")["metadata.gamma"])


def test_dk_on_the_thesis_design_never_ends_above_its_first_iterate():
    _, prob = _problem(MODELS / "design_model_1600.yaml")
    omega = np.logspace(-3, 3, 40)
    res = dk_iteration(
        prob.P, prob.nmeas, prob.ncon, prob.rp_structure, omega, max_iter=3, max_d_order=3, progress=None
    )
    first = res.iterations[0].mu_peak
    assert is_stable(closed_loop(prob.P, res.K, prob.nmeas, prob.ncon))
    assert res.mu_peak <= first * (1 + 1e-9)
    assert res.mu_peak < first  # the D-steps do improve on the plain H-infinity design here
