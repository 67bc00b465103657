"""identify: the plant's applied EM command as the input (``--input auto``, header stamps).

A synthetic bag reproduces the timing of a recorded identification run on simulated time: the PRBS
source publishes the command at its 10 ms ticks (the recorder logs it at that simulated time), the
plant takes it at the start of its next step -- one period later, or two when the message arrives
after the plant's tick (30 % here) -- and publishes what it applied (``/sim/em/command_applied``,
stamped with the step's start) and the EM torque of Eq. 3.48 (``/testbed/joint_states``, stamped
with the sample time).  The stamps are a few ns off the 10 ms grid, as a float simulated clock's
are (identify holds the input sample stamped within a quarter period of a grid time; with the
resampler's own 1e-11 s the zero here was 2.8 % off).  From the applied command and the header
stamps the estimate meets the issue's 2 % on the poles, the zero and the DC gain; the command as
logged (the earlier default) leads the plant's input by 1-2 periods, which moves the zero by
10-30 %.  At this SNR (~30 dB, 1 min of fit data) the zero is noise-limited: 0.2-1.8 % over the
noise seeds 1-8 (1.4 % with the seed used here), the poles and DC gain within 0.4 %.
"""

import control
import numpy as np
import pytest
import scipy.signal as sig
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from lambda_common import contract as c
from lambda_experiments.identify_cli import APPLIED_COMMAND_SIGNAL, COMMAND_SIGNAL, default_input, main, sample_time
from lambda_model.identification import load_identified_tf, prbs

NUM = [1485.7, 7345.2]  # Eq. 3.48, command [V] -> EM torque [N*m]
DEN = [1.0, 3.1475, 6.6877, 3.0062]
DT = 0.01  # [s] plant period
OUTPUT = f"{c.JOINT_STATES.name}:effort[{c.JOINT_ELECTRIC_MOTOR}]"
T0 = 1_700_000_000_000_000_000  # [ns] simulated-time origin of the bag


def _run_signals(duration_s=120.0, seed=5):
    """Command as published (times, values), applied per plant step, EM torque at the step ends."""
    rng = np.random.default_rng(seed)
    p = prbs(8, clock_period_s=0.2, amplitude=0.02, offset=0.04, seed=4, dt=DT, duration_s=duration_s)
    n = len(p.t)
    # command of source tick k reaches the plant for step k + 1, or k + 2 when it arrives late
    arrive = np.arange(n) + 1 + (rng.uniform(size=n) < 0.3)
    latest = np.full(n, -1)
    for k, a in enumerate(arrive):
        if a < n:
            latest[a] = max(latest[a], k)
    latest = np.maximum.accumulate(latest)  # the newest command received by each step
    u_applied = np.where(latest >= 0, p.u[np.maximum(latest, 0)], 0.04)  # 0.04 V before the record
    du = np.r_[u_applied - 0.04, 0.0]
    t_out = np.arange(n + 1) * DT
    _, dy, _ = sig.lsim((NUM, DEN), du, t_out, interp=False)  # ZOH: y[k] from the inputs before k * DT
    y0 = control.tf(NUM, DEN).dcgain() * 0.04 + dy
    y = y0 + rng.normal(0.0, np.std(dy) / 10**1.5, len(y0))  # ~30 dB SNR
    return (p.t, p.u), (p.t, u_applied), (t_out, y)


