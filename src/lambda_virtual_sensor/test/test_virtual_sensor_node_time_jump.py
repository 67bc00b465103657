"""Time going backwards: /clock jumps back (simulator restart, bag loop) and input stamps that go back.

Contract: a backward jump resets the estimation (WARN in the ``time`` diagnostic naming the jump),
the outputs resume with the first sample on the new time base, and they equal those of a fresh
node fed the same post-jump inputs -- no estimate mixes the two time bases; a small backward step
of a stamp stays an out-of-order ERROR (no reset).
"""

from __future__ import annotations

import threading

import pytest
from rclpy.parameter import Parameter

from lambda_common import contract
from lambda_common.diagnostics import ERROR, WARN
from lambda_virtual_sensor.virtual_sensor_node import SOURCE_RESTART_S, VirtualSensorNode

DT = 0.01  # [s] cycle
N = 8  # cycles per run
T_RUN1 = 5.0  # [s] first run's first stamp; the restarted run starts at the clock's 0
T_RUN2 = 0.01


def _run1(k: int) -> tuple[dict[str, float], float, float]:
    """Joint values, p_im [Pa], T_im [degC] of cycle k of the first run (300 N*m, accelerating)."""
    joint = {"N_e": 167.55 + 0.05 * k, "T_e": 300.0 + 2.0 * k, "N_tc": 3149.0 + 3.0 * k}
    return joint, 145100.0 + 60.0 * k, 33.5 + 0.01 * k


def _run2(k: int) -> tuple[dict[str, float], float, float]:
    """Cycle k after the restart: another operating point (500 N*m)."""
    joint = {"N_e": 167.0 - 0.03 * k, "T_e": 500.0 - 1.0 * k, "N_tc": 4200.0 + 1.5 * k}
    return joint, 185000.0 + 40.0 * k, 38.0 + 0.01 * k


def _stamp(t: float):
    from builtin_interfaces.msg import Time

    sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


@pytest.fixture
def ros(ros_single):
    """Single-threaded (lock-step feeding, many callbacks)."""
    return ros_single


class _Feed:
    """Publishes /clock and the inputs one message at a time (each waits until the node has it)."""

    def __init__(self, ros):
        self.ros = ros
        src = ros.node("vs_time_jump_src")
        self.src = src
        q = contract.qos_profile
        self.JS = contract.msg_class(contract.JOINT_STATES)
        self.FP = contract.msg_class(contract.INTAKE_PRESSURE)
        self.TM = contract.msg_class(contract.INTAKE_TEMPERATURE)
        self.CK = contract.msg_class(contract.CLOCK)
        self.pub_js = src.create_publisher(self.JS, contract.JOINT_STATES.name, q(contract.JOINT_STATES))
        self.pub_p = src.create_publisher(self.FP, contract.INTAKE_PRESSURE.name, q(contract.INTAKE_PRESSURE))
        self.pub_t = src.create_publisher(self.TM, contract.INTAKE_TEMPERATURE.name, q(contract.INTAKE_TEMPERATURE))
        self.pub_clock = src.create_publisher(self.CK, contract.CLOCK.name, q(contract.CLOCK))
        self.lock = threading.Lock()
        self.lam: list[float] = []
        self.diag: list[tuple[str, int, str]] = []  # (component, level, message)

        def on_lam(m):
            with self.lock:
                self.lam.append(m.data)

        def on_diag(msg):
            with self.lock:
                for st in msg.status:
                    if st.name.startswith("virtual_sensor: "):
                        level = st.level[0] if isinstance(st.level, bytes) else st.level
                        self.diag.append((st.name.split(": ", 1)[1], level, st.message))

        src.create_subscription(contract.msg_class(contract.LAMBDA_VIRTUAL), contract.LAMBDA_VIRTUAL.name, on_lam, 50)
        src.create_subscription(contract.msg_class(contract.DIAGNOSTICS), contract.DIAGNOSTICS.name, on_diag, 50)
        self.node = None

    def attach(self, node, n_nodes: int = 1) -> None:
        """Feed ``node`` (the ``n_nodes``-th virtual sensor on the graph) once everything is matched."""
        self.node = node
        assert self.ros.wait_for(
            lambda: (
                all(p.get_subscription_count() >= n_nodes for p in (self.pub_js, self.pub_p, self.pub_t))
                and (not node.get_parameter("use_sim_time").value or self.pub_clock.get_subscription_count() >= n_nodes)
                and self.src.count_publishers(contract.LAMBDA_VIRTUAL.name) >= n_nodes
                and self.src.count_publishers(contract.DIAGNOSTICS.name) >= n_nodes
            ),
            15.0,
        )

    def clock(self, t: float) -> None:
        """Set the simulated time (best-effort /clock: published again until the node has it)."""
        msg = self.CK(clock=_stamp(t))
        target = _stamp(t).sec * 1_000_000_000 + _stamp(t).nanosec
        for _ in range(50):
            self.pub_clock.publish(msg)
            if self.ros.wait_for(lambda: self.node.get_clock().now().nanoseconds == target, 0.1):
                return
        raise AssertionError(f"the node's clock did not reach {t} s")

    def _wait_handled(self, topic, publish):
        n = self.node.received[topic.name]
        publish()
        assert self.ros.wait_for(lambda: self.node.received[topic.name] > n, 5.0), f"{topic.name} not handled"

    def joint(self, t: float, v: dict[str, float]) -> None:
        js = self.JS()
        js.header.stamp = _stamp(t)
        js.name = [contract.JOINT_ENGINE, contract.JOINT_TURBOCHARGER]
        js.velocity = [v["N_e"], v["N_tc"]]
        js.effort = [v["T_e"], 0.0]
        self._wait_handled(contract.JOINT_STATES, lambda: self.pub_js.publish(js))

    def pressure_temperature(self, t: float, p_im: float, T_im_C: float) -> None:
        p, tm = self.FP(), self.TM()
        p.header.stamp = tm.header.stamp = _stamp(t)
        p.fluid_pressure, tm.temperature = p_im, T_im_C
        self._wait_handled(contract.INTAKE_TEMPERATURE, lambda: self.pub_t.publish(tm))
        self._wait_handled(contract.INTAKE_PRESSURE, lambda: self.pub_p.publish(p))

    def cycle(self, t: float, values, clock: bool = True) -> float:
        """One test-bed cycle stamped t (clock first, as the plant simulator does); returns its estimate."""
        if clock:
            self.clock(t)
        n = len(self.lam)
        joint, p_im, T_im_C = values
        self.joint(t, joint)
        self.pressure_temperature(t, p_im, T_im_C)
        assert self.ros.wait_for(lambda: len(self.lam) > n, 5.0), f"no estimate for the sample at {t} s"
        with self.lock:
            assert len(self.lam) == n + 1
            return self.lam[-1]

    def messages(self, component: str, level: int) -> list[str]:
        with self.lock:
            return [m for c, lvl, m in self.diag if c == component and lvl == level]


