"""design_model command: file contents, reproducibility (byte-identical), reading it back."""

import numpy as np

from lambda_model.design_model import read_design_model
from lambda_model.design_model_cli import main


def test_cli_writes_a_valid_reproducible_file(tmp_path, capsys):
    args = ["--family", "1500", "--deltas", "nominal", "--weight-order", "1"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    print(out)
    fa = tmp_path / "a" / "design_model_1500.yaml"
    fb = tmp_path / "b" / "design_model_1500.yaml"
    assert fa.read_bytes() == fb.read_bytes()
    dm = read_design_model(fa)
    assert dm.operating_point["N_e_rpm"] == 1500.0
    assert dm.G_n.nstates == 4 and dm.G_d_n.nstates == 5
    assert float(np.real(dm.G_n(0))) > 0 and float(np.real(dm.G_d_n(0))) < 0
    assert np.all(np.linalg.eigvals(dm.G_n.A).real < 0)
    assert "Hankel bound" in out and "smallest margin" in out


def test_committed_design_models_are_readable():
    from pathlib import Path

    d = Path(__file__).resolve().parents[1] / "config" / "design_models"
    files = sorted(d.glob("design_model_*.yaml"))
    assert {f.name for f in files} >= {
        "design_model_1600.yaml",
        "design_model_1500.yaml",
        "design_model_propeller.yaml",
    }
    from lambda_model.design_model_cli import parameter_set_sha256
    from lambda_model.parameters import load_parameters

    current = parameter_set_sha256(load_parameters())
    for f in files:
        dm = read_design_model(f)
        assert float(np.real(dm.G_n(0))) > 0 and float(np.real(dm.G_d_n(0))) < 0
        # provenance: made from today's parameter set (else re-run scripts/design-controllers.sh --models)
        assert dm.parameter_set_sha256 == current, f"{f.name} was made from another parameter set"