def _write_bag(path, with_applied=True):
    (t_pub, level), (t_app, u_app), (t_out, y) = _run_signals()
    ts = get_typestore(Stores.ROS2_JAZZY)
    F64, JS = ts.types["std_msgs/msg/Float64"], ts.types["sensor_msgs/msg/JointState"]
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]

    def ns(t):
        return T0 + int(round(t * 1e9))

    jitter = np.random.default_rng(7)

    def header(t):  # a simulated clock's stamps: float time rounded to ns, off the grid by a few ns
        v = ns(t) + int(jitter.integers(-5, 6))
        return Header(stamp=Time(sec=v // 10**9, nanosec=v % 10**9), frame_id="")

    def lag():  # the recorder logs with the simulated time it has: the message's own time
        return 1e-6

    msgs = []
    for t, v in zip(t_pub, level, strict=True):
        msgs.append((ns(t + lag()), "cmd", ts.serialize_cdr(F64(data=float(v)), F64.__msgtype__)))
    for k, (t, m) in enumerate(zip(t_out, y, strict=True)):
        js = JS(
            header=header(t),
            name=list(c.JOINT_NAMES),
            position=np.zeros(3),
            velocity=np.array([167.55, 167.55, 3000.0]),
            effort=np.array([300.0 - m, float(m), 0.0]),
        )
        sent = t + lag()
        msgs.append((ns(sent), "js", ts.serialize_cdr(js, JS.__msgtype__)))
        if with_applied and k < len(t_app):
            # published with the output at the end of step k, stamped with its start
            ap = JS(
                header=header(t_app[k]),
                name=[c.JOINT_ELECTRIC_MOTOR],
                position=np.zeros(0),
                velocity=np.zeros(0),
                effort=np.array([float(u_app[k])]),
            )
            msgs.append((ns(t_app[k] + DT + lag()), "app", ts.serialize_cdr(ap, JS.__msgtype__)))
    msgs.sort(key=lambda m: m[0])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {"cmd": w.add_connection(c.EM_COMMAND.name, F64.__msgtype__, typestore=ts)}
        conns["js"] = w.add_connection(c.JOINT_STATES.name, JS.__msgtype__, typestore=ts)
        if with_applied:
            conns["app"] = w.add_connection(c.SIM_EM_COMMAND_APPLIED.name, JS.__msgtype__, typestore=ts)
        for t, key, data in msgs:
            w.write(conns[key], t, data)
    return path


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("applied")
    return _write_bag(root / "with_applied"), _write_bag(root / "command_only", with_applied=False)


def _errors(g):
    g_true = control.tf(NUM, DEN)
    p, p_true = np.sort_complex(g.poles()), np.sort_complex(g_true.poles())
    e_p = float(np.max(np.abs(p - p_true) / np.abs(p_true)))
    e_z = float(abs(g.zeros()[0] - g_true.zeros()[0]) / abs(g_true.zeros()[0]))
    e_k = float(abs(g.dcgain() - g_true.dcgain()) / g_true.dcgain())
    return e_p, e_z, e_k


def _identify(bag, out, *extra):
    argv = [str(bag), "--output", OUTPUT, "--poles", "3", "--zeros", "1", "--out", str(out), *extra]
    assert main(argv) == 0
    return load_identified_tf(out / "model.yaml"), yaml.safe_load((out / "model.yaml").read_text())


def test_auto_input_prefers_the_applied_command_and_header_stamps(bags):
    with_applied, command_only = bags
    assert default_input(with_applied) == APPLIED_COMMAND_SIGNAL
    assert default_input(command_only) == COMMAND_SIGNAL
    assert sample_time(with_applied, [APPLIED_COMMAND_SIGNAL, OUTPUT]) == "header"
    assert sample_time(with_applied, [COMMAND_SIGNAL, OUTPUT]) == "log"  # a Float64 has no stamp


def test_applied_input_meets_two_percent_where_the_logged_command_does_not(bags, tmp_path, capsys):
    with_applied, command_only = bags
    g_app, doc = _identify(with_applied, tmp_path / "auto")
    assert doc["input"] == {"signal": APPLIED_COMMAND_SIGNAL, "chosen": "auto", "time": "header"}
    assert doc["output"] == {"signal": OUTPUT, "time": "header"}
    report = (tmp_path / "auto" / "report.md").read_text()
    assert APPLIED_COMMAND_SIGNAL in report and "header stamps" in report
    g_cmd, doc_cmd = _identify(with_applied, tmp_path / "cmd", "--input", COMMAND_SIGNAL)
    assert doc_cmd["input"] == {"signal": COMMAND_SIGNAL, "chosen": "argument", "time": "log"}
    _, doc_fb = _identify(command_only, tmp_path / "fallback")  # no applied topic: the command, log time
    assert doc_fb["input"] == {"signal": COMMAND_SIGNAL, "chosen": "auto", "time": "log"}
    e_app, e_cmd = _errors(g_app), _errors(g_cmd)
    capsys.readouterr()
    with capsys.disabled():
        for name, (e_p, e_z, e_k), d in (("applied", e_app, doc), ("command", e_cmd, doc_cmd)):
            print(
                f"\n{name:8s} input: poles {e_p:.2%}, zero {e_z:.2%}, DC gain {e_k:.2%}, "
                f"held-out fit {d['validation']['fit_percent']:.2f} %"
            )
    assert max(e_app) < 0.02  # the 2 %: poles, zero and DC gain
    assert e_cmd[1] > 2 * e_app[1]  # the command as logged moves the zero (up to a period's lead)
    w = np.logspace(-1, 1, 30)
    g_true = control.tf(NUM, DEN)
    assert np.abs(g_app(1j * w) / g_true(1j * w) - 1).max() < 0.03
