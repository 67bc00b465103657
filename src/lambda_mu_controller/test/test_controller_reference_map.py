"""λ_ref(T_ice, N_e) map (thesis Sec. 6.3): bilinear, clamped, validated; reference selector."""

import math
import pathlib

import numpy as np
import pytest
import yaml

from lambda_mu_controller.reference_map import (
    ReferenceMap,
    ReferenceSelector,
    load_reference_map,
    reference_map_from_dict,
)

CONFIG = pathlib.Path(__file__).resolve().parents[1] / "config"
RPM = 2 * math.pi / 60


def _bilinear(T, N):
    return 1.2 + 2e-3 * T + 1e-3 * N - 1e-6 * T * N


def test_bilinear_function_is_reproduced_exactly():
    T = np.array([0.0, 200.0, 500.0, 1000.0])
    N = np.array([100.0, 150.0, 250.0])
    m = ReferenceMap(T, N, _bilinear(T[:, None], N[None, :]))
    rng = np.random.default_rng(3)
    for t, n in zip(rng.uniform(0, 1000, 50), rng.uniform(100, 250, 50), strict=True):
        assert m(t, n) == pytest.approx(_bilinear(t, n), abs=1e-12)


def test_clamped_at_the_edges():
    T, N = np.array([0.0, 1000.0]), np.array([100.0, 200.0])
    m = ReferenceMap(T, N, [[3.0, 3.5], [1.5, 2.0]])
    assert m(-500.0, 150.0) == pytest.approx(m(0.0, 150.0))
    assert m(5000.0, 1e4) == 2.0
    assert m(-1.0, -1.0) == 3.0
    assert math.isnan(m(math.nan, 150.0))


@pytest.mark.parametrize(
    "doc, reason",
    [
        ({"T_ice_Nm": [0, 1], "N_e_rad_s": [1, 2], "lambda_ref": [[2, 2, 2], [2, 2, 2]]}, "shape"),
        ({"T_ice_Nm": [1, 0], "N_e_rad_s": [1, 2], "lambda_ref": [[2, 2], [2, 2]]}, "ascending"),
        ({"T_ice_Nm": [0], "N_e_rad_s": [1, 2], "lambda_ref": [[2, 2]]}, "at least 2"),
        ({"T_ice_Nm": [0, 1], "N_e_rad_s": [1, 2], "lambda_ref": [[2, float("nan")], [2, 2]]}, "non-finite"),
        ({"T_ice_Nm": [0, 1], "N_e_rad_s": [1, 2], "lambda_ref": [[2, 0.8], [2, 2]]}, "below 1"),
        ({"T_ice_Nm": [0, 1], "lambda_ref": [[2, 2], [2, 2]]}, "missing"),
        ([1, 2, 3], "mapping"),
    ],
)
def test_invalid_maps_are_rejected_with_a_reason(doc, reason):
    with pytest.raises(ValueError, match=reason):
        reference_map_from_dict(doc)


def test_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("T_ice_Nm: [0, 1\n")
    with pytest.raises(ValueError, match="YAML"):
        load_reference_map(bad)
    with pytest.raises(OSError):
        load_reference_map(tmp_path / "missing.yaml")
    rpm = tmp_path / "rpm.yaml"
    rpm.write_text(
        yaml.safe_dump({"T_ice_Nm": [0, 100], "N_e_rpm": [1000, 2000], "lambda_ref": [[2, 3], [1, 2]]})
    )
    m = load_reference_map(rpm)
    assert m.N_e == pytest.approx([1000 * RPM, 2000 * RPM])


def test_example_map_at_the_experiment_I_point():
    m = load_reference_map(CONFIG / "lambda_ref_map_example.yaml")
    assert m(300.0, 1600 * RPM) == pytest.approx(3.003, abs=1e-3)  # a grid node
    # more torque at the same speed gives a lower (richer) reference
    assert m(500.0, 1600 * RPM) < m(300.0, 1600 * RPM)


def test_selector_sources_and_stamps():
    c = ReferenceSelector("constant", 1.7)
    assert c.current(12.0) == (1.7, 12.0)
    tpc = ReferenceSelector("topic")
    assert tpc.current(1.0) == (None, None)
    tpc.update_topic(1.8, 0.5)
    assert tpc.current(1.0) == (1.8, 0.5)
    m = ReferenceMap([0.0, 1000.0], [100.0, 200.0], [[3.0, 3.0], [1.5, 1.5]])
    mp = ReferenceSelector("map", ref_map=m)
    assert mp.current(1.0) == (None, None)
    mp.update_operating_point(500.0, 150.0, 0.9)
    assert mp.current(1.0) == (pytest.approx(2.25), 0.9)
    with pytest.raises(ValueError):
        ReferenceSelector("map")


def test_shipped_plant_map_was_made_from_todays_parameter_set():
    # provenance of lambda_ref_map_cat3176b.yaml (written by python -m lambda_model.reference_map,
    # re-made by scripts/design-controllers.sh): its header records the parameter set's value hash
    from lambda_model.parameters import load_parameters, parameter_set_sha256

    head = (CONFIG / "lambda_ref_map_cat3176b.yaml").read_text().splitlines()[:6]
    line = next(x for x in head if x.startswith("# parameter file:"))
    digest = line.split("parameter set sha256:")[1].strip()
    assert digest == parameter_set_sha256(load_parameters()), "re-run scripts/design-controllers.sh"
