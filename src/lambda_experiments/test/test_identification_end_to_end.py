"""End to end (issue 10): a recorded identification run -> ``identify`` -> a model the plant uses for Eq. 3.48.

The identification experiment runs as the composed graph (recorder, water-brake bridge holding
600 N*m, plant simulator, PRBS source in one process, lock-step; no controller: the separate-process
graph gives the same figures, tests/test_experiment_runner.py, at a third of the pace) on
accelerated simulated time, the runner
identifies EM command -> EM torque (3 poles, 1 zero) from the bag, and the model is loaded into a
:class:`lambda_model.plant.HybridPlant` through ``em.model_file`` of a parameter file.

Input: the PRBS reaches the plant up to a plant tick (10 ms simulated) after the time the recorder
logs for it, at random; with the EM's zero at -4.94 rad/s (phase lead of a 0.2 s time constant)
that jitter moved the fitted zero by 3-12 % (poles 2-6 %) when the logged ``/testbed/em/command``
was the input.  The plant now publishes the command it applied, stamped with the simulated time it
took effect (``/sim/em/command_applied``); identified from it with header stamps, the recorded
torque is the zero-order-hold response of Eq. 3.48 to the input up to the measurement noise
(sigma 2 N*m), in any timing of the graph.  What remains is the noise: the PRBS is +/-0.1 V about
0.1 V (0 ... 360 N*m of EM torque, the engine carrying 230 ... 600 N*m) over three 18.9 s periods at
rate 2.5.  An offline Monte Carlo of this design (input timing and noise, 130 seeds) gives poles
within 0.4 % (median) / 1.2 % (largest), zero 1 % / 4.1 %, DC gain 0.1 % / 0.4 %; the tolerances
below are those largest values with margin, and the run prints what it achieved.  They are asserted
whenever the recorder kept every applied-command and joint-state sample of the window (header
stamps every 10 ms); if it lost samples, only the pipeline is checked (stable 3-pole/1-zero model,
DC gain within 20 %, the plant runs it at its DC gain), and the test says so.
"""

import json
import math

import numpy as np
import pytest
import yaml

from lambda_experiments.experiment import load_experiment
from lambda_experiments.identify_cli import APPLIED_COMMAND_SIGNAL
from lambda_experiments.runner import graph_nodes, run_experiment
from lambda_model.parameters import default_parameter_file, load_parameters
from lambda_model.plant import HybridPlant

EQ_3_48 = ([1485.7, 7345.2], [1.0, 3.1475, 6.6877, 3.0062])
SETTLE_S = 5.0
PRBS = {"register_length": 6, "clock_period_s": 0.3, "amplitude_V": 0.1, "offset_V": 0.1, "seed": 1}
PERIOD_S = (2**6 - 1) * 0.3  # 18.9 s
BRAKE_NM = 600.0  # the engine carries the brake minus up to ~360 N*m of EM torque
OUTPUT = "/testbed/joint_states:effort[electric_motor]"


def _ident_file(tmp_path):
    doc = {
        "name": "ident_e2e",
        "speed_rpm": 1600.0,
        "brake_setpoint_Nm": BRAKE_NM,
        "controller_active": False,
        "settle_s": SETTLE_S,
        "prbs": PRBS,
        "duration_s": 3 * PERIOD_S,  # 1.5 periods to fit, 1.5 to validate
        "record_topics": ["/testbed/em/command", "/sim/em/command_applied", "/testbed/joint_states", "/diagnostics"],
        # no identify.input: auto, the runner takes the command as the plant applied it (recorded here)
        "plant": {"seed": 3, "noise": True},
        "time": {"accelerated": True, "rate": 20.0},
        "graph": "composed",
    }
    path = tmp_path / "ident.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _rel(a, b) -> float:
    return abs(a - b) / abs(b)


