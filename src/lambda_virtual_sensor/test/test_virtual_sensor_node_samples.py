"""Sample trigger: several joint states per cycle (identical and microsecond-apart stamps) -> one estimate per cycle."""

from __future__ import annotations

import threading

import pytest
from rclpy.parameter import Parameter

from lambda_common import contract
from lambda_common.diagnostics import ERROR
from lambda_virtual_sensor.virtual_sensor_node import VirtualSensorNode

T0 = 1000.0  # [s] first cycle's stamp
DT = 0.01  # [s] cycle
OFFSETS = (0.0, 0.0, 1e-6, 3e-6)  # [s] stamps of the joint states of one cycle relative to its first
N_CYCLES = 10


def _values(k: int, j: int) -> dict[str, float]:
    """Joint values of cycle k, joint-state message j (each message of a cycle differs)."""
    return {"N_e": 167.55 + 0.02 * k + 0.5 * j, "T_e": 300.0 + 1.0 * k + 3.0 * j, "N_tc": 3149.0 + 2.0 * k + 7.0 * j}


def _inputs(k: int) -> tuple[float, float]:
    """p_im [Pa] and T_im [degC] of cycle k."""
    return 145100.0 + 50.0 * k, 33.5 + 0.01 * k


def _stamp(t: float):
    from builtin_interfaces.msg import Time

    sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


class _Feed:
    def __init__(self, ros, node):
        self.ros, self.node = ros, node
        src = ros.node(f"vs_samples_src_{id(node)}")
        self.JS = contract.msg_class(contract.JOINT_STATES)
        self.FP = contract.msg_class(contract.INTAKE_PRESSURE)
        self.TM = contract.msg_class(contract.INTAKE_TEMPERATURE)
        q = contract.qos_profile
        self.pub_js = src.create_publisher(self.JS, contract.JOINT_STATES.name, q(contract.JOINT_STATES))
        self.pub_p = src.create_publisher(self.FP, contract.INTAKE_PRESSURE.name, q(contract.INTAKE_PRESSURE))
        self.pub_t = src.create_publisher(self.TM, contract.INTAKE_TEMPERATURE.name, q(contract.INTAKE_TEMPERATURE))
        self.lam, self.errors = [], []
        self.lock = threading.Lock()

        def on_lam(m):
            with self.lock:
                self.lam.append(m.data)

        def on_diag(msg):
            for st in msg.status:
                level = st.level[0] if isinstance(st.level, bytes) else st.level
                if st.name == "virtual_sensor: estimate" and level == ERROR:
                    self.errors.append(st.message)

        src.create_subscription(contract.msg_class(contract.LAMBDA_VIRTUAL), contract.LAMBDA_VIRTUAL.name, on_lam, 50)
        src.create_subscription(contract.msg_class(contract.DIAGNOSTICS), contract.DIAGNOSTICS.name, on_diag, 50)
        assert ros.wait_for(
            lambda: (
                all(p.get_subscription_count() >= 1 for p in (self.pub_js, self.pub_p, self.pub_t))
                and src.count_publishers(contract.LAMBDA_VIRTUAL.name) >= 1
                and src.count_publishers(contract.DIAGNOSTICS.name) >= 1
            ),
            15.0,
        )

    def joint(self, t, v):
        js = self.JS()
        js.header.stamp = _stamp(t)
        js.name = [contract.JOINT_ENGINE, contract.JOINT_TURBOCHARGER]
        js.velocity = [v["N_e"], v["N_tc"]]
        js.effort = [v["T_e"], 0.0]
        n = self.node.received[contract.JOINT_STATES.name]
        self.pub_js.publish(js)
        # wait until it is in: the test fixes the arrival order across topics
        assert self.ros.wait_for(lambda: self.node.received[contract.JOINT_STATES.name] > n, 5.0)

    def pressure_temperature(self, t, p_im, T_im_C):
        p, tm = self.FP(), self.TM()
        p.header.stamp = tm.header.stamp = _stamp(t)
        p.fluid_pressure, tm.temperature = p_im, T_im_C
        n_p = self.node.received[contract.INTAKE_PRESSURE.name]
        n_t = self.node.received[contract.INTAKE_TEMPERATURE.name]
        self.pub_t.publish(tm)
        assert self.ros.wait_for(lambda: self.node.received[contract.INTAKE_TEMPERATURE.name] > n_t, 5.0)
        self.pub_p.publish(p)
        assert self.ros.wait_for(lambda: self.node.received[contract.INTAKE_PRESSURE.name] > n_p, 5.0)


