"""Experiment runner end to end on a short simulated load step: graph of processes, bag, report."""

import json
import math
import pathlib

import pytest

from lambda_experiments.experiment import ExperimentError, load_experiment
from lambda_experiments.runner import run_experiment

PROFILE = """\
name: short_step
description: test profile, 1600 rpm, 300 -> 500 N*m
speed_rpm: 1600
segments:
  - {type: step, torque: 300, dwell: 4, phase: "300 N*m"}
  - {type: step, torque: 500, dwell: 10, phase: "500 N*m"}
"""


def _experiment(tmp_path, **over):
    (tmp_path / "short_step.yaml").write_text(PROFILE)
    doc = {
        "schema": "lambda-testbed/experiment",
        "version": 1,
        "name": "short_pi",
        "title": "short PI step",
        "load_profile": "short_step.yaml",
        "speed_rpm": 1600,
        "controller": {"type": "pi", "params_file": "pi_baseline.yaml", "feedback": "virtual"},
        "plant": {"seed": 5, "noise": True},
        "time": {"accelerated": True, "rate": 4.0},
        "graph": "processes",
        "baseline": True,
        **over,
    }
    import yaml

    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_bad_experiment_files_name_the_field(tmp_path):
    with pytest.raises(ExperimentError, match="controller.*'type'"):
        load_experiment(_experiment(tmp_path, controller={"type": "lqr"}))
    with pytest.raises(ExperimentError, match=r"unknown field\(s\) \['colour'\]"):
        load_experiment(_experiment(tmp_path, colour="red"))
    with pytest.raises(ExperimentError, match="speed_rpm"):
        load_experiment(_experiment(tmp_path, speed_rpm=5000))
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load_experiment(_experiment(tmp_path, load_profile="nope.yaml"))


def test_every_shipped_experiment_file_loads():
    root = pathlib.Path(__file__).resolve().parents[1] / "src/lambda_experiments/config/experiments"
    files = sorted(root.glob("*.yaml"))
    assert len(files) >= 7
    for f in files:
        try:
            exp = load_experiment(f)
        except FileNotFoundError as exc:  # controllers written by the design pipeline
            assert "mu_controller_" in str(exc), exc
            continue
        assert exp.load_profile.is_file()


def test_short_step_runs_end_to_end_with_baseline_and_report(tmp_path):
    """Processes started through their executables, the profile followed to its end, a clean stop,
    a bag with the contract topics, a report whose figures and numbers come from the physics."""
    out = run_experiment(_experiment(tmp_path), tmp_path / "reports")
    summary = json.loads((out / "summary.json").read_text())
    for name in ("fig_torques.png", "fig_lambda_command.png", "fig_pim_ntc.png", "fig_emissions_lambda.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert (out / "summary.md").read_text().startswith("# short PI step")
    from lambda_experiments import bag_reader

    info = bag_reader.bag_info(out / "bag")
    for topic in ("/testbed/joint_states", "/sim/lambda_cylinder", "/lambda/virtual", "/testbed/em/command",
                  "/lambda/reference", "/testbed/waterbrake/torque_setpoint"):
        assert info.topics[topic].count > 100, topic
    (step,) = summary["steps"]
    assert (step["torque_from"], step["torque_to"]) == (300.0, 500.0)
    assert 1.4 < step["lambda_min"] < 3.2  # the dip below the new steady state (about 3.15)
    assert 0.0 < step["command_peak_v"] <= 0.2  # assists, inside the PI's limits
    (cmp,) = summary["versus_baseline"]
    assert cmp["lambda_deficit_baseline"] > 0.0
    assert cmp["lambda_deficit"] < cmp["lambda_deficit_baseline"]  # EM assist cuts the deficit
    assert math.isnan(summary["opacity_peak_pct"]) or summary["opacity_peak_pct"] >= 0.0
    # settled plateaus against the static model of Ch. 4 (the EM back at rest): within 3 %
    plateaus = [p for p in summary["plateaus"] if "p_im_error" in p]
    assert [p["brake_setpoint_Nm"] for p in plateaus] == [500.0]  # the 4 s base is shorter than a plateau
    for p in plateaus:
        assert abs(p["p_im_error"]) < 0.03 * p["p_im_static"]
        assert abs(p["N_tc_error"]) < 0.03 * p["N_tc_static"]
