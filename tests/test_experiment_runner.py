"""Experiment runner end to end on a short simulated load step: graph of processes, bag, report.

In lock-step (the default) the report's figures do not depend on the machine: the determinism test
runs a reduced experiment twice, once with two CPU-burning processes beside it, and compares every
figure of summary.json to 1e-9.  The runner refuses unknown parameter names before it starts, and
fails with the node's reason when a node does not reach its working state.
"""

import json
import math
import multiprocessing as mp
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


def test_unknown_parameter_names_are_refused_before_anything_starts(tmp_path):
    ctl = {"type": "pi", "params_file": "pi_baseline.yaml", "parameters": {"pi.kii": 0.1}}
    with pytest.raises(
        ExperimentError, match=r"controller.parameters: unknown parameter 'pi.kii' \(did you mean pi.ki"
    ):
        run_experiment(_experiment(tmp_path, controller=ctl), tmp_path / "reports")
    with pytest.raises(ExperimentError, match="plant.parameters: unknown parameter 'sead'"):
        run_experiment(_experiment(tmp_path, plant={"seed": 5, "parameters": {"sead": 3}}), tmp_path / "reports")
    with pytest.raises(
        ExperimentError, match="virtual_sensor.estimator: must be one of four_input, ntc_only, fused, got 'ntc-only'"
    ):
        run_experiment(_experiment(tmp_path, virtual_sensor={"estimator": "ntc-only"}), tmp_path / "reports")
    assert not (tmp_path / "reports").exists() or not any((tmp_path / "reports").iterdir())
    with pytest.raises(ExperimentError, match="lockstep"):
        load_experiment(_experiment(tmp_path, time={"accelerated": False, "lockstep": True}))


def test_a_node_that_does_not_configure_fails_the_run_with_its_reason(tmp_path):
    """pi.kp = 1000 V/λ (finite, so the experiment file loads; above the controller's 0 .. 100 range):
    the controller's configure is rejected; the run fails naming it (composed graph).  (NaN is refused
    by the experiment loader itself, before anything starts.)"""
    ctl = {"type": "pi", "params_file": "pi_baseline.yaml", "parameters": {"pi.kp": 1.0e3}}
    path = _experiment(tmp_path, controller=ctl, graph="composed", baseline=False)
    with pytest.raises(RuntimeError) as err:
        run_experiment(path, tmp_path / "reports")
    text = str(err.value)
    assert "mu_controller: lifecycle state unconfigured, not active" in text
    assert "pi.kp" in text  # the controller's own reason, from its diagnostics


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
    for topic in (
        "/testbed/joint_states",
        "/sim/lambda_cylinder",
        "/lambda/virtual",
        "/testbed/em/command",
        "/lambda/reference",
        "/testbed/waterbrake/torque_setpoint",
    ):
        assert info.topics[topic].count > 100, topic
    (step,) = summary["steps"]
    assert (step["torque_from"], step["torque_to"]) == (300.0, 500.0)
    assert 1.4 < step["lambda_min"] < 3.2  # the dip below the new steady state (about 3.15)
    assert 0.0 < step["command_peak_v"] <= 0.2  # assists, inside the PI's limits
    (cmp,) = summary["versus_baseline"]
    assert cmp["lambda_deficit_baseline"] > 0.0
    assert cmp["lambda_deficit"] < cmp["lambda_deficit_baseline"]  # EM assist cuts the deficit
    assert math.isnan(summary["opacity_peak_pct"]) or summary["opacity_peak_pct"] >= 0.0
    # the settled ICE-only plateau (EM at rest) against the static model of Ch. 4: within 3 %; the
    # controlled run's EM still assists a little (the PI's integral decays), so its p_im is lower
    from lambda_experiments.experiment_report import load_run, plateau_states

    plateaus = [p for p in plateau_states(load_run(out / "baseline_bag")) if "p_im_error" in p]
    assert [p["brake_setpoint_Nm"] for p in plateaus] == [500.0]  # the 4 s base is shorter than a plateau
    for p in plateaus:
        assert abs(p["p_im_error"]) < 0.03 * p["p_im_static"]
        assert abs(p["N_tc_error"]) < 0.03 * p["N_tc_static"]
    (controlled,) = [p for p in summary["plateaus"] if "p_im_error" in p]
    assert controlled["p_im"] < plateaus[0]["p_im"]  # assisted: less air needed for the same brake torque


REDUCED = """\
name: reduced_step
description: determinism test profile, 1600 rpm, 300 -> 500 N*m
speed_rpm: 1600
segments:
  - {type: step, torque: 300, dwell: 1.5, phase: "300 N*m"}
  - {type: step, torque: 500, dwell: 3.5, phase: "500 N*m"}
"""