def _fresh_node_outputs(ros, feed) -> list[float]:
    """A freshly started node fed the restarted run (clock at 0, then the same cycles)."""
    fresh = ros.add(
        VirtualSensorNode(
            context=ros.context,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
            cli_args=["--ros-args", "-r", "__node:=virtual_sensor_fresh"],
        )
    )
    feed.attach(fresh, n_nodes=2)
    feed.clock(0.0)
    return [feed.cycle(T_RUN2 + k * DT, _run2(k)) for k in range(N)]


@pytest.mark.parametrize("order", ["clock_first", "samples_first"])
def test_clock_jump_back_resets_the_estimator_and_resumes_on_the_new_stamps(ros, order):
    # the simulator restarts: /clock goes back from 5.07 s to 0 and the stamps start again.
    # clock_first: the /clock jump is seen first (and a leftover sample of the old run arrives after it);
    # samples_first: the restarted simulator's first samples arrive before its /clock
    node = ros.add(VirtualSensorNode(context=ros.context, parameter_overrides=[Parameter("use_sim_time", value=True)]))
    feed = _Feed(ros)
    feed.attach(node)
    for k in range(N):
        feed.cycle(T_RUN1 + k * DT, _run1(k))
    t_last = T_RUN1 + (N - 1) * DT
    assert node.time_base == {"jumps": 0, "resets": 0, "leftovers_dropped": 0}

    post = []
    if order == "clock_first":
        feed.clock(0.0)
        want = f"simulated time went back from {t_last:.3f} s to 0.000 s: estimator reset"
        assert ros.wait_for(lambda: want in feed.messages("time", WARN), 5.0), feed.diag
        # a leftover of the old run still queued (its next cycle) is dropped, not estimated
        n = len(feed.lam)
        joint, p_im, T_im_C = _run1(N)
        feed.joint(t_last + DT, joint)
        feed.pressure_temperature(t_last + DT, p_im, T_im_C)
        assert node.time_base == {"jumps": 1, "resets": 1, "leftovers_dropped": 3}
        assert len(feed.lam) == n and node.published == N
    else:
        post.append(feed.cycle(T_RUN2, _run2(0), clock=False))  # stamps 5.07 s -> 0.01 s: the source restarted
        want = f"{contract.JOINT_STATES.name} stamps went back from {t_last:.3f} s to {T_RUN2:.3f} s"
        assert ros.wait_for(lambda: any(m.startswith(want) for m in feed.messages("time", WARN)), 5.0), feed.diag
        feed.clock(0.0)  # then its /clock: the state is on the new base already, no second reset
        assert ros.wait_for(lambda: node.time_base["jumps"] == 1, 5.0)
        assert node.time_base["resets"] == 1
        assert ros.wait_for(
            lambda: any("already reset when the input stamps went back" in m for m in feed.messages("time", WARN)), 5.0
        ), feed.diag
    for k in range(len(post), N):
        post.append(feed.cycle(T_RUN2 + k * DT, _run2(k)))  # every post-jump sample gives an estimate
    assert node.published == 2 * N and node.time_base["resets"] == 1
    assert feed.messages("estimate", ERROR) == []  # never an out-of-order ERROR across the jump
    level, message, values = node.diagnostics.get("time")
    assert level == WARN and values["resets"] == "1"
    print(f"\n[{order}] {message}; first estimates after the restart: {[round(x, 4) for x in post[:3]]}")

    ros.executor.remove_node(node)  # the restarted node stops; a fresh one gets the same post-jump inputs
    with feed.lock:
        feed.diag.clear()
    fresh = _fresh_node_outputs(ros, feed)
    assert post == pytest.approx(fresh, rel=1e-12, abs=0.0)  # the reset was complete
    assert post[0] != pytest.approx(_continued_without_reset(), rel=1e-6)


