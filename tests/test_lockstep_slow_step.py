"""A participant's timer that rclpy's EventsExecutor dispatches twice at one clock time runs once per period.

The composed graph's repeated ``/clock`` (the simulator's nudge while a step waits) could make the
EventsExecutor dispatch a 10 ms timer on simulated time twice at one step and skip the next one
(two ``UpdateTimers`` queued before the dispatch, each enqueuing a ``DispatchTimer``; each
``rcl_timer_call`` moves the timer one period on).  The test forces it without the simulator.
"""

import threading
import time

from rclpy.parameter import Parameter

from lambda_common import contract as c
from lambda_common.lockstep import Participant

STEP_NS = 10_000_000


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
