"""Model files: what identify writes, a plant simulator reads (in place of Eq. 3.48)."""

import control
import numpy as np
import pytest
import yaml

from lambda_model.identification import (
    IdentifiedTF,
    load_identified_model,
    load_identified_tf,
    save_identified_tf,
)

NUM = np.array([1485.7, 7345.2])
DEN = np.array([1.0, 3.1475, 6.6877, 3.0062])


def test_round_trip_gives_the_same_transfer_function(tmp_path):
    m = IdentifiedTF(num=NUM, den=DEN, dt=0.01, method="oe", cost=0.1, info={"cutoff_rad_s": 4.5})
    path = save_identified_tf(
        tmp_path / "em.yaml", m, validation={"fit_percent": 96.0}, data={"bag_sha256": "ab"}
    )
    g = load_identified_tf(path)
    assert isinstance(g, control.TransferFunction)
    w = np.logspace(-2, 2, 50)
    assert g(1j * w) == pytest.approx(control.tf(NUM, DEN)(1j * w), rel=1e-12)
    doc = yaml.safe_load(path.read_text())
    assert doc["dc_gain"] == pytest.approx(7345.2 / 3.0062)
    assert doc["validation"]["fit_percent"] == 96.0


def test_delayed_and_invalid_models(tmp_path):
    m = IdentifiedTF(num=NUM, den=DEN, dt=0.01, delay_s=0.05)
    path = save_identified_tf(tmp_path / "d.yaml", m)
    with pytest.raises(ValueError, match="delay"):
        load_identified_tf(path)
    g = load_identified_tf(path, pade_order=3)
    assert len(g.poles()) == 6
    assert load_identified_model(path).delay_s == pytest.approx(0.05)
    bad = IdentifiedTF(num=[1.0], den=[1.0, -1.0], dt=0.01)
    with pytest.raises(ValueError, match="unstable"):
        load_identified_tf(save_identified_tf(tmp_path / "u.yaml", bad))
    (tmp_path / "x.yaml").write_text("kind: something_else\n")
    with pytest.raises(ValueError, match="not an identified-model file"):
        load_identified_tf(tmp_path / "x.yaml")