def _burn(stop):
    while not stop.is_set():
        sum(i * i for i in range(10000))


def _numbers_equal(a, b, path=""):
    """Every number of two summary.json documents equal to 1e-9 (relative above 1); returns differences."""
    if isinstance(a, dict):
        keys = (set(a) | set(b)) - {"bag", "baseline_bag", "figures"}
        return [d for k in sorted(keys) for d in _numbers_equal(a.get(k), b.get(k), f"{path}.{k}")]
    if isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            return [f"{path}: {a!r} vs {b!r}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in _numbers_equal(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        same = (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-9 * max(1.0, abs(a))
        return [] if same else [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


@pytest.mark.timeout(900)  # two runs, one on a machine loaded on purpose
def test_lockstep_figures_are_the_same_on_a_loaded_machine(tmp_path):
    """The same reduced experiment twice, the second with two CPU-burning processes beside it."""
    (tmp_path / "reduced_step.yaml").write_text(REDUCED)
    path = _experiment(tmp_path, name="reduced", load_profile="reduced_step.yaml", baseline=False)
    quiet = json.loads((run_experiment(path, tmp_path / "quiet") / "summary.json").read_text())
    stop = mp.Event()
    burners = [mp.Process(target=_burn, args=(stop,), daemon=True) for _ in range(2)]
    for b in burners:
        b.start()
    try:
        loaded = json.loads((run_experiment(path, tmp_path / "loaded") / "summary.json").read_text())
    finally:
        stop.set()
        for b in burners:
            b.join(timeout=5.0)
    assert quiet["steps"] and quiet["steps"][0]["lambda_deficit"] > 0.0  # a real run with a step
    assert _numbers_equal(quiet, loaded) == []


@pytest.mark.timeout(900)
def test_composed_graph_gives_the_figures_of_separate_processes(tmp_path):
    """The reduced experiment and its baseline as separate processes and composed (in-process delivery,
    the baseline's graph in a child process): every figure of summary.json equal to 1e-9, and the
    bags hold the same messages at the same log times."""
    (tmp_path / "reduced_step.yaml").write_text(REDUCED)
    path = _experiment(tmp_path, name="reduced", load_profile="reduced_step.yaml", baseline=True)
    sep = run_experiment(path, tmp_path / "processes", graph="processes")
    com = run_experiment(path, tmp_path / "composed", graph="composed")
    a, b = (json.loads((d / "summary.json").read_text()) for d in (sep, com))
    assert a["versus_baseline"] and a["steps"][0]["lambda_deficit"] > 0.0
    assert _numbers_equal(a, b) == []
    from lambda_experiments import bag_reader

    # health and wall-time-paced status are not data: their counts follow the machine
    skip = {"/diagnostics", "/testbed/waterbrake/profile_status", "/rosout"}
    for bag in ("bag", "baseline_bag"):
        msgs = [
            [(m.topic, m.timestamp_ns, len(m.data)) for m in bag_reader.iter_messages(d / bag) if m.topic not in skip]
            for d in (sep, com)
        ]
        assert len(msgs[0]) > 1000, bag
        assert sorted(msgs[0]) == sorted(msgs[1]), bag  # the same messages, each at the same step
        # every message of the composed bag reads back with rosbags (in-process delivery serialises
        # them itself: exact CDR, no trailing bytes)
        with bag_reader.open_bags(com / bag) as reader:
            for conn, _t, data in reader.messages():
                reader.deserialize(data, conn.msgtype)


def test_a_child_run_that_fails_reports_its_own_reason(tmp_path):
    """The composed baseline's child process: its exception comes back as the parent's error text."""
    from lambda_experiments.child_run import run_in_child

    with pytest.raises(RuntimeError, match="has no attribute"):
        run_in_child({"not": "an experiment"}, tmp_path, "baseline_bag", 0)


@pytest.mark.parametrize("graph", ["processes", "composed"])
def test_free_running_graphs_run_end_to_end(tmp_path, graph):
    """``lockstep: false`` (the old accelerated mode) still starts, records and reports: the start of
    processes no longer waits for the recorder to subscribe /lockstep/ack (nobody publishes it then),
    and the composed plant's ``wait_for_subscribers`` is verified against what it was given."""
    (tmp_path / "reduced_step.yaml").write_text(REDUCED)
    path = _experiment(tmp_path, name="reduced", load_profile="reduced_step.yaml", baseline=False, graph=graph)
    out = run_experiment(path, tmp_path / "free", lockstep=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] and summary["steps"][0]["lambda_deficit"] > 0.0
    from lambda_experiments import bag_reader

    assert bag_reader.bag_info(out / "bag").topics["/testbed/em/command"].count > 100
