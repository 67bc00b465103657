"""A lock-step step that waits long enough for the simulator to repeat ``/clock``: nothing changes.

While a step waits more than 0.2 s of wall time the plant simulator publishes ``/clock`` and its
announcement again (``PlantSimNode._on_housekeeping``: a best-effort ``/clock`` may be lost).
Whether that happens depends on the machine's load -- the first step of a run (first calls of
the estimator, the controller ...) often takes that long on a loaded machine -- so nothing that
follows from the repeat may show in a run's data or its bag.  Before this was fixed it showed
in the bags of both graphs, and in the composed graph (one thread, in-process delivery:
:mod:`lambda_common.intra`) in what the nodes computed too:

* the recorder wrote the repeated ``/clock`` sample as a second ``/clock`` message (logged with
  the step it arrived in), so the bag of a run with a slow step had one message more than the
  same run's bag without (``test_composed_graph_gives_the_figures_of_separate_processes`` failed
  on loaded machines: on CI about one run in six);
* composed, the repeated sample's event, queued behind the step's timer dispatches and taken
  once the next step's ``/clock`` had replaced it (depth 1), made rclpy's EventsExecutor dispatch
  a 10 ms timer on simulated time twice at the next step and skip the one after (two
  ``UpdateTimers`` queued before the dispatch, each enqueuing a ``DispatchTimer``; each
  ``rcl_timer_call`` moves the timer one period on): the controller computed twice at 20 ms and
  not at 30 ms.

The first test makes a participant's callback of the second step sleep 0.3 s, so the simulator
repeats that step's ``/clock`` (forced: the bag must still hold exactly one ``/clock`` per step,
at that step's time, and every period of the participant's timer must run once; whether the
repeat's event also lands behind the timer's dispatch depends on the order rclpy queues them).
The last test forces rclpy's double dispatch itself, without the simulator.
"""

import struct
import threading
import time

from rclpy.node import Node
from rclpy.parameter import Parameter

from lambda_common import contract as c
from lambda_common import intra
from lambda_common.lockstep import Participant

STEP_NS = 10_000_000
N = 10  # steps of the run (end_time_s = N * 10 ms)
SLOW_S = 0.3  # wall time of the slow callback: more than the simulator's 0.2 s before it repeats /clock
SLOW_STEP = 2  # the step whose callback is slow (advanced by the last acknowledgement of the one before)
F64 = c.msg_class(c.LAMBDA_REFERENCE)


class Ticker(Node):
    """A stage-1 participant: a 10 ms timer on simulated time publishes the time of each call."""

    def __init__(self, **kwargs):
        super().__init__("ticker", **kwargs)
        self.lockstep = Participant(self, stage=1)
        self.ticks: list[int] = []
        self.joints = 0
        self.slowed = False
        self.pub = self.create_publisher(F64, c.LAMBDA_REFERENCE.name, c.qos_profile(c.LAMBDA_REFERENCE))
        js = c.JOINT_STATES
        self.create_subscription(c.msg_class(js), js.name, self._on_joints, c.qos_profile(js))
        self.create_timer(STEP_NS * 1e-9, self._tick)

    def _on_joints(self, _msg) -> None:
        self.joints += 1
        if self.joints == SLOW_STEP:  # that step's plant outputs: in-process, before its /clock is taken
            self.slowed = True
            time.sleep(SLOW_S)

    def _tick(self) -> None:
        t = self.get_clock().now().nanoseconds
        self.ticks.append(t)
        self.pub.publish(F64(data=float(t)))


