"""The bridge when simulated time goes backwards (plant simulator restarted, bag looped).

Contract: a backward /clock jump is a WARN naming it; a running profile starts again from its
beginning (``autostart``) with the set-points of a bridge started at the jump, or goes back to idle
(no ``autostart``); a paused profile stays paused at its profile time and an abort ramp goes on
(its clock never runs backwards).
"""

from __future__ import annotations

import json
import threading

import pytest
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from lambda_common import contract
from lambda_common.diagnostics import WARN
from waterbrake_bridge.waterbrake_bridge_node import WaterbrakeBridgeNode

DT = 0.02  # [s] set-point period (publish_rate_hz 50)
RAMP = (
    "speed_rpm: 1600\nsegments:\n  - {type: ramp, from: 300, to: 500, duration: 4}\n"
    "  - {type: step, torque: 500, dwell: 1}\n"
)
STEPS = (
    "speed_rpm: 1600\nsegments:\n  - {type: step, torque: 300, dwell: 1}\n  - {type: step, torque: 400, dwell: 10}\n"
)


@pytest.fixture
def ros(ros_single):
    """Single-threaded (lock-step: each clock step waits for the set-point)."""
    return ros_single


def _bridge(ros, profile, name=None, **params):
    values = {"profile_file": str(profile), "use_sim_time": True, "publish_rate_hz": 1.0 / DT, **params}
    args = [] if name is None else ["--ros-args", "-r", f"__node:={name}"]
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    return ros.add(WaterbrakeBridgeNode(context=ros.context, parameter_overrides=overrides, cli_args=args))


class _Probe:
    def __init__(self, ros):
        self.ros = ros
        n = ros.node("bridge_time_jump_probe")
        self.n = n
        self.pub_clock = n.create_publisher(
            contract.msg_class(contract.CLOCK), contract.CLOCK.name, contract.qos_profile(contract.CLOCK)
        )
        self.lock = threading.Lock()
        self.sps: list[float] = []
        self.status: list[dict] = []
        self.diag: list[tuple[int, str]] = []
        sp = contract.WATERBRAKE_TORQUE_SETPOINT
        n.create_subscription(contract.msg_class(sp), sp.name, self._on_sp, 100)
        st = contract.WATERBRAKE_PROFILE_STATUS
        n.create_subscription(contract.msg_class(st), st.name, self._on_status, contract.qos_profile(st))
        dg = contract.DIAGNOSTICS
        n.create_subscription(contract.msg_class(dg), dg.name, self._on_diag, contract.qos_profile(dg))
        self.node = None
        self.t = 0.0

    def _on_sp(self, m):
        with self.lock:
            self.sps.append(m.data)

    def _on_status(self, m):
        with self.lock:
            self.status.append(json.loads(m.data))

    def _on_diag(self, msg):
        with self.lock:
            self.diag += [(s.level[0], s.message) for s in msg.status if s.name.startswith("waterbrake_bridge: time")]

    def attach(self, node, n_nodes=1):
        self.node = node
        sp = contract.WATERBRAKE_TORQUE_SETPOINT.name
        assert self.ros.wait_for(
            lambda: (
                self.pub_clock.get_subscription_count() >= n_nodes
                and self.n.count_publishers(sp) >= n_nodes
                and self.n.count_publishers(contract.DIAGNOSTICS.name) >= n_nodes
                and self.n.count_publishers(contract.WATERBRAKE_PROFILE_STATUS.name) >= n_nodes
            ),
            15.0,
        )

    def clock(self, t):
        self.t = t
        msg = contract.msg_class(contract.CLOCK)()
        ns = round(t * 1e9)
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        for _ in range(50):
            self.pub_clock.publish(msg)
            if self.ros.wait_for(lambda: self.node.get_clock().now().nanoseconds == ns, 0.1):
                return
        raise AssertionError(f"the node's clock did not reach {t} s")

    def step(self, expect_setpoint=True):
        """One set-point period of simulated time; returns its set-point (None if none is expected)."""
        before = len(self.sps)
        self.clock(round(self.t + DT, 9))
        if not expect_setpoint:
            return None
        assert self.ros.wait_for(lambda: len(self.sps) > before, 5.0), f"no set-point at t = {self.t}"
        with self.lock:
            assert len(self.sps) == before + 1
            return self.sps[-1]

    def call(self, service):
        cli = self.n.create_client(Trigger, f"/waterbrake_bridge/{service}")
        assert cli.wait_for_service(timeout_sec=5.0)
        fut = cli.call_async(Trigger.Request())
        assert self.ros.wait_for(fut.done, 5.0)
        return fut.result()

    def warned(self, text):
        with self.lock:
            return any(lvl == WARN and text in m for lvl, m in self.diag)


