"""In-process delivery of the composed graph (lambda_common.intra) against what DDS delivers.

A composed graph's nodes exchange messages through :class:`lambda_common.intra.Bus` when every
reader of a topic is in the process; the tests check that this changes nothing a node can see:
each subscription gets every message once, in publication order, as an object of its own; a raw
subscription gets exactly the CDR bytes DDS would give it; and as soon as a reader outside the
process, a transient-local topic or a publishing thread other than the spinning one is involved,
the publication goes through DDS and still arrives exactly once.
"""

import math
import threading
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lambda_common import contract, intra, lockstep


def _samples():
    """One default and, where it matters, filled messages of every contract type."""
    from sensor_msgs.msg import FluidPressure, JointState

    out = {}
    for topic in contract.TOPICS.values():
        cls = contract.msg_class(topic)
        out.setdefault(cls, [cls()])
    applied = JointState(name=["electric_motor"], effort=[0.25])  # empty position/velocity: rclpy's size is wrong
    applied.header.stamp.sec, applied.header.frame_id = 3, "ab"
    full = JointState(name=list(contract.JOINT_NAMES), position=[0.0] * 3, velocity=[1.0, 2.0, math.nan])
    full.effort = [1.0, -2.0, math.inf]
    out[JointState] += [applied, full]
    out[FluidPressure].append(FluidPressure(fluid_pressure=1.5e5, variance=9e4))
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name="plant_sim: lockstep", message="µ waits")
    status.values = [KeyValue(key="t_sim", value="1.250")]  # level is a ``byte`` field: bytes in rclpy
    out[DiagnosticArray].append(DiagnosticArray(status=[status, DiagnosticStatus(level=DiagnosticStatus.OK)]))
    return out


