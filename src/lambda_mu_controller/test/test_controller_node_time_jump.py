"""Controller node when simulated time goes backwards (plant simulator restarted, bag looped).

Contract: a backward /clock jump publishes the safe 0 V at once and a WARN naming the jump; control
resumes on the new time base after the recovery hold, and the commands from then on equal those of
a freshly activated node fed the same post-jump feedback and reference (the reset is complete:
controller state, rate limiter, hold and stale-input timing).
"""

from __future__ import annotations

import pathlib
import threading

import pytest
from rclpy.parameter import Parameter

from lambda_common import contract
from lambda_common.diagnostics import ERROR, OK, WARN
from lambda_mu_controller.controller_params import read_params_file
from lambda_mu_controller.mu_controller_node import MuControllerNode

CONFIG = pathlib.Path(__file__).resolve().parents[1] / "config"
DT = 0.01  # [s] controller period of the example design
HOLD = 0.3  # [s] recovery hold
N_RUN1 = 100  # periods before the jump
N_RUN2 = round(HOLD / DT) + 40  # periods after it


@pytest.fixture
def ros(ros_single):
    """Single-threaded: each sim-time step waits for the node's command."""
    return ros_single


def _params() -> dict:
    values = read_params_file(CONFIG / "controller_example.yaml")
    values.update(
        {
            "recovery_hold_s": HOLD,
            "stale_timeout_s": 0.05,
            "command.rate_limit_v_per_s": 1.0,
            "scaling.output": 5.0,
            "reference.source": "topic",
            "autostart": True,
            "use_sim_time": True,
        }
    )
    return values


def _controller(ros, name: str | None = None) -> MuControllerNode:
    args = [] if name is None else ["--ros-args", "-r", f"__node:={name}"]
    overrides = [Parameter(k, value=v) for k, v in _params().items()]
    return ros.add(MuControllerNode(context=ros.context, parameter_overrides=overrides, cli_args=args))


def _lam(k: int) -> float:
    """Feedback lambda of period k after the restart (a slow drift: the controller's state matters)."""
    return 1.2 + 0.002 * k


class _Probe:
    """Drives /clock, feedback and reference; records commands and the ``time`` diagnostic."""

    def __init__(self, ros):
        self.ros = ros
        n = ros.node("controller_time_jump_probe")
        self.n = n
        self.pub_clock = n.create_publisher(
            contract.msg_class(contract.CLOCK), contract.CLOCK.name, contract.qos_profile(contract.CLOCK)
        )
        self.pub_fb = n.create_publisher(
            contract.msg_class(contract.LAMBDA_VIRTUAL),
            contract.LAMBDA_VIRTUAL.name,
            contract.qos_profile(contract.LAMBDA_VIRTUAL),
        )
        self.pub_ref = n.create_publisher(
            contract.msg_class(contract.LAMBDA_REFERENCE),
            contract.LAMBDA_REFERENCE.name,
            contract.qos_profile(contract.LAMBDA_REFERENCE),
        )
        self.lock = threading.Lock()
        self.cmds: list[float] = []
        self.diag: list[tuple[str, int, str]] = []
        n.create_subscription(
            contract.msg_class(contract.EM_COMMAND),
            contract.EM_COMMAND.name,
            self._on_cmd,
            contract.qos_profile(contract.EM_COMMAND),
        )
        n.create_subscription(
            contract.msg_class(contract.DIAGNOSTICS),
            contract.DIAGNOSTICS.name,
            self._on_diag,
            contract.qos_profile(contract.DIAGNOSTICS),
        )
        self.node = None
        self.t = 0.0

    def _on_cmd(self, msg):
        with self.lock:
            self.cmds.append(msg.data)

    def _on_diag(self, msg):
        with self.lock:
            for st in msg.status:
                if st.name.startswith("mu_controller: "):
                    self.diag.append((st.name.split(": ", 1)[1], st.level[0], st.message))

    def attach(self, node, n_nodes: int = 1) -> None:
        self.node = node
        assert self.ros.wait_for(
            lambda: (
                self.pub_clock.get_subscription_count() >= n_nodes
                and self.pub_fb.get_subscription_count() >= n_nodes
                and self.pub_ref.get_subscription_count() >= n_nodes
                and self.n.count_publishers(contract.EM_COMMAND.name) >= n_nodes
                and self.n.count_publishers(contract.DIAGNOSTICS.name) >= n_nodes
            ),
            15.0,
        )

    def clock(self, t: float) -> None:
        """Set the simulated time (best-effort /clock: again until the node has it)."""
        self.t = t
        msg = contract.msg_class(contract.CLOCK)()
        ns = round(t * 1e9)
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        for _ in range(50):
            self.pub_clock.publish(msg)
            if self.ros.wait_for(lambda: self.node.get_clock().now().nanoseconds == ns, 0.1):
                return
        raise AssertionError(f"the node's clock did not reach {t} s")

    def step(self, lam: float, lam_ref: float = 1.5) -> float:
        """Feedback and reference, then one period of simulated time; returns that period's command."""
        before = len(self.cmds)
        self.pub_fb.publish(contract.msg_class(contract.LAMBDA_VIRTUAL)(data=float(lam)))
        self.pub_ref.publish(contract.msg_class(contract.LAMBDA_REFERENCE)(data=float(lam_ref)))
        self.clock(round(self.t + DT, 9))
        assert self.ros.wait_for(lambda: len(self.cmds) > before, 5.0), f"no command at t = {self.t}"
        with self.lock:
            assert len(self.cmds) == before + 1
            return self.cmds[-1]

    def messages(self, component: str, level: int) -> list[str]:
        with self.lock:
            return [m for c, lvl, m in self.diag if c == component and lvl == level]


