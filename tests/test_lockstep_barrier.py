"""The lock-step barrier in a graph (lambda_common.lockstep): timers held until their inputs are taken.

A source at stage 1 publishes f(t) from a timer on simulated time, after a random delay (as a
loaded machine would); a consumer at stage 2 republishes, from its own timer on simulated time,
the latest value it has.  Free-running, the consumer often sends the previous period's value; in
lock-step it must send f(t_k) at every period k, and the plant simulator may only advance once
both have finished.  The nodes spin on a multi-threaded executor (concurrent callbacks).
"""

import random
import time

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from lambda_common import contract as c
from lambda_common.lockstep import Participant
from lambda_plant_sim.plant_sim_node import PlantSimNode

F64 = c.msg_class(c.EM_COMMAND)
SRC, OUT = c.WATERBRAKE_TORQUE_SETPOINT, c.LAMBDA_REFERENCE  # any two contract Float64 topics
N = 60


def f(t_ns: int) -> float:
    return 300.0 + (t_ns // 10_000_000) % 17


class Source(Node):
    def __init__(self, **kw):
        super().__init__("jitter_source", **kw)
        self.lockstep = Participant(self, stage=1, enabled=True)
        self.pub = self.create_publisher(F64, SRC.name, c.qos_profile(SRC))
        self.create_timer(0.01, self.tick)
        self.rng = random.Random(3)

    def tick(self):
        time.sleep(self.rng.uniform(0.0, 0.004))  # late, by a random amount
        self.pub.publish(F64(data=f(self.get_clock().now().nanoseconds)))


class Consumer(Node):
    def __init__(self, **kw):
        super().__init__("consumer", **kw)
        self.lockstep = Participant(self, stage=2, enabled=True)
        self.latest = None
        self.sent = []
        self.create_subscription(F64, SRC.name, self.on_value, c.qos_profile(SRC))
        self.pub = self.create_publisher(F64, OUT.name, c.qos_profile(OUT))
        self.create_timer(0.01, self.tick)

    def on_value(self, msg):
        self.latest = msg.data

    def tick(self):
        t = self.get_clock().now().nanoseconds
        self.sent.append((t, self.latest))
        if self.latest is not None:
            self.pub.publish(F64(data=self.latest))


def _sim(name):
    return [Parameter("use_sim_time", value=True), Parameter("lockstep", value=True)]


def _lockstep_plant(ros, participants, *extra):
    """A noise-free plant simulator coordinating ``participants`` in lock-step."""
    over = [Parameter("lockstep", value=True), Parameter("noise", value=False)]
    over += [Parameter("lockstep_participants", value=list(participants)), *extra]
    return ros.add(PlantSimNode(context=ros.context, parameter_overrides=over))


@pytest.mark.parametrize("run", range(2))
def test_every_period_sees_exactly_the_inputs_of_its_step(ros, run):
    plant = _lockstep_plant(ros, ["jitter_source", "consumer"])
    src = ros.add(Source(context=ros.context, parameter_overrides=_sim("jitter_source")))
    con = ros.add(Consumer(context=ros.context, parameter_overrides=_sim("consumer")))
    assert plant.wait_participants(30.0), plant.barrier.missing()
    for k in range(1, N + 1):
        assert plant.advance(1)
        assert plant.wait_step(10.0), f"period {k}: {plant.barrier.missing()}"
    # the consumer's timer at t_k ran after the source's of t_k (stage order) and saw its value
    ticks = [(t, v) for t, v in con.sent if t > 0]
    assert [t for t, _ in ticks] == [k * 10_000_000 for k in range(1, N + 1)]
    assert all(v == f(t) for t, v in ticks), [(t, v, f(t)) for t, v in ticks if v != f(t)][:5]
    # the plant took both participants' acknowledgements of every period, nothing more
    assert plant.plant.time == pytest.approx(N * 0.01, abs=1e-9)
    assert src.lockstep.book.done == con.lockstep.book.done == N * 10_000_000


def test_a_participant_that_stops_is_named_in_the_simulators_error(ros):
    """A period that waits longer than lockstep_timeout_s is an ERROR naming what it waits for."""
    from lambda_common.diagnostics import ERROR

    plant = _lockstep_plant(ros, ["consumer"], Parameter("lockstep_timeout_s", value=0.5))
    src = ros.add(Source(context=ros.context, parameter_overrides=_sim("jitter_source")))  # not expected
    con = ros.add(Consumer(context=ros.context, parameter_overrides=_sim("consumer")))
    assert plant.wait_participants(30.0), plant.barrier.missing()
    assert plant.advance(1) and plant.wait_step(10.0)
    ros.executor.remove_node(con)  # the consumer stops working
    assert plant.advance(1)
    assert not plant.wait_step(1.0)
    assert ros.wait_for(lambda: (plant.diagnostics.get("lockstep") or (0,))[0] == ERROR, 10.0)
    text = plant.diagnostics.get("lockstep")[1]
    assert "consumer: acknowledgement of t = 0.020 s" in text, text
    assert src.lockstep.enabled  # a node outside the expected set does not hold the barrier