class _Graph:
    """Two nodes on one context with a bus, spun by :func:`lambda_common.intra.spin` in a thread."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.bus = intra.enable(self.ctx)
        self.a = rclpy.create_node("intra_a", context=self.ctx)
        self.b = rclpy.create_node("intra_b", context=self.ctx)
        for n in (self.a, self.b):
            lockstep.quiet_qos_events(n)  # joins the bus, as every graph node does
        self.ex = EventsExecutor(context=self.ctx)
        self.ex.add_node(self.a)
        self.ex.add_node(self.b)
        self.stop = threading.Event()
        self.th = threading.Thread(target=intra.spin, args=(self.ex, self.bus, self.stop), daemon=True)
        self.th.start()

    def call(self, fn):
        """Run ``fn`` on the spinning thread (a timer callback) and wait for it."""
        done = threading.Event()
        box = {}

        def once():
            tmr.cancel()
            try:
                box["v"] = fn()
            finally:
                done.set()

        tmr = self.a.create_timer(0.001, once)
        assert done.wait(10.0)
        self.a.destroy_timer(tmr)
        return box.get("v")

    def close(self):
        self.stop.set()
        self.th.join(5.0)
        self.ex.shutdown()
        self.a.destroy_node()
        self.b.destroy_node()
        self.ctx.try_shutdown()


def _wait(pred, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


@pytest.fixture
def graph(ros_domain_id):
    g = _Graph(ros_domain_id)
    yield g
    g.close()


def test_local_readers_get_every_message_once_in_order_through_the_bus(graph):
    from std_msgs.msg import Float64

    typed, raw = [], []
    graph.b.create_subscription(Float64, "/intra/x", typed.append, 10)
    graph.b.create_subscription(Float64, "/intra/x", raw.append, 10, raw=True)
    pub = graph.a.create_publisher(Float64, "/intra/x", 10)
    msg = Float64()

    def burst():
        for k in range(200):  # one message object, refilled: each reader must get its own copy
            msg.data = float(k)
            pub.publish(msg)

    before = graph.bus.delivered
    graph.call(burst)
    assert _wait(lambda: len(typed) == 200 and len(raw) == 200)
    time.sleep(0.2)  # nothing more arrives (no DDS duplicate)
    assert [m.data for m in typed] == [float(k) for k in range(200)]
    assert len({id(m) for m in typed}) == 200 and typed[0] is not msg
    from rclpy.serialization import deserialize_message

    assert [deserialize_message(r, Float64).data for r in raw] == [float(k) for k in range(200)]
    assert graph.bus.delivered - before == 200


def test_a_reader_outside_the_process_switches_the_topic_to_dds_without_duplicates(graph, ros_domain_id):
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64

    local = []
    graph.b.create_subscription(Float64, "/intra/y", local.append, 50)
    pub = graph.a.create_publisher(Float64, "/intra/y", 50)
    other = rclpy.Context()
    rclpy.init(context=other, domain_id=ros_domain_id, signal_handler_options=SignalHandlerOptions.NO)
    remote_node = rclpy.create_node("intra_remote", context=other)
    remote = []
    remote_node.create_subscription(Float64, "/intra/y", remote.append, 50)
    try:
        assert _wait(lambda: pub.get_subscription_count() == 2)
        time.sleep(intra.Bus.GRAPH_REFRESH_S + 0.05)  # the bus reads the count again
        via_dds = graph.bus.via_dds
        graph.call(lambda: [pub.publish(Float64(data=float(k))) for k in range(20)])
        from rclpy.executors import SingleThreadedExecutor

        remote_ex = SingleThreadedExecutor(context=other)
        remote_ex.add_node(remote_node)
        end = time.monotonic() + 10.0
        while len(remote) < 20 and time.monotonic() < end:
            remote_ex.spin_once(timeout_sec=0.05)
        remote_ex.shutdown()
        assert _wait(lambda: len(local) == 20)
        time.sleep(0.2)
        assert [m.data for m in local] == [float(k) for k in range(20)]  # once each, through DDS
        assert [m.data for m in remote] == [float(k) for k in range(20)]
        assert graph.bus.via_dds - via_dds == 20
    finally:
        remote_node.destroy_node()
        other.try_shutdown()


def test_transient_local_topics_and_other_threads_use_dds(graph):
    from std_msgs.msg import String

    latched = contract.qos_profile(contract.WATERBRAKE_PROFILE_STATUS)
    got, late = [], []
    graph.b.create_subscription(String, "/intra/status", got.append, latched)
    pub = graph.a.create_publisher(String, "/intra/status", latched)
    delivered = graph.bus.delivered
    graph.call(lambda: pub.publish(String(data="s1")))
    assert _wait(lambda: [m.data for m in got] == ["s1"])
    graph.b.create_subscription(String, "/intra/status", late.append, latched)  # a late joiner gets it from DDS
    assert _wait(lambda: [m.data for m in late] == ["s1"])
    assert graph.bus.delivered == delivered  # not through the bus
    # a volatile topic published from this (not the spinning) thread: DDS, delivered once
    from std_msgs.msg import Float64

    vals = []
    graph.b.create_subscription(Float64, "/intra/z", vals.append, 10)
    p2 = graph.a.create_publisher(Float64, "/intra/z", 10)
    assert _wait(lambda: p2.get_subscription_count() == 1)
    via = graph.bus.via_dds
    p2.publish(Float64(data=7.0))
    assert _wait(lambda: [m.data for m in vals] == [7.0])
    assert graph.bus.via_dds - via == 1 and graph.bus.delivered == delivered


def test_serialised_bytes_are_what_dds_gives_a_raw_subscription(graph):
    """Every contract type (and a JointState with empty sequences, where rclpy's serialize_message
    appends uninitialised bytes): intra.serialize == the bytes a raw DDS subscription receives."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    samples = _samples()
    got: dict[str, list] = {}
    pubs = {}
    for cls in samples:
        topic = f"/intra/ser_{cls.__name__}"
        graph.b.create_subscription(cls, topic, lambda d, t=topic: got.setdefault(t, []).append(d), 10, raw=True)
        pubs[cls] = topic
    # the publishers on a context without a bus: DDS serialises what the raw subscriptions get
    other = rclpy.Context()
    rclpy.init(context=other, domain_id=graph.ctx.get_domain_id(), signal_handler_options=SignalHandlerOptions.NO)
    src = rclpy.create_node("intra_src", context=other)
    try:
        real = {cls: src.create_publisher(cls, topic, 10) for cls, topic in pubs.items()}
        assert _wait(lambda: all(p.get_subscription_count() >= 1 for p in real.values()))
        for cls, msgs in samples.items():
            for m in msgs:
                real[cls].publish(m)
        assert _wait(lambda: all(len(got.get(pubs[c], [])) == len(m) for c, m in samples.items()))
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.ROS2_JAZZY)
        for cls, msgs in samples.items():
            for m, raw in zip(msgs, got[pubs[cls]], strict=True):
                mine = intra.serialize(m)
                assert mine == bytes(raw), cls.__name__
                name = f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
                store.deserialize_cdr(mine, name)  # rosbags reads it (no trailing bytes)
    finally:
        src.destroy_node()
        other.try_shutdown()