def test_clock_jump_back_restarts_the_controller_like_an_activation(ros):
    node = _controller(ros)
    probe = _Probe(ros)
    probe.attach(node)
    probe.clock(1.0)
    run1 = [probe.step(1.2) for _ in range(N_RUN1)]
    assert run1[-1] > 0.02  # controlling: e = 0.3 raised the command
    t_jump = probe.t

    n = len(probe.cmds)
    probe.clock(0.0)  # the simulator restarted
    want = f"simulated time went back from {t_jump:.3f} s to 0.000 s: controller reset, command 0 V"
    assert ros.wait_for(lambda: any(m.startswith(want) for m in probe.messages("time", WARN)), 5.0), probe.diag
    assert ros.wait_for(lambda: len(probe.cmds) > n, 5.0) and probe.cmds[n] == 0.0  # at once, no ramp
    with probe.lock:
        probe.diag.clear()
    run2 = [probe.step(_lam(k)) for k in range(N_RUN2)]
    # nothing but 0 V through the hold on the new time base, then control resumes (bounded)
    first = next(i for i, c in enumerate(run2) if c != 0.0)
    assert round(HOLD / DT) - 1 <= first <= round(HOLD / DT) + 2, first
    assert max(run2[first:]) > 1e-3 and len(set(run2[first:])) > 30  # controlling again (e > 0: raising)
    assert not any("stale" in m for m in probe.messages("controller", ERROR))  # no age across the jump
    assert node.core.status.level == OK and node.time_jumps == 1 and node.missed_periods == 0
    print(f"\n{node.diagnostics.get('time')[1]}; control resumed {first} periods after the jump")

    ros.executor.remove_node(node)  # the restarted node stops; a freshly activated one gets the same inputs
    fresh = _controller(ros, "mu_controller_fresh")
    probe.attach(fresh, n_nodes=2)
    probe.clock(0.0)
    reference = [probe.step(_lam(k)) for k in range(N_RUN2)]
    assert run2 == reference  # exactly: state, rate limiter and hold restarted completely
    assert fresh.time_jumps == 0


def test_time_warning_clears_after_the_warn_time_and_an_unconfigured_node_stays_up(ros):
    from lambda_common.time_jump import TIME_WARN_S

    overrides = [Parameter("use_sim_time", value=True)]
    node = ros.add(MuControllerNode(context=ros.context, parameter_overrides=overrides))  # unconfigured
    probe = _Probe(ros)
    assert ros.wait_for(lambda: probe.pub_clock.get_subscription_count() >= 1, 15.0)
    probe.node = node
    probe.clock(3.0)
    probe.clock(1.0)
    level, message, values = node.diagnostics.get("time")
    assert (
        level == WARN and message == "simulated time went back from 3.000 s to 1.000 s: nothing to reset (unconfigured)"
    )
    probe.clock(1.0 + TIME_WARN_S + 1.5)  # the 1 s report timer runs on the node clock
    assert ros.wait_for(lambda: node.diagnostics.get("time")[0] == OK, 5.0)
    assert node.diagnostics.get("time")[1].endswith(message) and values["jumps"] == "1"