def _reference(values_of_cycle):
    """The estimator fed directly with one sample per cycle (the cycle's first stamp)."""
    from lambda_model.parameters import load_parameters
    from lambda_virtual_sensor.config import EstimatorConfig
    from lambda_virtual_sensor.four_input import FourInputEstimator

    est = FourInputEstimator(load_parameters(None), EstimatorConfig())
    out = []
    for k in range(N_CYCLES):
        v = values_of_cycle(k)
        p_im, T_im_C = _inputs(k)
        e = est.update(T0 + k * DT, v["N_e"], v["N_tc"], p_im, v["T_e"], T_im_C + 273.15)
        assert e.valid, e.reason
        out.append(e.lambda_)
    return out


@pytest.mark.parametrize("pressure_first", [False, True], ids=["joints_then_pressure", "pressure_after_first_joint"])
def test_several_joint_states_per_cycle_give_one_estimate_per_cycle(ros, pressure_first):
    node = ros.add(VirtualSensorNode(context=ros.context))
    feed = _Feed(ros, node)
    for k in range(N_CYCLES):
        t = T0 + k * DT
        p_im, T_im_C = _inputs(k)
        for j, off in enumerate(OFFSETS):
            feed.joint(t + off, _values(k, j))
            if pressure_first and j == 0:
                feed.pressure_temperature(t, p_im, T_im_C)
        if not pressure_first:
            feed.pressure_temperature(t, p_im, T_im_C)
        assert ros.wait_for(lambda n=k + 1: len(feed.lam) >= n, 5.0), f"no estimate for cycle {k}"
    ros.wait_for(lambda: False, 0.2)  # deliveries in flight (none expected)
    extra = len(OFFSETS) - 1
    assert len(feed.lam) == N_CYCLES == node.published  # one estimate per cycle, not one per joint state
    assert feed.errors == []  # never an ERROR (no out-of-order estimator call for the identical stamps)
    js = node.joint_samples
    if pressure_first:
        # the cycle was estimated when its pressure came: its later joint states are dropped (counted)
        assert (js["merged"], js["dropped"]) == (0, extra * N_CYCLES)
        ref = _reference(lambda k: _values(k, 0))
    else:
        # pending until the pressure came: merged, the latest values win
        assert (js["merged"], js["dropped"]) == (extra * N_CYCLES, 0)
        ref = _reference(lambda k: _values(k, extra))
    assert feed.lam == pytest.approx(ref, rel=1e-12)  # the stamped inputs decide, value for value
    level, _msg, values = node.diagnostics.get("joint_samples")
    assert values["merged"] == str(js["merged"]) and values["dropped"] == str(js["dropped"])
    assert values["received"] == str(len(OFFSETS) * N_CYCLES)


def test_min_sample_interval_is_validated(ros):
    node = ros.add(VirtualSensorNode(context=ros.context))
    for bad in (-0.001, 1.5, float("nan")):
        res = node.set_parameters([Parameter("min_sample_interval_s", value=bad)])[0]
        assert not res.successful and "min_sample_interval_s" in res.reason
    assert node.get_parameter("min_sample_interval_s").value == 0.0025
    assert node.set_parameters([Parameter("min_sample_interval_s", value=0.0)])[0].successful


def test_without_waiting_a_joint_sample_is_estimated_at_once_with_the_last_pressure(ros):
    # the bench (behind the gateway the pressure frame is slower than the engine frame): one estimate
    # per joint sample as it arrives, using the latest pressure stamped not after it
    node = ros.add(
        VirtualSensorNode(context=ros.context, parameter_overrides=[Parameter("wait_for_pressure", value=False)])
    )
    feed = _Feed(ros, node)
    p_im, T_im_C = _inputs(0)
    feed.pressure_temperature(T0, p_im, T_im_C)  # one pressure sample, then joint samples only
    for k in range(N_CYCLES):
        feed.joint(T0 + k * DT, _values(k, 0))
        assert ros.wait_for(lambda n=k + 1: len(feed.lam) >= n, 5.0), f"cycle {k} waited for a pressure sample"
    assert feed.errors == [] and node.published == N_CYCLES

    from lambda_model.parameters import load_parameters
    from lambda_virtual_sensor.config import EstimatorConfig
    from lambda_virtual_sensor.four_input import FourInputEstimator

    est = FourInputEstimator(load_parameters(None), EstimatorConfig())
    ref = []
    for k in range(N_CYCLES):
        v = _values(k, 0)
        ref.append(est.update(T0 + k * DT, v["N_e"], v["N_tc"], p_im, v["T_e"], T_im_C + 273.15).lambda_)
    assert feed.lam == pytest.approx(ref, rel=1e-12)  # held pressure of cycle 0 throughout
    res = node.set_parameters([Parameter("wait_for_pressure", value="no")])[0]
    assert not res.successful and node.get_parameter("wait_for_pressure").value is False  # rclpy: BOOL only
