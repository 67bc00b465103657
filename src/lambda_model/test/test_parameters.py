"""Parameter file, loader errors and the fuel stoichiometry (Table 2.1, Eqs. 2.91-2.93)."""

import math

import pytest
import yaml

from lambda_model.fuel import afr_stoichiometric, fuel_composition
from lambda_model.parameters import (
    ParameterError,
    default_parameter_file,
    load_parameters,
    parameters_from_dict,
)


@pytest.fixture
def raw():
    return yaml.safe_load(default_parameter_file().read_text())


def test_default_file_loads_cat3176b():
    p = load_parameters()
    assert p.engine.z == 6
    assert p.engine.V_d == pytest.approx(10.31e-3, rel=2e-3)  # 125 x 140 mm, 6 cylinders
    assert p.fuel.H_LV == pytest.approx(10378 * 4186.8)  # 43.45 MJ/kg
    assert p.propeller.C_p == 0.01467  # Table 5.3
    assert p.em.num == (1485.7, 7345.2)  # Eq. 3.48
    assert load_parameters(str(default_parameter_file())) == p


def test_afr_st_from_fuel_analysis():
    a, b, y = fuel_composition(86.624, 13.37)
    assert a == pytest.approx(0.07214, abs=3e-5)  # 2.91
    assert b == pytest.approx(0.13264, abs=1e-5)  # 2.92
    assert y == pytest.approx(1.83864, rel=2e-3)
    assert afr_stoichiometric(86.624, 13.37) == pytest.approx(14.554, abs=0.002)  # 2.93
    assert load_parameters().fuel.AFR_st == pytest.approx(14.554, abs=0.002)


def _write(tmp_path, data):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


def test_out_of_range_value_names_field_value_and_range(tmp_path, raw):
    raw["turbine"]["c_t"] = -1.0
    with pytest.raises(ParameterError) as e:
        load_parameters(_write(tmp_path, raw))
    msg = str(e.value)
    assert "turbine.c_t" in msg and "-1.0" in msg and "range" in msg


@pytest.mark.parametrize(
    ("section", "field", "value", "expect"),
    [
        ("engine", "z", 2.5, "engine.z"),
        ("engine", "bore", "wide", "engine.bore"),
        ("ecu", "boost_limiter", 3, "ecu.boost_limiter"),
        ("engine", "eta_v_values", [0.9, 0.9], "engine.eta_v_values"),
        ("shaft", "J_e", math.nan, "shaft.J_e"),
    ],
)
def test_bad_values_rejected(tmp_path, raw, section, field, value, expect):
    raw[section][field] = value
    with pytest.raises(ParameterError, match=expect.replace(".", r"\.")):
        load_parameters(_write(tmp_path, raw))


def test_missing_and_unknown_fields(raw):
    import copy

    d = copy.deepcopy(raw)
    del d["intake"]["V_im"]
    with pytest.raises(ParameterError, match=r"intake\.V_im: missing"):
        parameters_from_dict(d)
    d = copy.deepcopy(raw)
    d["turbine"]["c_tt"] = 1.0
    with pytest.raises(ParameterError, match=r"turbine\.c_tt: unknown"):
        parameters_from_dict(d)
    d = copy.deepcopy(raw)
    del d["gas"]
    with pytest.raises(ParameterError, match="gas: missing"):
        parameters_from_dict(d)


def test_invalid_yaml_and_cross_checks(tmp_path, raw):
    f = tmp_path / "x.yaml"
    f.write_text("engine: [unclosed")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_parameters(f)
    raw["compressor"]["D1_hub"] = 0.2
    with pytest.raises(ParameterError, match=r"compressor\.D1_hub"):
        parameters_from_dict(raw)


def test_replace_validates():
    p = load_parameters()
    q = p.replace("turbine", eta_t_max=0.7)
    assert q.turbine.eta_t_max == 0.7 and p.turbine.eta_t_max != 0.7
    with pytest.raises(ParameterError, match=r"turbine\.eta_t_max"):
        p.replace("turbine", eta_t_max=2.0)


def test_exhaust_oxygen_from_lambda():
    from lambda_model.fuel import o2_volume_fraction

    assert o2_volume_fraction(1.0, 86.624, 13.37) == 0.0
    assert o2_volume_fraction(1e9, 86.624, 13.37) == pytest.approx(1 / 4.76, rel=1e-6)  # air
    x2 = o2_volume_fraction(2.0, 86.624, 13.37)
    assert 0.09 < x2 < 0.11  # ~10 % O2 at lambda 2 (diesel, wet)
    assert o2_volume_fraction(3.0, 86.624, 13.37) > x2