def _continued_without_reset() -> float:
    """The estimate a node that kept the first run's state would give for the first restarted sample
    if it were moved onto the new stamps (its filters carry the 300 N*m run): it must not be seen."""
    from lambda_model.parameters import load_parameters
    from lambda_virtual_sensor.config import EstimatorConfig
    from lambda_virtual_sensor.four_input import FourInputEstimator

    est = FourInputEstimator(load_parameters(None), EstimatorConfig())
    for k in range(N):
        joint, p_im, T_im_C = _run1(k)
        est.update(k * DT - N * DT, joint["N_e"], joint["N_tc"], p_im, joint["T_e"], T_im_C + 273.15)
    joint, p_im, T_im_C = _run2(0)
    return est.update(T_RUN2, joint["N_e"], joint["N_tc"], p_im, joint["T_e"], T_im_C + 273.15).lambda_


def test_stamps_back_by_more_than_the_restart_threshold_reset_smaller_steps_are_out_of_order(ros):
    # wall-clock node, stamped inputs: no /clock jump to tell, the stamps alone
    from lambda_model.parameters import load_parameters
    from lambda_virtual_sensor.config import EstimatorConfig
    from lambda_virtual_sensor.four_input import FourInputEstimator

    node = ros.add(VirtualSensorNode(context=ros.context))
    feed = _Feed(ros)
    feed.attach(node)
    t0 = 1000.0
    for k in range(N):
        feed.cycle(t0 + k * DT, _run1(k), clock=False)
    t_last = t0 + (N - 1) * DT
    # a step back smaller than the threshold: out-of-order ERROR, rejected, no reset
    joint, p_im, T_im_C = _run1(N)
    t_small = t_last - 0.5 * SOURCE_RESTART_S
    feed.joint(t_small, joint)
    feed.pressure_temperature(t_small, p_im, T_im_C)
    assert ros.wait_for(lambda: any("out-of-order" in m for m in feed.messages("estimate", ERROR)), 5.0)
    assert node.published == N and node.time_base["resets"] == 0
    # more than the threshold back: the source restarted -> reset, WARN, estimates resume at once
    t1 = t_last - 2.0 * SOURCE_RESTART_S - 100.0
    post = [feed.cycle(t1 + k * DT, _run2(k), clock=False) for k in range(N)]
    want = f"{contract.JOINT_STATES.name} stamps went back from {t_last:.3f} s to {t1:.3f} s"
    assert ros.wait_for(lambda: any(m.startswith(want) for m in feed.messages("time", WARN)), 5.0), feed.diag
    assert node.time_base["resets"] == 1 and node.published == 2 * N
    # equal to a fresh estimator (what a fresh node computes, value for value) fed the restarted run
    est = FourInputEstimator(load_parameters(None), EstimatorConfig())
    ref = []
    for k in range(N):
        joint, p_im, T_im_C = _run2(k)
        ref.append(est.update(t1 + k * DT, joint["N_e"], joint["N_tc"], p_im, joint["T_e"], T_im_C + 273.15).lambda_)
    assert post == pytest.approx(ref, rel=1e-12, abs=0.0)