def test_running_profile_restarts_with_the_simulator_like_a_fresh_bridge(ros, tmp_path):
    prof = tmp_path / "ramp.yaml"
    prof.write_text(RAMP)
    node = _bridge(ros, prof, autostart=True)
    probe = _Probe(ros)
    probe.attach(node)
    run1 = [probe.step() for _ in range(100)]  # to 2.0 s: 300 -> 400 N*m along the ramp
    assert run1[-1] == pytest.approx(400.0, abs=1e-9)

    probe.clock(0.0)  # the simulator restarted
    want = "simulated time went back from 2.000 s to 0.000 s: profile ramp restarted from its beginning"
    assert ros.wait_for(lambda: probe.warned(want), 5.0), probe.diag
    assert ros.wait_for(lambda: any(s["state"] == "running" and s["t"] == 0.0 for s in probe.status[-3:]), 5.0)
    run2 = [probe.step() for _ in range(60)]
    # the profile's closed form on the new time base: 300 + 50 N*m/s * t
    assert run2 == pytest.approx([300.0 + 50.0 * DT * (k + 1) for k in range(60)], rel=1e-12)
    print(f"\n{node.diagnostics.get('time')[1]}")

    ros.executor.remove_node(node)  # a bridge started at the jump, fed the same clock
    fresh = _bridge(ros, prof, name="waterbrake_bridge_fresh", autostart=True)
    probe.attach(fresh, n_nodes=2)
    probe.t = 0.0
    reference = [probe.step() for _ in range(60)]
    assert run2 == pytest.approx(reference, rel=1e-12)  # profile clock offset: equal to rounding


def test_paused_stays_paused_abort_ramp_goes_on_idle_without_autostart(ros, tmp_path):
    prof = tmp_path / "steps.yaml"
    prof.write_text(STEPS)
    node = _bridge(ros, prof, autostart=True, abort_rate=1000.0)
    probe = _Probe(ros)
    probe.attach(node)
    for _ in range(75):  # 1.5 s: at 400 N*m
        probe.step()
    assert probe.call("pause").success
    probe.clock(0.5)
    assert ros.wait_for(
        lambda: probe.warned("went back from 1.500 s to 0.500 s: profile steps stays paused at t = 1.50"), 5.0
    )
    held = [probe.step() for _ in range(5)]
    assert held == [400.0] * 5
    res = probe.call("start")
    assert res.success and "resumed at t = 1.50" in res.message  # profile time continued through the jump
    # abort: 400 -> 0 N*m at 1000 N*m/s (20 periods); halfway, time goes back again: the ramp goes on
    assert probe.call("abort").success
    ramp = [probe.step() for _ in range(10)]
    assert ramp[-1] == pytest.approx(200.0, abs=20.0 + 1e-9)
    probe.clock(0.1)
    assert ros.wait_for(lambda: probe.warned("profile steps aborted: the ramp to 0 N*m goes on"), 5.0)
    ramp += [probe.step() for _ in range(12)]
    assert ramp[-1] == 0.0 and all(b <= a for a, b in zip(ramp, ramp[1:], strict=False))
    assert node.time_jumps == 2

    # without autostart a running profile goes back to idle: nothing published until ~/start
    node.set_parameters([Parameter("autostart", value=False)])
    assert probe.call("start").success
    probe.step()
    n = len(probe.sps)
    probe.clock(0.0)
    assert ros.wait_for(lambda: probe.warned("profile steps back to idle, start it with ~/start"), 5.0)
    for _ in range(5):
        probe.step(expect_setpoint=False)
    ros.wait_for(lambda: len(probe.sps) > n, 0.2)  # deliveries in flight (none expected)
    assert len(probe.sps) == n and node.runner.state == "idle"


def test_finished_profile_runs_again_when_the_simulator_restarts(ros, tmp_path):
    # Experiment run to its end, then the simulator is started again: with autostart the profile
    # runs again from its beginning, on the new time base
    prof = tmp_path / "short.yaml"
    prof.write_text("speed_rpm: 1600\nsegments:\n  - {type: ramp, from: 300, to: 350, duration: 0.5}\n")
    node = _bridge(ros, prof, autostart=True)
    probe = _Probe(ros)
    probe.attach(node)
    for _ in range(40):  # 0.8 s: the 0.5 s ramp is over
        probe.clock(round(probe.t + DT, 9))
    assert ros.wait_for(lambda: node.runner.state == "finished", 5.0)
    probe.clock(0.0)
    want = "simulated time went back from 0.800 s to 0.000 s: profile short restarted from its beginning (was finished"
    assert ros.wait_for(lambda: probe.warned(want), 5.0), probe.diag
    assert node.runner.state == "running"
    again = [probe.step() for _ in range(10)]
    assert again == pytest.approx([300.0 + 100.0 * DT * (k + 1) for k in range(10)], rel=1e-12)  # 50 N*m / 0.5 s
