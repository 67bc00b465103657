"""Replay node: a recorded run replayed gives the same values in the same order, with /clock."""

import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from lambda_common import contract as c
from lambda_common.diagnostics import ERROR
from lambda_experiments import bag_reader as br
from lambda_experiments.bag_writer import BagWriter
from lambda_experiments.playback import Schedule, parse_remap
from lambda_experiments.recorder_node import RecorderNode
from lambda_experiments.replay_node import ReplayNode

PLAYED = [c.EXHAUST_LAMBDA, c.WATERBRAKE_TORQUE_SETPOINT, c.LAMBDA_VIRTUAL]


def collect(node, names, store):
    """Float64 subscribers appending every value to store[name].

    Reliable with a history deeper than any test's message count: the replay publishes in
    bursts (one per /clock tick), and a keep-last-50 reader of a stalled executor would drop.
    """
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    for name in names:
        node.create_subscription(Float64, name, lambda m, n=name: store.setdefault(n, []).append(m.data), qos)


def replay(ros, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(ReplayNode(context=ros.context, parameter_overrides=overrides))


def test_schedule_maps_bag_time_to_wall_time_with_rate():
    s = Schedule(bag_start_ns=10_000_000_000, wall_start_s=100.0, rate=2.0)
    assert s.due(12_000_000_000) == pytest.approx(101.0)  # 2 s of bag time in 1 s
    assert s.bag_time(101.0) == 12_000_000_000
    with pytest.raises(ValueError):
        Schedule(0, 0.0, 0.0)
    assert parse_remap(["/a:=/b", ""]) == {"/a": "/b"}
    with pytest.raises(ValueError):
        parse_remap(["/a=/b"])


def test_replaying_a_recorded_run_reproduces_values_in_order_with_clock(ros, tmp_path):
    node = ros.node("live_publisher")
    pubs = {t.name: node.create_publisher(Float64, t.name, c.qos_profile(t)) for t in PLAYED}
    rec = ros.add(
        RecorderNode(
            context=ros.context,
            parameter_overrides=[
                Parameter("output_dir", value=str(tmp_path / "run")),
                Parameter("topics", value=[t.name for t in PLAYED]),
            ],
        )
    )
    assert ros.wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 10.0)
    live = {t.name: [] for t in PLAYED}
    rng = np.random.default_rng(9)
    for _ in range(60):  # a short "test-bed run": 60 samples at 200 Hz with random values
        for t in PLAYED:
            v = float(rng.normal())
            pubs[t.name].publish(Float64(data=v))
            live[t.name].append(v)
        time.sleep(0.005)
    assert ros.wait_for(lambda: rec.received == 180, 10.0), rec.status_line()
    bag = rec.bag_path
    rec.close_bag()
    info = br.bag_info(bag)

    got, clocks = {}, []
    sink = ros.node("offline_consumer")
    collect(sink, [t.name for t in PLAYED], got)
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    sink.create_subscription(  # best effort as /clock is offered, but deep: no clock overwritten unseen
        Clock,
        c.CLOCK.name,
        lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        QoSProfile(depth=10000, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    player = replay(ros, bags=[str(bag)], rate=2.0, wait_for_subscribers=3)
    assert ros.wait_for(player.finished.is_set, 20.0), player._state
    assert ros.wait_for(lambda: sum(map(len, got.values())) == 180, 5.0)
    # the last /clock (the bag's end) may still be on its way when the player says it has finished
    end = info.start_ns + info.duration_ns
    assert ros.wait_for(lambda: clocks and clocks[-1] == end, 5.0), clocks[-3:]
    for t in PLAYED:
        assert got[t.name] == live[t.name]  # same values, same order, nothing lost
    assert player.published == 180
    assert clocks and all(b >= a for a, b in zip(clocks, clocks[1:], strict=False))
    assert info.start_ns <= clocks[0] and clocks[-1] == info.start_ns + info.duration_ns


def test_topic_filter_remap_and_start_offset(ros, tmp_path):
    ts = get_typestore(Stores.ROS2_JAZZY)
    f64 = ts.types["std_msgs/msg/Float64"]
    bag = tmp_path / "synthetic"
    t0 = 1_000_000_000_000
    with BagWriter(bag) as w:
        w.add_topic(c.LAMBDA_VIRTUAL.name, "std_msgs/msg/Float64")
        w.add_topic(c.EXHAUST_LAMBDA.name, "std_msgs/msg/Float64")
        for i in range(100):  # 10 ms apart: 1 s of recording
            for name in (c.LAMBDA_VIRTUAL.name, c.EXHAUST_LAMBDA.name):
                w.write(
                    name, t0 + i * 10_000_000, ts.serialize_cdr(f64(data=float(i)), "std_msgs/msg/Float64")
                )
    got = {}
    sink = ros.node("filter_consumer")
    collect(sink, ["/replayed/lambda", c.EXHAUST_LAMBDA.name], got)
    player = replay(
        ros,
        bags=[str(bag)],
        rate=5.0,
        start_offset_s=0.5,
        topics=[c.LAMBDA_VIRTUAL.name],
        remap=[f"{c.LAMBDA_VIRTUAL.name}:=/replayed/lambda"],
        wait_for_subscribers=1,
    )
    assert ros.wait_for(player.finished.is_set, 20.0), player._state
    assert ros.wait_for(lambda: len(got.get("/replayed/lambda", [])) == 50, 5.0), got
    assert got["/replayed/lambda"] == [float(i) for i in range(50, 100)]
    assert c.EXHAUST_LAMBDA.name not in got


def test_missing_bag_and_bad_rate_are_reported_not_fatal(ros, tmp_path):
    player = replay(ros, bags=[str(tmp_path / "nope")])
    level, message, _ = player.diagnostics.get("replay")
    assert level == ERROR and "nope" in message
    result = player.set_parameters([Parameter("rate", value=0.0)])[0]
    assert not result.successful and "rate" in result.reason
    assert player.get_parameter("rate").value == 1.0


def test_clock_rate_is_the_parameter_whatever_the_message_rate(ros, tmp_path):
    """Issue 20.6: /clock went out at 156/s with clock_rate_hz 100 (one extra per message stamp).

    A dense bag (1 kHz stamps on two topics) replayed at rate 1 with clock_rate_hz 50: /clock at
    most 50/s of wall time, no message received before the clock reached its stamp.
    """
    from lambda_experiments.playback import ClockPacer

    p = ClockPacer(0.02, 0.0)
    ticks = 0
    for k in range(100000):  # 10 s polled every 0.1 ms, with a 0.5 s stall in the middle
        now = k * 1e-4 + (0.5 if k > 50000 else 0.0)
        if p.due(now):
            p.tick(now)
            ticks += 1
    assert ticks <= 10.5 / 0.02 + 1

    ts = get_typestore(Stores.ROS2_JAZZY)
    f64 = ts.types["std_msgs/msg/Float64"]
    bag = tmp_path / "dense"
    t0 = 5_000_000_000
    with BagWriter(bag) as w:
        for name in (c.LAMBDA_VIRTUAL.name, c.EXHAUST_LAMBDA.name):
            w.add_topic(name, "std_msgs/msg/Float64")
        for i in range(1500):  # 1.5 s at 1 kHz
            for name in (c.LAMBDA_VIRTUAL.name, c.EXHAUST_LAMBDA.name):
                w.write(name, t0 + i * 1_000_000, ts.serialize_cdr(f64(data=float(i)), "std_msgs/msg/Float64"))
    events = []  # what the player published, in order, with the wall time

    class Player(ReplayNode):
        def _publish_clock(self, bag_ns):
            events.append(("clock", time.monotonic(), int(bag_ns)))
            super()._publish_clock(bag_ns)

        def _publish_message(self, m):
            events.append(("message", time.monotonic(), m.timestamp_ns))
            super()._publish_message(m)

    overrides = [Parameter(k, value=v) for k, v in {"bags": [str(bag)], "clock_rate_hz": 50.0}.items()]
    player = ros.add(Player(context=ros.context, parameter_overrides=overrides))
    assert ros.wait_for(player.finished.is_set, 20.0), player._state
    clocks = [(t, ns) for kind, t, ns in events if kind == "clock"]
    assert player.published == 3000
    span = clocks[-1][0] - player._pacer.start_s  # from the pacer's first tick time (<= the first /clock)
    assert len(clocks) <= span * 50.0 + 1, (len(clocks), span)  # <= 50/s, not one per message stamp
    assert clocks[-1][1] == t0 + 1499 * 1_000_000
    assert all(b[1] >= a[1] for a, b in zip(clocks, clocks[1:], strict=False))
    latest = -1
    for kind, _t, ns in events:  # time never lags a published message
        if kind == "clock":
            latest = ns
        else:
            assert ns <= latest