def _match(est, ref):
    """Relative errors of estimated roots against reference roots (greedy nearest match)."""
    est, errs = list(est), []
    for r in sorted(ref, key=abs):
        k = int(np.argmin([abs(e - r) for e in est]))
        errs.append(abs(est.pop(k) - r) / abs(r))
    return errs


def _lost_samples(bag, argv) -> int:
    """Applied-command and joint-state samples missing in the identify window (10 ms header stamps)."""
    from lambda_experiments.series import read_series

    lo, hi = float(argv[argv.index("--start-s") + 1]), float(argv[argv.index("--end-s") + 1])
    s = read_series(bag, [APPLIED_COMMAND_SIGNAL, OUTPUT], time="header")
    t0 = min(v.t_ns[0] for v in s.values())
    lost = 0
    for v in s.values():
        t = (v.t_ns - t0) * 1e-9
        t = t[(t >= lo - 0.02) & (t <= hi + 0.02)]
        lost += int(np.sum(np.round(np.diff(t) / 0.01) - 1))
    return lost


def _largest_command_gap(bag) -> float:
    """Largest interval between the logged EM commands [s]: how much the graph was starved of CPU."""
    from lambda_experiments.series import read_series

    t = read_series(bag, ["/testbed/em/command"])["/testbed/em/command"].t_ns * 1e-9
    return float(np.max(np.diff(t[t > 0])))


def _em_step(params, cmd_V=0.041, t_end=15.0):
    """EM torque (truth) of a HybridPlant after a command step 0 -> cmd_V at 1600 rpm, 300 N*m."""
    plant = HybridPlant(params, noise=False, seed=0)
    plant.steady_state(1600.0, 300.0, 0.0)
    plant.set_inputs(cmd_V=cmd_V)
    t, m = [], []
    for k in range(int(round(t_end / 0.05))):
        y = plant.step(0.05)
        t.append((k + 1) * 0.05)
        m.append(y["M_em"])
    return np.array(t), np.array(m)


def test_identification_file_schema_and_graph(tmp_path):
    """The identification file runs recorder, bridge, plant and PRBS source -- no controller."""
    exp = load_experiment(_ident_file(tmp_path))
    assert exp.identification is not None and exp.controller_type == "none"
    exp.load_profile = tmp_path / "p.yaml"
    exp.load_profile.write_text("segments: []\n")
    from lambda_experiments.runner import identification_profile

    identification_profile(exp, exp.load_profile)
    names = [n.executable for n in graph_nodes(exp, tmp_path / "bag")]
    assert names == ["recorder", "waterbrake_bridge", "plant_sim", "prbs_source"]
    plant = graph_nodes(exp, tmp_path / "bag")[2].parameters
    assert plant["initial_cmd_v"] == PRBS["offset_V"] and plant["initial_torque_nm"] == BRAKE_NM
    shipped = load_experiment("identification_em_prbs.yaml")
    assert shipped.identification.poles == 3 and shipped.identification.zeros == 1
    # the shipped run records the plant's applied command; the runner identifies from it when the bag
    # holds it (input auto), else from the command (the bench)
    assert shipped.identification.input == "auto"
    assert "/sim/em/command_applied" in shipped.record_topics and "/testbed/em/command" in shipped.record_topics
    bad = yaml.safe_load(_ident_file(tmp_path).read_text())
    bad["controller_active"] = True
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    from lambda_experiments.experiment import ExperimentError

    with pytest.raises(ExperimentError, match="controller_active"):
        load_experiment(tmp_path / "bad.yaml")