def _run(tmp_path, domain_id):
    """Run plant, ticker and recorder composed in lock-step for N steps; return (ticker, clocks published, bag)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from lambda_experiments.recorder_node import RecorderNode
    from lambda_plant_sim.plant_sim_node import PlantSimNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    bus = intra.enable(ctx)
    sim = [Parameter("use_sim_time", value=True), Parameter("lockstep", value=True)]
    topics = [c.CLOCK.name, c.JOINT_STATES.name, c.LAMBDA_REFERENCE.name]
    bag_dir = tmp_path / "bag"
    recorder = RecorderNode(
        context=ctx,
        parameter_overrides=[*sim, Parameter("output_dir", value=str(bag_dir)), Parameter("topics", value=topics)],
    )
    ticker = Ticker(context=ctx, parameter_overrides=sim)
    plant = PlantSimNode(
        context=ctx,
        parameter_overrides=[
            Parameter("accelerated", value=True),
            Parameter("rate_factor", value=100.0),
            Parameter("noise", value=False),
            Parameter("wait_for_subscribers", value=0),
            Parameter("lockstep_participants", value=["recorder", "ticker"]),
            Parameter("end_time_s", value=N * STEP_NS * 1e-9),
        ],
    )
    published = []
    send_clock = plant._out.publish_clock

    def publish_clock(t_ns):
        published.append(int(t_ns))
        send_clock(t_ns)

    plant._out.publish_clock = publish_clock
    ex = EventsExecutor(context=ctx)
    for node in (recorder, ticker, plant):
        ex.add_node(node)
    stop = threading.Event()
    th = threading.Thread(target=intra.spin, args=(ex, bus, stop), daemon=True)
    th.start()
    try:
        deadline = time.monotonic() + 60.0
        while not (plant.diagnostics.get("lockstep") or (0, ""))[1].startswith("run complete"):
            assert time.monotonic() < deadline, plant.barrier.missing()
            time.sleep(0.01)
    finally:
        stop.set()
        th.join(5.0)
        for node in (plant, ticker, recorder):  # the recorder last: it closes the bag
            node.destroy_node()
        ex.shutdown()
        ctx.try_shutdown()
    assert not recorder.finalise_error
    return ticker, published, bag_dir


def test_a_slow_step_changes_neither_the_timers_nor_the_bag(tmp_path, ros_domain_id):
    from lambda_experiments import bag_reader

    ticker, published, bag_dir = _run(tmp_path, ros_domain_id)
    steps = [k * STEP_NS for k in range(1, N + 1)]
    # the interleaving was forced: the simulator repeated /clock while the first step waited
    assert ticker.slowed and len(published) > N and sorted(set(published)) == steps, published
    # every period of the participant's timer ran once, at its time
    assert [t for t in ticker.ticks if t > 0] == steps
    by_topic: dict[str, list] = {}
    for m in bag_reader.iter_messages(bag_dir):
        by_topic.setdefault(m.topic, []).append(m)
    # one /clock per step, logged at the time it carries
    clocks = [(m.timestamp_ns, struct.unpack_from("<iI", bytes(m.data), 4)) for m in by_topic[c.CLOCK.name]]
    assert [(t, s * 1_000_000_000 + ns) for t, (s, ns) in clocks] == [(t, t) for t in steps]
    # the participant's output of each step, logged with that step
    ref = by_topic[c.LAMBDA_REFERENCE.name]
    assert [m.timestamp_ns for m in ref] == steps
    assert [struct.unpack_from("<d", bytes(m.data), 4)[0] for m in ref] == [float(t) for t in steps]
    assert sorted(m.timestamp_ns for m in by_topic[c.JOINT_STATES.name]) == steps


def test_the_recorders_step_clock_is_the_bytes_dds_delivers():
    """The ``/clock`` message the lock-step recorder writes for a step is the CDR of ``rosgraph_msgs/Clock``."""
    from rosgraph_msgs.msg import Clock

    from lambda_experiments.recorder_core import step_clock_cdr

    for t_ns in (10_000_000, 6_010_000_000, 86_400 * 1_000_000_000 + 1):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        assert step_clock_cdr(t_ns) == intra.serialize(msg), t_ns


def test_a_timer_rclpy_dispatches_twice_at_one_time_still_runs_once_per_period(ros_domain_id):
    """rclpy's EventsExecutor dispatching a participant's timer twice at one clock time changes nothing.

    Forced without the simulator: a stand-in coordinator announces each step and publishes its
    ``/clock`` as soon as the participant acknowledged the one before (in the acknowledgement's
    call, as the composed graph's simulator does).  At 20 ms a chain of two messages makes a
    repeated ``/clock`` sample's event land behind the timer's dispatch; the participant's
    acknowledgement of 20 ms publishes the 30 ms ``/clock``, which that event then takes (depth 1),
    and the executor dispatches the 10 ms timer twice at 30 ms (each call moving the rcl timer one
    period on: without the participant's guard nothing ran at 40 ms).
    """
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from lambda_common.lockstep import encode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id, signal_handler_options=SignalHandlerOptions.NO)
    source = rclpy.create_node("clock_source", context=ctx)
    node = rclpy.create_node("stepper", context=ctx, parameter_overrides=[Parameter("use_sim_time", value=True)])
    barrier = Participant(node, stage=1, enabled=True)
    clock_pub = source.create_publisher(Clock, c.CLOCK.name, c.qos_profile(c.CLOCK))
    poke_pub = source.create_publisher(String, "/poke", 10)
    calls, dispatches = [], []
    end = threading.Event()

    def send_clock(t_ns):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        clock_pub.publish(msg)

    def announce(t_ns):  # what the simulator does for a step: its /clock, then its acknowledgement
        send_clock(t_ns)
        if t_ns == 2 * STEP_NS:
            poke_pub.publish(String(data="1"))  # taken after the /clock above: the timer's dispatch is queued
        barrier._on_ack_msg(String(data=encode("plant_sim", 0, t_ns, {})))

    def on_poke(msg):
        if msg.data == "1":
            poke_pub.publish(String(data="2"))  # taken after the timer's dispatch was queued
        else:
            send_clock(2 * STEP_NS)  # the repeat: its event lands behind the timer's dispatch

    source.create_subscription(String, "/poke", on_poke, 10)
    acknowledge = barrier._publish

    def acknowledged(t_ns, **extra):
        acknowledge(t_ns, **extra)
        if t_ns >= 5 * STEP_NS:
            end.set()
        elif t_ns > 0:
            announce(t_ns + STEP_NS)  # every participant done: the next step, in this call

    barrier._publish = acknowledged
    tmr = node.create_timer(STEP_NS * 1e-9, lambda: calls.append(node.get_clock().now().nanoseconds))
    gated = tmr.callback

    def dispatched():
        dispatches.append(node.get_clock().now().nanoseconds)
        gated()

    tmr.callback = dispatched
    barrier._on_ack_msg(String(data=encode("plant_sim", 0, -1, {}, e=["stepper"])))  # the coordinator's hello
    ex = EventsExecutor(context=ctx)
    ex.add_node(source)
    ex.add_node(node)
    start = source.create_timer(0.05, lambda: (start.cancel(), announce(STEP_NS)))
    try:
        deadline = time.monotonic() + 10.0
        while not end.is_set() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown()
        node.destroy_node()
        source.destroy_node()
        ctx.try_shutdown()
    steps = [k * STEP_NS for k in range(1, 6)]
    # the forced case happened: rclpy dispatched the timer twice at 30 ms and not at 40 ms
    assert sorted(dispatches).count(3 * STEP_NS) == 2 and 4 * STEP_NS not in dispatches, dispatches
    assert calls == steps  # the participant ran its timer once per period, each at its time
    assert barrier.redispatched == 1
