"""Multiplicative uncertainty covers of a small family (5.49-5.50)."""

import numpy as np
import pytest

from lambda_model.parameters import load_parameters
from lambda_model.plant import Uncertainty
from lambda_model.uncertainty import family_points, fit_cover, linear_family


@pytest.fixture(scope="module")
def fam():
    p = load_parameters()
    pts, k = family_points(p, "1600")
    ds = [Uncertainty(), Uncertainty(delta_eta_is_t=-0.15), Uncertainty(delta_ew=0.1, delta_pml=-0.2)]
    return linear_family(p, [pts[k]], ds)


def test_every_member_lies_under_its_weight(fam):
    from lambda_model.linearise import reduce

    nomG = reduce(fam[0].G, 4).reduced
    nomGd = reduce(fam[0].G_d, 5).reduced
    w = np.logspace(-3, 3, 300)
    for name, members, nom in (("G", [m.G for m in fam], nomG), ("G_d", [m.G_d for m in fam], nomGd)):
        c = fit_cover(members, nom, 2, w)
        W = np.abs(np.asarray(c.W(1j * w)).ravel())
        print(f"W_{name}: smallest margin {c.margin_db:.3e} dB, largest relative error {c.errors.max():.3f}")
        assert np.all(W >= c.errors.max(axis=0))
        assert c.margin_db >= 0.0
        num, den = np.ravel(c.W.num[0][0]), np.ravel(c.W.den[0][0])
        assert np.all(np.roots(den).real < 0) and np.all(np.roots(num).real < 0)  # stable, minimum phase
        assert c.errors.max() > 0.01  # the parameters do spread the family


def test_turbine_deterioration_changes_the_gain(fam):
    g0 = float(np.real(fam[0].G(0)))
    g1 = float(np.real(fam[1].G(0)))
    print("DC G nominal", g0, "eta_is,t -15 %", g1)
    assert g1 != pytest.approx(g0, rel=1e-3)