def test_recorded_run_identifies_g_elm_and_drives_the_plant(tmp_path):
    out = run_experiment(_ident_file(tmp_path), tmp_path / "reports")
    summary = json.loads((out / "summary.json").read_text())
    model_file = out / "identify" / "model.yaml"
    assert model_file.is_file() and (out / "identify" / "report.md").is_file()
    assert (out / "bag").is_dir() and (out / "brake_profile.yaml").is_file()
    doc = yaml.safe_load(model_file.read_text())
    assert doc["data"]["bag_sha256"]
    assert doc["input"] == {"signal": APPLIED_COMMAND_SIGNAL, "chosen": "argument", "time": "header"}

    # -- the identified model against Eq. 3.48
    poles = [complex(*p) for p in summary["poles"]]
    zeros = [complex(*z) for z in summary["zeros"]]
    ref_p, ref_z = np.roots(EQ_3_48[1]), np.roots(EQ_3_48[0])
    e_p, e_z = _match(poles, ref_p), _match(zeros, ref_z)
    e_k = _rel(summary["dc_gain"], EQ_3_48[0][-1] / EQ_3_48[1][-1])
    print(
        f"\nidentified poles {np.round(poles, 4)} (rel. errors {np.round(e_p, 4)}), zero {np.round(zeros, 4)} "
        f"(rel. error {np.round(e_z, 4)}), DC gain {summary['dc_gain']:.1f} N*m/V (rel. error {e_k:.4f}), "
        f"validation fit {summary['fit_percent']:.2f} %, residual tests passed: {summary['residual_tests_passed']}"
    )
    assert all(p.real < 0 for p in poles) and len(poles) == 3 and len(zeros) == 1
    lost = _lost_samples(out / "bag", summary["identify_argv"])
    print(
        f"samples lost by the recorder in the window: {lost}; largest gap of the logged command "
        f"{_largest_command_gap(out / 'bag'):.3f} s (published every 0.01 s: CPU starvation does not bias the fit)"
    )
    clean = lost == 0
    if not clean:
        print("the recorder lost samples: accuracy checks relaxed to the pipeline's")
    assert e_k < (0.01 if clean else 0.2)  # Monte Carlo: largest 0.4 %
    if clean:
        assert max(e_p) < 0.02  # the 2 % (Monte Carlo: largest 1.2 %)
        assert e_z[0] < 0.05  # Monte Carlo: median 1 %, largest 4.1 % (noise-limited)
        assert summary["fit_percent"] > 94.0  # held-out half, noise sigma 2 N*m

    # -- the plant with the identified model in place of Eq. 3.48 (through its parameter file)
    pdoc = yaml.safe_load(default_parameter_file().read_text())
    pdoc["em"]["model_file"] = str(model_file)
    pfile = tmp_path / "params_identified_em.yaml"
    pfile.write_text(yaml.safe_dump(pdoc))
    p_id = load_parameters(pfile)
    assert p_id.em.model_file == str(model_file.resolve())
    assert p_id.em.den == pytest.approx([1.0, *doc["den"][1:]]) and p_id.em.num[-1] == pytest.approx(doc["num"][-1])
    t, m_id = _em_step(p_id)
    _, m_ref = _em_step(load_parameters())
    # Sec. 5.7: 0.041 V -> 100 N*m; the identified model's final value is its DC gain times 0.041 V
    assert m_id[-1] == pytest.approx(0.041 * summary["dc_gain"], rel=1e-3)
    assert m_id[-1] == pytest.approx(100.0, rel=0.01 if clean else 0.2)
    assert m_ref[-1] == pytest.approx(100.0, rel=0.02)
    dev = np.max(np.abs(m_id - m_ref)) / m_ref[-1]
    rise = [t[np.argmax(m >= 0.9 * m[-1])] for m in (m_id, m_ref)]
    print(f"step 0 -> 0.041 V: final {m_id[-1]:.2f} vs {m_ref[-1]:.2f} N*m, largest deviation {dev:.3%} of the final")
    print(f"value, 90 % rise time {rise[0]:.2f} s vs {rise[1]:.2f} s (Eq. 3.48)")
    if clean:
        assert dev < 0.01  # Monte Carlo: largest 0.4 %
        assert math.isclose(rise[0], rise[1], rel_tol=0.03)  # one 0.05 s sample is 1.2 %
