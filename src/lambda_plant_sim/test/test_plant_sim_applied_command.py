"""The plant_sim node's applied EM command (``/sim/em/command_applied``): value and stamp of each step.

A command published between two steps takes effect at the next step; the applied-command topic
carries the value the plant held in each step, stamped with the simulated time that step began.
In lock-step the stamps are exact, and the recorded EM torque is the zero-order-hold response of
Eq. 3.48 to that signal to float precision -- the property the identification of G_elm needs.
"""

import numpy as np
import pytest
import scipy.signal as sig
from rclpy.parameter import Parameter

from lambda_common import contract as c
from lambda_plant_sim.plant_sim_node import PlantSimNode

EQ_3_48 = ([1485.7, 7345.2], [1.0, 3.1475, 6.6877, 3.0062])  # command [V] -> EM torque [N*m]
APPLIED = c.SIM_EM_COMMAND_APPLIED


def _node(ros, **params):
    over = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(PlantSimNode(context=ros.context, parameter_overrides=over))


def _sink(ros, topics):
    node = ros.node("applied_sink")
    got = {t.name: [] for t in topics}
    for t in topics:
        node.create_subscription(c.msg_class(t), t.name, got[t.name].append, c.qos_profile(t))
    return got


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _em_response(segments):
    """EM torque of Eq. 3.48 at the end of each (t_start, t_end, cmd) segment, from rest, input held."""
    a, b, cc, d = sig.tf2ss(*EQ_3_48)
    x = np.zeros(a.shape[0])
    out = []
    for t0, t1, u in segments:
        ad, bd, *_ = sig.cont2discrete((a, b, cc, d), t1 - t0, method="zoh")
        x = ad @ x + bd[:, 0] * u
        out.append(float((cc @ x)[0]))
    return np.array(out)


def test_applied_command_is_stamped_with_the_simulated_time_it_took_effect(ros):
    got = _sink(ros, [APPLIED, c.JOINT_STATES])
    node = _node(ros, lockstep=True, noise=False, initial_cmd_v=0.0)
    assert node.plant.params.em.num == pytest.approx(EQ_3_48[0]) and node.plant.params.em.den == pytest.approx(
        EQ_3_48[1]
    )
    pub = ros.node("cmd_pub").create_publisher(
        c.msg_class(c.EM_COMMAND), c.EM_COMMAND.name, c.qos_profile(c.EM_COMMAND)
    )
    assert ros.wait_for(
        lambda: (
            pub.get_subscription_count() > 0
            and node.count_subscribers(APPLIED.name) > 0
            and node.count_subscribers(c.JOINT_STATES.name) > 0
        ),
        10.0,
    )
    em = node.plant.params.em
    # (command published before the steps, expected applied value, steps of one period, periods per step)
    plan = [(None, 0.0, 5, 1), (0.03, 0.03, 7, 1), (5.0, em.cmd_max, 3, 1), (0.01, 0.01, 1, 4), (-0.02, -0.02, 3, 1)]
    changes_ns, expected = [], []
    for cmd, value, n_steps, periods in plan:
        if cmd is not None:
            pub.publish(c.msg_class(c.EM_COMMAND)(data=cmd))
            assert ros.wait_for(lambda v=value: node.plant.inputs["cmd_V"] == v, 5.0)
            changes_ns.append(int(round(node.plant.time * 1e9)))  # the plant's input changes here
        for _ in range(n_steps):
            t0 = node.plant.time
            assert node.advance(periods)
            expected.append((t0, node.plant.time, value))
    n = len(expected)
    assert ros.wait_for(lambda: len(got[APPLIED.name]) == n and len(got[c.JOINT_STATES.name]) == n, 5.0)
    msgs = got[APPLIED.name]
    stamps = [_ns(m.header.stamp) for m in msgs]
    values = [m.effort[0] for m in msgs]
    assert all(list(m.name) == [c.JOINT_ELECTRIC_MOTOR] and len(m.effort) == 1 for m in msgs)
    assert list(msgs[0].position) == [] and list(msgs[0].velocity) == []
    # stamps: the simulated start of every step, exactly (10 ms periods, one 40 ms step)
    assert stamps == [int(round(t0 * 1e9)) for t0, _, _ in expected]
    assert stamps[:6] == [0, 10_000_000, 20_000_000, 30_000_000, 40_000_000, 50_000_000]
    assert values == [v for _, _, v in expected]  # clamped (5 V -> cmd_max) as the plant held it
    # the applied value changes exactly at the simulated times at which the plant's input changed
    change_stamps = [s for k, s in enumerate(stamps) if k and values[k] != values[k - 1]]
    assert change_stamps == changes_ns
    # the recorded EM torque (noise off) is the ZOH response of Eq. 3.48 to the applied signal
    m_em = np.array([m.effort[1] for m in got[c.JOINT_STATES.name]])
    js_ns = [_ns(m.header.stamp) for m in got[c.JOINT_STATES.name]]
    assert js_ns == [int(round(t1 * 1e9)) for _, t1, _ in expected]  # the output at the end of each step
    segs = [(s * 1e-9, t1, v) for s, (_, t1, _), v in zip(stamps, expected, values, strict=True)]
    aligned = np.max(np.abs(_em_response(segs) - m_em))
    # the same signal taken one period later (where a receive-time log may put it)
    late = [(t0, t1, values[k - 1] if k else values[0]) for k, (t0, t1, _) in enumerate(segs)]
    shifted = np.max(np.abs(_em_response(late) - m_em))
    print(f"\nEM torque vs ZOH response of Eq. 3.48: {aligned:.2e} N*m aligned, {shifted:.3f} N*m one period late")
    assert aligned < 1e-6 * np.max(np.abs(m_em))
    assert shifted > 1e4 * aligned


