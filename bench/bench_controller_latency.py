"""Latency of the μ-controller node: feedback message -> command message, through real DDS.

A probe node publishes λ feedback at the controller rate and records every EM command. The
controller runs a pure-gain state space (D = 1, reference 1.5) so each command *identifies the
feedback sample it was computed from*: feedback k carries λ = 1.5 − (k mod 2000)·1e-4, the
command is (k mod 2000)·1e-4 V. Latency = receive time of the command − send time of the
feedback it used (both taken in the probe process on CLOCK_MONOTONIC). The controller is
timer-driven, so the figure includes the wait for the next period (uniform in [0, T]) plus
executor and DDS delays both ways; that is the delay a plant sees.

Missed periods: command inter-arrival gaps longer than 1.5 periods (counted as round(gap/T) − 1),
and the node's own count (its timer, from the controller diagnostics).

Modes: ``inproc`` (controller and probe in this process, each on its own single-threaded
executor thread, messages through DDS) and ``twoproc`` (``mu_controller`` started as a separate
process with ``--ros-args --params-file``). Uses a coordinated ROS domain (domain_coordinator).

Usage::

    . env.sh && python bench/bench_controller_latency.py [--duration 60] [--rates 100 1000]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

MOD = 2000
QUANT = 1e-4
LAMBDA_REF = 1.5


def _params(rate_hz: float) -> dict:
    period = 1.0 / rate_hz
    return {
        "controller_type": "state_space",
        "ss.nx": 1,
        "ss.A": [0.0],
        "ss.B": [0.0],
        "ss.C": [0.0],
        "ss.D": [1.0],
        "ss.dt": period,
        "period_s": period,
        "command.min_v": -0.25,
        "command.max_v": 0.25,
        "command.rate_limit_v_per_s": 1e6,
        "anti_windup": "none",
        "reference.source": "constant",
        "reference.value": LAMBDA_REF,
        "stale_timeout_s": 1.0,
        "recovery_hold_s": 0.0,
        "autostart": True,
    }


class Probe:
    """Publishes coded feedback at the controller rate; records commands and node diagnostics."""

    def __init__(self, context, rate_hz: float):
        from rclpy.node import Node

        from lambda_common import contract as c

        self.node = Node("latency_probe", context=context)
        self.period = 1.0 / rate_hz
        self.sent = np.zeros(MOD, dtype=np.int64)  # send time of the latest feedback with that code
        self.k = 0
        self.lat_ns: list[int] = []
        self.recv_ns: list[int] = []
        self.node_missed: int | None = None
        self.recording = False
        self._fb_msg = c.msg_class(c.LAMBDA_VIRTUAL)
        self._pub = self.node.create_publisher(
            self._fb_msg, c.LAMBDA_VIRTUAL.name, c.qos_profile(c.LAMBDA_VIRTUAL)
        )
        self.node.create_subscription(
            c.msg_class(c.EM_COMMAND), c.EM_COMMAND.name, self._on_cmd, c.qos_profile(c.EM_COMMAND)
        )
        self.node.create_subscription(
            c.msg_class(c.DIAGNOSTICS), c.DIAGNOSTICS.name, self._on_diag, c.qos_profile(c.DIAGNOSTICS)
        )
        self.node.create_timer(self.period, self._send)

    def _send(self):
        code = self.k % MOD
        msg = self._fb_msg()
        msg.data = LAMBDA_REF - code * QUANT
        self.sent[code] = time.monotonic_ns()
        self._pub.publish(msg)
        self.k += 1

    def _on_cmd(self, msg):
        now = time.monotonic_ns()
        if not self.recording:
            return
        code = round(msg.data / QUANT)
        self.recv_ns.append(now)
        if 0 <= code < MOD and self.sent[code] and abs(msg.data - code * QUANT) < 0.25 * QUANT:
            self.lat_ns.append(now - int(self.sent[code]))

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name.endswith(": controller"):
                for kv in st.values:
                    if kv.key == "missed_periods":
                        self.node_missed = int(kv.value)


def _spin(executor, stop):
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)


def _report(mode: str, rate_hz: float, probe: Probe, node_missed, duration: float) -> None:
    lat = np.asarray(probe.lat_ns, dtype=float) * 1e-6
    recv = np.asarray(probe.recv_ns, dtype=float) * 1e-9
    T = 1.0 / rate_hz
    gaps = np.diff(recv)
    missed = int(np.sum(np.maximum(np.round(gaps[gaps > 1.5 * T] / T) - 1, 0))) if gaps.size else 0
    expected = round(duration * rate_hz)
    if lat.size == 0:
        print(f"{mode:8s} {rate_hz:6.0f} Hz  no commands received")
        return
    p50, p99 = np.percentile(lat, [50, 99])
    print(
        f"{mode:8s} {rate_hz:6.0f} Hz  n={lat.size:6d}/{expected:<6d} latency p50={p50:7.3f} ms "
        f"p99={p99:7.3f} ms max={lat.max():7.3f} ms  missed periods: {missed} (gaps), "
        f"{node_missed if node_missed is not None else 'n/a'} (node timer)  "
        f"period mean={gaps.mean() * 1e3:.3f} ms sd={gaps.std() * 1e3:.3f} ms"
    )


def run_inproc(rate_hz: float, duration: float, domain: int) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from lambda_mu_controller.mu_controller_node import MuControllerNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    overrides = [Parameter(k, value=v) for k, v in _params(rate_hz).items()]
    ctl = MuControllerNode(context=ctx, parameter_overrides=overrides)
    probe = Probe(ctx, rate_hz)
    stop = threading.Event()
    execs = [SingleThreadedExecutor(context=ctx), SingleThreadedExecutor(context=ctx)]
    execs[0].add_node(ctl)
    execs[1].add_node(probe.node)
    threads = [threading.Thread(target=_spin, args=(e, stop), daemon=True) for e in execs]
    for t in threads:
        t.start()
    time.sleep(1.5)  # discovery + first commands
    ctl._missed = 0
    probe.recording = True
    time.sleep(duration)
    probe.recording = False
    node_missed = ctl.missed_periods
    stop.set()
    for t in threads:
        t.join(timeout=2.0)
    for e in execs:
        e.shutdown(timeout_sec=1.0)
    ctl.destroy_node()
    probe.node.destroy_node()
    ctx.try_shutdown()
    _report("inproc", rate_hz, probe, node_missed, duration)


def run_twoproc(rate_hz: float, duration: float, domain: int) -> None:
    import rclpy
    import yaml
    from ament_index_python.packages import get_package_prefix
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    params = {}
    for k, v in _params(rate_hz).items():  # nest dotted names for the params file
        d = params
        *head, last = k.split(".")
        for h in head:
            d = d.setdefault(h, {})
        d[last] = v
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump({"/**": {"ros__parameters": params}}, f)
        pfile = f.name
    exe = os.path.join(
        get_package_prefix("lambda_mu_controller"), "lib", "lambda_mu_controller", "mu_controller"
    )
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    proc = subprocess.Popen(
        [exe, "--ros-args", "--params-file", pfile],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    probe = Probe(ctx, rate_hz)
    stop = threading.Event()
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe.node)
    th = threading.Thread(target=_spin, args=(ex, stop), daemon=True)
    th.start()
    try:
        deadline = time.monotonic() + 20.0
        probe.recording = True
        while not probe.recv_ns and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        probe.lat_ns.clear()
        probe.recv_ns.clear()
        missed0 = probe.node_missed or 0
        time.sleep(duration)
        probe.recording = False
        node_missed = None if probe.node_missed is None else probe.node_missed - missed0
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
        stop.set()
        th.join(timeout=2.0)
        ex.shutdown(timeout_sec=1.0)
        probe.node.destroy_node()
        ctx.try_shutdown()
        os.unlink(pfile)
    _report("twoproc", rate_hz, probe, node_missed, duration)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="measurement time per case [s] (default 60)")
    ap.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0], help="controller rates [Hz]")
    ap.add_argument("--modes", nargs="+", default=["inproc", "twoproc"], choices=["inproc", "twoproc"])
    args = ap.parse_args(argv)
    from domain_coordinator import domain_id

    with domain_id() as domain:
        print(
            f"# feedback -> command latency, ROS_DOMAIN_ID={domain}, {args.duration:g} s per case, "
            f"{os.cpu_count()} CPUs (includes the wait for the next controller period)"
        )
        for mode in args.modes:
            for rate in args.rates:
                (run_inproc if mode == "inproc" else run_twoproc)(rate, args.duration, domain)
                sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
