"""Comparison: two synthetic bags with known offsets give the known errors; exit status for scripts."""

import json

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from lambda_common import contract as c
from lambda_experiments.bag_writer import BagWriter
from lambda_experiments.compare import common_grid, compare_signals, find_plateaus, resample
from lambda_experiments.compare_cli import main
from lambda_experiments.series import parse_signal, read_series

TS = get_typestore(Stores.ROS2_JAZZY)
F64 = "std_msgs/msg/Float64"
JS = "sensor_msgs/msg/JointState"
STEPS = [(0.0, 300.0), (10.0, 400.0), (20.0, 300.0), (30.0, 500.0)]  # Exp. I-like brake set-point [N*m]
N_E0 = 1600 * np.pi / 30  # 1600 rpm [rad/s]


def setpoint(t):
    return np.select([t >= s for s, _ in reversed(STEPS)], [v for _, v in reversed(STEPS)])


def lam(t):
    return 2.0 + 0.2 * np.sin(0.5 * t)


def write_bag(path, start_ns, rate_hz, lam_offset, speed_gain):
    """40 s run: set-point, lambda(t) + offset, engine speed = N_e0 + 0.05 (T-300) + speed_gain (T-300)."""
    f64, js = TS.types[F64], TS.types[JS]
    header = TS.types["std_msgs/msg/Header"]
    stamp = TS.types["builtin_interfaces/msg/Time"]
    with BagWriter(path) as w:
        w.add_topic(c.WATERBRAKE_TORQUE_SETPOINT.name, F64)
        w.add_topic(c.LAMBDA_VIRTUAL.name, F64)
        w.add_topic(c.JOINT_STATES.name, JS)
        for t in np.arange(0.0, 40.0 + 1e-9, 1.0 / rate_hz):
            ns = start_ns + int(round(t * 1e9))
            sp = float(setpoint(t))
            w.write(c.WATERBRAKE_TORQUE_SETPOINT.name, ns, TS.serialize_cdr(f64(data=sp), F64))
            w.write(c.LAMBDA_VIRTUAL.name, ns, TS.serialize_cdr(f64(data=float(lam(t)) + lam_offset), F64))
            v = N_E0 + 0.05 * (sp - 300) + speed_gain * (sp - 300)
            msg = js(
                header=header(stamp=stamp(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
                name=list(c.JOINT_NAMES),
                position=np.zeros(3),
                velocity=np.array([v, 0.0, 3000.0]),
                effort=np.array([sp, 0.0, 0.0]),
            )
            w.write(c.JOINT_STATES.name, ns, TS.serialize_cdr(msg, JS))


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    write_bag(root / "testbed", 1_700_000_000_000_000_000, 50.0, 0.0, 0.0)
    write_bag(root / "sim", 5_000_000_000, 40.0, 0.05, 0.01)  # other epoch, other rate, known offsets
    return root / "testbed", root / "sim"


def test_core_known_offset_and_plateaus():
    t = np.linspace(0.0, 40.0, 4001)
    r = compare_signals(t, lam(t), t[::2], lam(t[::2]) - 0.03)
    assert r.rms == pytest.approx(0.03, abs=1e-4) and r.max_deviation == pytest.approx(0.03, abs=1e-4)
    ps = find_plateaus(t, setpoint(t), tol=1.0, min_duration_s=2.0)
    assert [p.value for p in ps] == [300.0, 400.0, 300.0, 500.0]
    assert ps[1].t_start == pytest.approx(10.0) and ps[1].t_end == pytest.approx(19.99)
    assert list(resample([0.0, 1.0], [1.0, 5.0], [0.5, 1.0, 2.0], "hold")) == [1.0, 5.0, 5.0]
    with pytest.raises(ValueError, match="overlap"):
        common_grid([0.0, 1.0], [2.0, 3.0])


def test_series_fields_by_joint_name(bags):
    s = read_series(bags[0], ["/testbed/joint_states:velocity[engine]", c.LAMBDA_VIRTUAL.name])
    assert s["/testbed/joint_states:velocity[engine]"].y[0] == pytest.approx(N_E0)
    assert s[c.LAMBDA_VIRTUAL.name].y.size == 2001
    assert parse_signal("/x:a.b[2]").path == (("a", None), ("b", "2"))
    with pytest.raises(ValueError, match="no entry 'propeller'"):
        read_series(bags[0], ["/testbed/joint_states:velocity[propeller]"])


def test_cli_known_errors_report_and_exit_status(bags, tmp_path, capsys):
    a, b = bags
    out = tmp_path / "report"
    speed = f"{c.JOINT_STATES.name}:velocity[engine]"
    rc = main(
        [
            str(a),
            str(b),
            "-s",
            c.LAMBDA_VIRTUAL.name,
            "-s",
            speed,
            "--out",
            str(out),
            "--tol",
            f"{c.LAMBDA_VIRTUAL.name}:rms=0.06",
            "--tol",
            f"{speed}:ss=2.001",
            "--names",
            "test bed,simulation",
        ]
    )
    assert rc == 0, capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert [p["value"] for p in summary["plateaus"]] == [300.0, 400.0, 300.0, 500.0]
    by = {s["a"]: s for s in summary["signals"]}
    lam_s = by[c.LAMBDA_VIRTUAL.name]
    assert lam_s["rms"] == pytest.approx(0.05, abs=1e-4)
    assert lam_s["max_deviation"] == pytest.approx(0.05, abs=1e-4)
    assert [p["error"] for p in lam_s["steady_state"]] == pytest.approx([0.05] * 4, abs=1e-4)
    # engine speed offset 0.01 (T - 300): steady-state errors 0, 1, 0, 2 rad/s on the four plateaus
    assert [p["error"] for p in by[speed]["steady_state"]] == pytest.approx([0.0, 1.0, 0.0, 2.0], abs=1e-9)
    assert by[speed]["max_deviation"] == pytest.approx(2.0, abs=1e-9)
    md = (out / "summary.md").read_text()
    assert "within tolerances" in md and "velocity[engine]" in md
    for s in summary["signals"]:
        assert (out / s["plot"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # outside a tolerance -> 1
    assert main([str(a), str(b), "-s", c.LAMBDA_VIRTUAL.name, "--tol", "max=0.04"]) == 1
    assert main([str(a), str(b), "-s", speed, "--tol", f"{speed}:ss=1.5", "--no-plots"]) == 1
    assert "OUTSIDE" in capsys.readouterr().out


def test_cli_usage_and_io_errors_exit_2(bags, tmp_path, capsys):
    a, b = bags
    assert main([str(a), str(tmp_path / "missing"), "-s", c.LAMBDA_VIRTUAL.name]) == 2
    assert "missing" in capsys.readouterr().err
    assert main([str(a), str(b), "-s", "/not/recorded"]) == 2
    assert "/not/recorded" in capsys.readouterr().err
    assert main([str(a), str(b), "-s", c.LAMBDA_VIRTUAL.name, "--tol", "median=1"]) == 2
    assert main([str(a), str(b)]) == 2  # no --signal
