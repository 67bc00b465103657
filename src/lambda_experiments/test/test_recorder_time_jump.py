"""Recorder when simulated time goes backwards: recording goes on, one time base per bag."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter
from rosbags.typesys import Stores, get_typestore

from lambda_common import contract
from lambda_common.diagnostics import WARN
from lambda_experiments import bag_reader
from lambda_experiments.recorder_node import RecorderNode


@pytest.fixture
def ros(ros_single):
    """Single-threaded harness."""
    return ros_single


def test_backward_clock_jump_continues_in_a_new_bag(ros, tmp_path):
    out = tmp_path / "bag"
    overrides = [
        Parameter("use_sim_time", value=True),
        Parameter("output_dir", value=str(out)),
        Parameter("topics", value=[contract.LAMBDA_VIRTUAL.name]),
    ]
    rec = ros.add(RecorderNode(context=ros.context, parameter_overrides=overrides))
    src = ros.node("recorder_time_jump_src")
    F64 = contract.msg_class(contract.LAMBDA_VIRTUAL)
    pub = src.create_publisher(F64, contract.LAMBDA_VIRTUAL.name, contract.qos_profile(contract.LAMBDA_VIRTUAL))
    ck = src.create_publisher(
        contract.msg_class(contract.CLOCK), contract.CLOCK.name, contract.qos_profile(contract.CLOCK)
    )
    assert ros.wait_for(lambda: pub.get_subscription_count() >= 1 and ck.get_subscription_count() >= 1, 15.0)

    def clock(t):
        msg = contract.msg_class(contract.CLOCK)()
        ns = round(t * 1e9)
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        for _ in range(50):
            ck.publish(msg)
            if ros.wait_for(lambda: rec.get_clock().now().nanoseconds == ns, 0.1):
                return
        raise AssertionError(f"the recorder's clock did not reach {t} s")

    runs = {5.0: [1.0, 1.1, 1.2, 1.3], 0.0: [2.0, 2.1, 2.2], 0.1: [3.0, 3.1]}  # start time -> values
    bags = []
    for t0, values in runs.items():  # 5 s, then back to 0 (simulator restart), then 0.45 s -> 0.1 s
        clock(t0)
        # the jump callback opens the new bag (in the executor's thread, right after the clock moved)
        assert ros.wait_for(lambda: rec.bag_path is not None and rec.bag_path not in bags, 5.0)
        bags.append(rec.bag_path)
        for k, v in enumerate(values):
            clock(t0 + 0.1 * k + 0.05)
            n = rec.written
            pub.publish(F64(data=v))
            assert ros.wait_for(lambda n=n: rec.written > n, 5.0)
    level, message, _ = rec.diagnostics.get("time")
    assert level == WARN and message.startswith("simulated time went back from 0.250 s to 0.100 s: bag ")
    rec.close_bag()
    # three bags (a _2 suffix when two open within one wall-clock second), each one run, rising log times
    assert bags[0] == out and len(set(bags)) == 3 and all(b.parent == out.parent for b in bags)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for bag, (t0, values) in zip(bags, runs.items(), strict=True):
        msgs = list(bag_reader.iter_messages(bag))
        stamps = [m.timestamp_ns * 1e-9 for m in msgs]
        assert stamps == pytest.approx([t0 + 0.1 * k + 0.05 for k in range(len(values))], abs=1e-9)
        got = [bag_reader.deserialize(m.data, m.msgtype, typestore).data for m in msgs]
        assert got == values
