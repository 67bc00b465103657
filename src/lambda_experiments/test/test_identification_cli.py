"""identify: a synthetic identification bag (PRBS on the EM command, Eq. 3.48 torque) -> model file."""

import control
import numpy as np
import pytest
import scipy.signal as sig
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from lambda_common import contract as c
from lambda_experiments.identify_cli import main
from lambda_model.identification import load_identified_tf, prbs

NUM = [1485.7, 7345.2]
DEN = [1.0, 3.1475, 6.6877, 3.0062]
DT = 0.01


def _write_bag(path, t, cmd, torque, speed):
    ts = get_typestore(Stores.ROS2_JAZZY)
    F64 = ts.types["std_msgs/msg/Float64"]
    JS = ts.types["sensor_msgs/msg/JointState"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    t0 = 1_700_000_000_000_000_000
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cc = w.add_connection(c.EM_COMMAND.name, F64.__msgtype__, typestore=ts)
        cj = w.add_connection(c.JOINT_STATES.name, JS.__msgtype__, typestore=ts)
        for k in range(len(t)):
            stamp = t0 + int(round(t[k] * 1e9))
            w.write(cc, stamp, ts.serialize_cdr(F64(data=float(cmd[k])), F64.__msgtype__))
            # the torque sample is published 2 ms after the command (its own clock)
            st = stamp + 2_000_000
            msg = JS(
                header=Header(stamp=Time(sec=st // 10**9, nanosec=st % 10**9), frame_id=""),
                name=list(c.JOINT_NAMES),
                position=np.zeros(3),
                velocity=np.array([speed, 0.0, 0.0]),
                effort=np.array([0.0, float(torque[k]), 0.0]),
            )
            w.write(cj, st, ts.serialize_cdr(msg, JS.__msgtype__))


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    # PRBS about 0.04 V, the EM at rest at 0.04 V before the record starts; 30 dB SNR torque
    p = prbs(8, clock_period_s=0.2, amplitude=0.02, offset=0.04, seed=4, dt=DT, duration_s=120.0)
    _, dy, _ = sig.lsim((NUM, DEN), p.u - 0.04, p.t, interp=False)
    y0 = control.tf(NUM, DEN).dcgain() * 0.04 + dy
    rng = np.random.default_rng(3)
    y = y0 + rng.normal(0, np.std(dy) / 10**1.5, len(y0))
    path = tmp_path_factory.mktemp("bags") / "em_prbs"
    _write_bag(path, p.t, p.u, y, speed=167.55)
    return path


def test_identify_writes_a_model_that_matches_eq_3_48(bag, tmp_path, capsys):
    out = tmp_path / "id"
    rc = main(
        [
            str(bag),
            "--input",
            c.EM_COMMAND.name,
            "--output",
            f"{c.JOINT_STATES.name}:effort[electric_motor]",
            "--poles",
            "3",
            "--zeros",
            "1",
            "--out",
            str(out),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    g = load_identified_tf(out / "model.yaml")
    g_true = control.tf(NUM, DEN)
    assert np.sort_complex(g.poles()) == pytest.approx(np.sort_complex(g_true.poles()), rel=0.02)
    assert g.zeros() == pytest.approx(g_true.zeros(), rel=0.02)
    assert g.dcgain() == pytest.approx(g_true.dcgain(), rel=0.02)
    w = np.logspace(-1, 1, 30)
    assert np.abs(g(1j * w) / g_true(1j * w) - 1).max() < 0.03
    doc = yaml.safe_load((out / "model.yaml").read_text())
    assert len(doc["data"]["bag_sha256"]) == 64 and len(doc["data"]["data_sha256"]) == 64
    assert doc["validation"]["fit_percent"] > 90
    assert doc["validation"]["residual_whiteness"]["passed"]
    assert doc["estimation"]["dt_s"] == pytest.approx(DT)
    report = (out / "report.md").read_text()
    for fig in (
        "fig_3_4_data.png",
        "fig_3_5_validation.png",
        "fig_3_6_validation_input.png",
        "residuals.png",
    ):
        assert fig in report
        assert (out / "figures" / fig).stat().st_size > 5000


def test_identify_refuses_a_constant_signal(bag, tmp_path, capsys):
    # the engine speed is constant in this bag: as an input it is not persistently exciting
    rc = main(
        [
            str(bag),
            "--input",
            f"{c.JOINT_STATES.name}:velocity[engine]",
            "--output",
            c.EM_COMMAND.name,
            "--poles",
            "1",
            "--zeros",
            "0",
            "--out",
            str(tmp_path / "x"),
        ]
    )
    assert rc == 1
    assert "not persistently exciting" in capsys.readouterr().err
    rc = main([str(bag), "--input", "/nope", "--output", c.EM_COMMAND.name, "--poles", "1", "--zeros", "0"])
    assert rc == 1
    assert "not in" in capsys.readouterr().err