def test_copies_are_independent_of_the_original():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import JointState

    js = JointState(name=["a"], velocity=[1.0])
    js.header.stamp.sec = 5
    c = intra.copy_message(js)
    c.velocity[0], c.header.stamp.sec = 9.0, 7
    c.name.append("b")
    assert (list(js.velocity), js.header.stamp.sec, js.name) == ([1.0], 5, ["a"])
    arr = DiagnosticArray(status=[DiagnosticStatus(name="x", values=[KeyValue(key="k", value="v")])])
    d = intra.copy_message(arr)
    d.status[0].values[0].value = "w"
    assert arr.status[0].values[0].value == "v" and d.status[0].name == "x"


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True, width=64))
def test_float64_fast_path_equals_rclpy_serialisation(x):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    assert intra.serialize(Float64(data=x)) == serialize_message(Float64(data=x))
    assert intra.copy_message(Float64(data=x)).data == x or math.isnan(x)


def test_a_message_the_bus_cannot_serialise_goes_through_dds(graph, monkeypatch):
    from std_msgs.msg import Float64

    def broken(_msg):
        raise TypeError("no serialiser")

    monkeypatch.setitem(intra._SERIALIZERS, Float64, broken)
    raw = []
    graph.b.create_subscription(Float64, "/intra/w", raw.append, 10, raw=True)
    pub = graph.a.create_publisher(Float64, "/intra/w", 10)
    assert _wait(lambda: pub.get_subscription_count() == 1)
    delivered, via = graph.bus.delivered, graph.bus.via_dds
    graph.call(lambda: pub.publish(Float64(data=3.0)))
    assert _wait(lambda: len(raw) == 1)
    time.sleep(0.1)
    assert len(raw) == 1 and graph.bus.delivered == delivered and graph.bus.via_dds == via + 1


def test_a_publication_flood_between_nodes_does_not_starve_their_timers(graph):
    """Two subscriptions that answer each other without end: the executor still runs a timer (e.g.
    a node's input watchdog) between bounded drains."""
    from std_msgs.msg import Float64

    ping = graph.a.create_publisher(Float64, "/intra/ping", 10)
    pong = graph.b.create_publisher(Float64, "/intra/pong", 10)
    graph.b.create_subscription(Float64, "/intra/ping", lambda m: pong.publish(m), 10)
    graph.a.create_subscription(Float64, "/intra/pong", lambda m: ping.publish(m), 10)
    ticks = []
    from rclpy.clock import Clock, ClockType

    graph.b.create_timer(0.01, lambda: ticks.append(1), clock=Clock(clock_type=ClockType.STEADY_TIME))
    before = graph.bus.delivered
    graph.call(lambda: ping.publish(Float64(data=1.0)))
    assert _wait(lambda: len(ticks) >= 10)  # the watchdog kept its period while the flood ran
    assert graph.bus.delivered - before > 2 * intra.Bus.DRAIN_LIMIT  # the flood did run, in-process