def _timed_sink(ros):
    """Applied commands as (stamp, receive time, value) [ns, ns, V] and the joint-state stamps [ns]."""
    sink = ros.node("applied_sink")
    applied, outputs = [], []

    def on_applied(m):
        applied.append((_ns(m.header.stamp), sink.get_clock().now().nanoseconds, m.effort[0]))

    sink.create_subscription(c.msg_class(APPLIED), APPLIED.name, on_applied, c.qos_profile(APPLIED))
    sink.create_subscription(
        c.msg_class(c.JOINT_STATES),
        c.JOINT_STATES.name,
        lambda m: outputs.append(_ns(m.header.stamp)),
        c.qos_profile(c.JOINT_STATES),
    )
    return applied, outputs


def test_applied_command_in_real_time_mode(ros):
    applied, _ = _timed_sink(ros)
    _node(ros, publish_rate_hz=50.0, noise=False)
    assert ros.wait_for(lambda: len(applied) >= 10, 10.0)
    rt = list(applied)
    assert all(b[0] > a[0] for a, b in zip(rt, rt[1:], strict=False))
    # the node clock at publication minus the step (>= one 20 ms period): received after that
    assert all(recv - stamp >= 20_000_000 for stamp, recv, _ in rt)
    assert all(v == 0.0 for _, _, v in rt)


def test_applied_command_in_accelerated_mode(ros):
    applied, outputs = _timed_sink(ros)
    _node(ros, publish_rate_hz=50.0, accelerated=True, rate_factor=5.0, noise=False)
    assert ros.wait_for(lambda: len(applied) >= 20, 10.0)
    acc = [a[0] for a in applied]  # in publication order (reliable, one publisher)
    assert ros.wait_for(lambda: all(a + 20_000_000 in set(outputs) for a in acc), 5.0)
    # simulated time: consecutive 20 ms step starts (from the first one matched), each the stamp of the
    # output of the step before
    assert acc[0] % 20_000_000 == 0 and {b - a for a, b in zip(acc, acc[1:], strict=False)} == {20_000_000}


def test_applied_command_follows_can_command_frames(ros):
    from can_gateway.gateway import GatewayConfig, GatewayCore, bus_config

    chan = f"plant_applied_can_{ros.domain_id}"
    clock = {"t": 100.0}
    gw = GatewayCore(GatewayConfig(bus=bus_config("virtual", chan, 250000)), clock=lambda: clock["t"])
    gw.start(thread=False)
    got = _sink(ros, [APPLIED])
    try:
        node = _node(ros, lockstep=True, noise=False, interface="can", **{"can.channel": chan})
        assert ros.wait_for(lambda: node.count_subscribers(APPLIED.name) > 0, 10.0)
        assert node.advance(3)  # one 30 ms step at 0 V
        gw.set_command("cmd", 0.041, now=clock["t"])
        gw.service(now=clock["t"])
        assert node.advance(1)  # the frame is applied at the start of this step (t = 30 ms)
        assert node.advance(1)
        assert ros.wait_for(lambda: len(got[APPLIED.name]) == 3, 5.0)
        msgs = got[APPLIED.name]
        assert [_ns(m.header.stamp) for m in msgs] == [0, 30_000_000, 40_000_000]
        assert msgs[0].effort[0] == 0.0
        assert msgs[1].effort[0] == msgs[2].effort[0] == node.plant.inputs["cmd_V"]
        assert msgs[1].effort[0] == pytest.approx(0.041, abs=1e-5)  # the DBC's resolution
    finally:
        gw.stop(send_zero=False)
