"""Replay in lock-step: the recording cut into steps of bag time, each step waiting for its readers.

Wall-time replay drops what a slow reader's queue cannot hold (a keep-last reader of a busy
executor: the CI failure of ``tests/test_replay_virtual_sensor.py``, 141 of 200 estimates); in
lock-step the replay coordinates the barrier of :mod:`lambda_common.lockstep` and nothing is lost.
"""

import time
from types import SimpleNamespace

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Float64

from lambda_common import contract as c
from lambda_common.diagnostics import ERROR, OK
from lambda_common.lockstep import Participant
from lambda_experiments.bag_writer import BagWriter
from lambda_experiments.playback import lockstep_steps
from lambda_experiments.replay_node import ReplayNode

TOPIC = c.EXHAUST_LAMBDA.name
T0 = 7_000_000_000


@given(
    st.lists(st.integers(0, 10**6), max_size=60).map(sorted),
    st.integers(0, 10**5),
    st.integers(10**3, 10**5),  # <= 1100 steps per example
)
def test_steps_hold_every_message_once_in_order_never_before_its_time(stamps, start_offset, period):
    start = (stamps[0] if stamps else 0) - start_offset
    msgs = [SimpleNamespace(timestamp_ns=t, i=i) for i, t in enumerate(stamps)]
    steps = list(lockstep_steps(msgs, start, period))
    assert [t for t, _ in steps] == [start + k * period for k in range(len(steps))]  # an even grid
    assert [m.i for _, batch in steps for m in batch] == list(range(len(msgs)))  # each once, in order
    for k, (t_k, batch) in enumerate(steps):
        for m in batch:
            assert m.timestamp_ns <= t_k  # never played before its log time
            assert k == 0 or m.timestamp_ns > t_k - period  # and in the first step that reaches it
    if msgs:
        assert steps[-1][0] - period < msgs[-1].timestamp_ns <= steps[-1][0]  # no step after the last message


def test_steps_refuse_a_recording_out_of_order_and_a_bad_period():
    with pytest.raises(ValueError, match="log-time order"):
        list(lockstep_steps([SimpleNamespace(timestamp_ns=5), SimpleNamespace(timestamp_ns=4)], 0, 1))
    with pytest.raises(ValueError, match="period_ns"):
        list(lockstep_steps([], 0, 0))


def _bag(tmp_path, n, spacing_ns):
    ts = get_typestore(Stores.ROS2_JAZZY)
    f64 = ts.types["std_msgs/msg/Float64"]
    bag = tmp_path / "dense"
    with BagWriter(bag) as w:
        w.add_topic(TOPIC, "std_msgs/msg/Float64")
        for i in range(n):
            w.write(TOPIC, T0 + i * spacing_ns, ts.serialize_cdr(f64(data=float(i)), "std_msgs/msg/Float64"))
    return bag


class SlowReader(Node):
    """A lock-step participant whose callback takes 1 ms and whose queue holds 10 messages."""

    def __init__(self, **kwargs):
        super().__init__("slow_reader", **kwargs)
        self.lockstep = Participant(self, stage=1, enabled=True)
        self.got = []
        self.steps = []
        self.lockstep.on_step(self.steps.append)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(Float64, TOPIC, self._on_value, qos)

    def _on_value(self, msg):
        time.sleep(0.001)
        self.got.append(msg.data)


def _replay(ros, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(ReplayNode(context=ros.context, parameter_overrides=overrides))


def test_a_slow_reader_gets_every_message_in_order_step_by_step(ros, tmp_path):
    """500 messages 2 ms apart (5 per 10 ms step) at an unbounded pace, into a 10-deep queue read at
    1 ms per message: wall-time replay would overwrite most of them; lock-step loses none, and the
    reader (on the replayed /clock) saw one step per 10 ms of bag time."""
    n = 500
    bag = _bag(tmp_path, n, 2_000_000)
    sim_time = [Parameter("use_sim_time", value=True)]  # its steps also wait for the replayed /clock
    reader = ros.add(SlowReader(context=ros.context, parameter_overrides=sim_time))
    player = _replay(ros, bags=[str(bag)], rate=1.0e6, lockstep_participants=["slow_reader"], publish_clock=True)
    assert ros.wait_for(player.finished.is_set, 60.0), player._state
    assert reader.got == [float(i) for i in range(n)]  # the step's acknowledgement waited for every take
    assert player.published == n
    last = T0 + (n - 1) * 2_000_000  # 0.998 s: its step is the one at 1.0 s
    assert reader.steps == [T0 + k * 10_000_000 for k in range(101)] and reader.steps[-1] >= last
    level, message, values = player.diagnostics.get("replay")
    assert level == OK and "lock-step" in message and values["published"] == str(n)
    result = player.set_parameters([Parameter("rate", value=2.0)])[0]  # time cannot go back to the start
    assert not result.successful and "started" in result.reason


def test_lockstep_waits_for_named_participants_and_refuses_loop(ros, tmp_path):
    bag = _bag(tmp_path, 10, 10_000_000)
    player = _replay(ros, bags=[str(bag)], lockstep_participants=["ghost"])
    assert ros.wait_for(lambda: "ghost" in player.diagnostics.get("replay")[1], 5.0), player._state
    assert player.published == 0 and not player.finished.is_set()  # nothing played before everyone is ready
    result = player.set_parameters([Parameter("loop", value=True)])[0]
    assert not result.successful and "loop" in result.reason
    assert player.set_parameters([Parameter("lockstep_period_s", value=0.0)])[0].successful is False
    ros.executor.remove_node(player)
    player.destroy_node()

    looped = _replay(ros, bags=[str(bag)], lockstep_participants=["ghost"], loop=True)
    level, message, _ = looped.diagnostics.get("replay")
    assert level == ERROR and "loop" in message
