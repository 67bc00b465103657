"""Design-model file schema v1: round trip, determinism, validation naming the field."""

from pathlib import Path

import control as ct
import numpy as np
import pytest
import yaml

from lambda_model.design_model import DesignModelError, read_design_model, write_design_model

SHA = "ab" * 32


def model_kwargs():
    s = ct.tf("s")
    return {
        "operating_point": {"N_e_rpm": 1600.0, "M_brake_Nm": 300.0, "m_f_kg_s": 0.006, "lambda": 2.0},
        "G_n": ct.ss(5.0 / ((s + 1) * (0.2 * s + 1) * (0.05 * s + 1) * (0.01 * s + 1))),
        "G_d_n": ct.ss(-0.004 / ((s + 1) * (0.5 * s + 1) * (0.1 * s + 1) * (0.05 * s + 1) * (0.02 * s + 1))),
        "W_G": (0.5 * s + 0.2) / (0.1 * s + 1),
        "W_Gd": 0.3 * (s + 1) ** 2 / (0.2 * s + 1) ** 2,
        "parameter_set_sha256": SHA,
        "provenance": {"source": "unit test", "tool": "pytest"},
    }


def test_round_trip_and_byte_identical(tmp_path):
    kw = model_kwargs()
    h1 = write_design_model(tmp_path / "a.yaml", **kw)
    h2 = write_design_model(tmp_path / "b.yaml", **kw)
    assert (tmp_path / "a.yaml").read_bytes() == (tmp_path / "b.yaml").read_bytes()
    assert h1 == h2
    m = read_design_model(tmp_path / "a.yaml")
    assert m.sha256 == h1 and m.version == 1 and m.parameter_set_sha256 == SHA
    assert m.operating_point == kw["operating_point"]
    assert m.provenance == kw["provenance"]
    w = np.logspace(-2, 2, 9)
    for name in ("G_n", "G_d_n", "W_G", "W_Gd"):
        np.testing.assert_allclose(
            np.asarray(getattr(m, name)(1j * w)), np.asarray(kw[name](1j * w)), rtol=1e-12, err_msg=name
        )
    assert float(ct.dcgain(m.G_n)) > 0 > float(ct.dcgain(m.G_d_n))
    # re-writing what was read reproduces the file
    h3 = write_design_model(
        tmp_path / "c.yaml",
        operating_point=m.operating_point,
        G_n=m.G_n,
        G_d_n=m.G_d_n,
        W_G=m.W_G,
        W_Gd=m.W_Gd,
        parameter_set_sha256=m.parameter_set_sha256,
        provenance=m.provenance,
    )
    assert h3 == h1


def _mutate(tmp_path, fn):
    p = tmp_path / "m.yaml"
    write_design_model(p, **model_kwargs())
    doc = yaml.safe_load(p.read_text())
    fn(doc)
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.mark.parametrize(
    ("mutation", "field"),
    [
        (lambda d: d.pop("G_n"), "G_n"),
        (lambda d: d.update(schema="other"), "schema"),
        (lambda d: d.update(version=2), "version"),
        (lambda d: d["G_n"]["A"].pop(), "G_n.A"),
        (lambda d: d["G_d_n"]["B"].append([1.0]), "G_d_n.B"),
        (lambda d: d["G_n"]["C"][0].__setitem__(0, "x"), "G_n.C[0][0]"),
        (lambda d: d["W_G"].update(den=[1.0, -1.0]), "W_G"),
        (lambda d: d["W_Gd"].update(num=[1.0, 2.0, 3.0, 4.0]), "W_Gd"),
        (lambda d: d.update(parameter_set_sha256="123"), "parameter_set_sha256"),
        (lambda d: d["provenance"].update(x=1), "provenance.x"),
        (lambda d: d["operating_point"].update(N_e_rpm=float("nan")), "operating_point.N_e_rpm"),
        (lambda d: d.update(extra=1), "extra"),
    ],
)
def test_validation_errors_name_the_field(tmp_path, mutation, field):
    p = _mutate(tmp_path, mutation)
    with pytest.raises(DesignModelError, match=field.replace("[", r"\[").replace("]", r"\]")):
        read_design_model(p)


def test_writer_validates_arguments(tmp_path):
    kw = model_kwargs()
    kw["G_n"] = ct.ss(kw["G_n"]).sample(0.1)
    with pytest.raises(DesignModelError, match="G_n: must be continuous"):
        write_design_model(tmp_path / "x.yaml", **kw)


def test_example_file_of_the_controller_package_is_valid():
    repo = Path(__file__).resolve().parents[3]
    p = repo / "src" / "lambda_mu_controller" / "config" / "example_design_model_1600rpm.yaml"
    m = read_design_model(p)
    assert "EXAMPLE" in m.provenance["kind"]
    assert m.G_n.nstates == 4 and m.G_d_n.nstates == 5
    assert float(ct.dcgain(m.G_n)) > 0 > float(ct.dcgain(m.G_d_n))
    assert np.all(m.G_n.poles().real < 0) and np.all(m.G_d_n.poles().real < 0)
