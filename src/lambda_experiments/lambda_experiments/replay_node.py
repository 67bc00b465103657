"""Replay of recorded test-bed bags with their original timing: ROS node.

Publishes the raw CDR bytes of one or several bags (merged in log-time order)
with the recorded types and offered QoS, at the recorded pace times ``rate``,
and the bag time on the contract's ``/clock`` so nodes with
``use_sim_time: true`` (virtual sensor, controller) run offline on a recorded
test-bed run as they did live.

Parameters
----------
bags : string array
    Bag directories (``[""]``: not configured; waits, WARN in diagnostics).
rate : float
    Playback rate factor, > 0 (1.0: original timing).
start_offset_s : float
    Skip this much of the recording from its first message [s], >= 0.
topics : string array
    Topics to play (``[""]``: all).
remap : string array
    ``"/from:=/to"`` rules applied to the played topics.
loop : bool
    Start again at the end.
publish_clock : bool
    Publish the bag time on ``/clock`` (a recorded ``/clock`` is then not replayed).
clock_rate_hz : float
    Rate of ``/clock`` messages (wall time) [Hz]: exactly this rate, whatever the message rate.
    With ``publish_clock`` a message is published at the first ``/clock`` tick whose bag time
    has reached its log time, so a node never receives a message stamped after its clock
    (messages are held back by at most one clock period).
wait_for_subscribers : int
    Before playing, wait until the replay publishers have this many matched
    subscriptions in total (at most ``wait_timeout_s``).
wait_timeout_s : float
    Longest wait for subscribers [s].
queue_depth : int
    History depth of the replay publishers.
lockstep_participants : string array
    Read-only.  Names of nodes started with ``lockstep:=true`` (``[""]``: none, wall-time
    pacing as above).  With names the replay coordinates the lock-step barrier on bag time
    (:mod:`lambda_common.lockstep`, the plant simulator's role): it waits until every named node
    is ready, then plays the recording in steps of ``lockstep_period_s`` of bag time (each
    message in the first step at or after its log time, see
    :func:`~lambda_experiments.playback.lockstep_steps`) and starts a step only once every
    participant has taken the previous step's messages and finished its work.  Nothing is lost
    to a slow reader and the participants compute the same numbers whatever the machine's load;
    ``rate`` is then an upper bound on the pace.  A participant with ``use_sim_time`` needs
    ``publish_clock`` (its steps wait for ``/clock``).  ``loop`` cannot be combined with it
    (simulated time only runs forward), and once the first step is out no parameter can change.
lockstep_period_s : float
    Bag time per lock-step step [s], in (0, 60] (default 0.01: the plant simulator's period).
lockstep_timeout_s : float
    A step waiting longer than this (wall time) is an ERROR naming what it waits for, in [0.1, 3600].

Changing any parameter restarts playback from the start (not in lock-step once started).
Diagnostics: component ``replay`` with ``published``, ``total``, ``loops``, ``bag_time``.
"""

from __future__ import annotations

import sys
import threading
import time

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from lambda_common import contract
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.lockstep import Coordinator
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.runtime import run_node
from lambda_experiments import bag_reader
from lambda_experiments.playback import ClockPacer, Schedule, lockstep_steps, parse_remap
from lambda_experiments.qos_convert import playback_qos

__all__ = ["ReplayNode", "main"]

_NUDGE_S = 0.5  # a lock-step step waiting this long re-sends /clock and its announcement (best-effort /clock)


@explicit_lifetime
class ReplayNode(Node):
    """Play bags back with their original timing and publish ``/clock``.

    Parameters
    ----------
    **kwargs
        Passed to ``rclpy.node.Node`` (e.g. ``context``, ``parameter_overrides``).
    """

    def __init__(self, **kwargs):
        super().__init__("replay", **kwargs)
        self.declare_parameter("bags", [""])
        self.declare_parameter("rate", 1.0)
        self.declare_parameter("start_offset_s", 0.0)
        self.declare_parameter("topics", [""])
        self.declare_parameter("remap", [""])
        self.declare_parameter("loop", False)
        self.declare_parameter("publish_clock", True)
        self.declare_parameter("clock_rate_hz", 100.0)
        self.declare_parameter("wait_for_subscribers", 0)
        self.declare_parameter("wait_timeout_s", 10.0)
        self.declare_parameter("queue_depth", 1000)
        self.declare_parameter("lockstep_participants", [""], ParameterDescriptor(read_only=True))
        self.declare_parameter("lockstep_period_s", 0.01)
        self.declare_parameter("lockstep_timeout_s", 10.0)
        participants = [n for n in self._p("lockstep_participants") if n]
        # the barrier (lock-step) counts the publishers created after it; None: wall-time pacing
        self.barrier = Coordinator(self, participants, self._on_step_complete) if participants else None
        self._step_done = threading.Event()
        self.diagnostics = DiagnosticsPublisher(self)
        self._pubs: dict[str, object] = {}
        self._clock_pub = self.create_publisher(
            contract.msg_class(contract.CLOCK), contract.CLOCK.name, contract.qos_profile(contract.CLOCK)
        )
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.finished = threading.Event()
        self.published = 0
        self.loops = 0
        self._total = 0
        self._bag_time_ns = 0
        self._pacer: ClockPacer | None = None  # /clock pacing of the running playback
        self._state = (WARN, "not started")
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(lambda _params: self.restart())
        self._diag_timer = self.create_timer(1.0, self._update_diagnostics)
        reason = self._check_all({n: self.get_parameter(n).value for n in self._names()}, bool(participants))
        if reason:
            self._set_state(ERROR, f"invalid parameters: {reason}")
        else:
            self.restart()
        self.get_logger().info(f"replay started: {self._state[1]}")

    # -- parameters
    def _names(self):
        return [
            "bags",
            "rate",
            "start_offset_s",
            "topics",
            "remap",
            "loop",
            "publish_clock",
            "clock_rate_hz",
            "wait_for_subscribers",
            "wait_timeout_s",
            "queue_depth",
            "lockstep_period_s",
            "lockstep_timeout_s",
        ]

    def _p(self, name):
        return self.get_parameter(name).value

    @staticmethod
    def _check_all(values: dict, lockstep: bool = False) -> str:
        checks = [
            ("rate", lambda v: v > 0.0, "rate must be > 0"),
            ("start_offset_s", lambda v: v >= 0.0, "start_offset_s must be >= 0"),
            ("clock_rate_hz", lambda v: 0.0 < v <= 10000.0, "clock_rate_hz must be in (0, 10000]"),
            ("wait_for_subscribers", lambda v: v >= 0, "wait_for_subscribers must be >= 0"),
            ("wait_timeout_s", lambda v: v >= 0.0, "wait_timeout_s must be >= 0"),
            ("queue_depth", lambda v: 1 <= v <= 100000, "queue_depth must be in [1, 100000]"),
            ("lockstep_period_s", lambda v: 0.0 < v <= 60.0, "lockstep_period_s must be in (0, 60]"),
            ("lockstep_timeout_s", lambda v: 0.1 <= v <= 3600.0, "lockstep_timeout_s must be in [0.1, 3600]"),
        ]
        for name, ok, reason in checks:
            if name in values and not ok(values[name]):
                return reason
        if lockstep and values.get("loop"):
            return "loop cannot be used in lock-step (lockstep_participants): simulated time only runs forward"
        if "remap" in values:
            try:
                parse_remap(values["remap"])
            except ValueError as exc:
                return str(exc)
        return ""

    def _validate(self, params) -> SetParametersResult:
        if self.barrier is not None and self.barrier.started:
            reason = "lock-step playback has started (simulated time only runs forward): start a new replay"
            return SetParametersResult(successful=False, reason=reason)
        reason = self._check_all({p.name: p.value for p in params}, self.barrier is not None)
        return SetParametersResult(successful=not reason, reason=reason)

    # -- playback control
    def _set_state(self, level: int, message: str) -> None:
        if (level, message) != self._state and level >= ERROR:
            self.get_logger().error(message)
        self._state = (level, message)
        self._update_diagnostics()

    def stop(self) -> None:
        """Stop playback (the thread ends within about 50 ms)."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=5.0)

    def restart(self) -> None:
        """(Re)start playback from the start with the current parameters."""
        self.stop()
        self._stop = threading.Event()
        self.finished.clear()
        self.published = 0
        self.loops = 0
        bags = [b for b in self._p("bags") if b]
        if not bags:
            self._set_state(WARN, "no bags configured (set the parameter bags)")
            return
        try:
            plan = self._plan(bags)
        except Exception as exc:  # missing or unreadable bag: say why and wait
            self._set_state(ERROR, f"cannot play {bags}: {exc}")
            return
        self._thread = threading.Thread(target=self._run, args=(plan, self._stop), name="replay", daemon=True)
        self._thread.start()

    def _plan(self, bags: list[str]) -> dict:
        infos = [bag_reader.bag_info(b) for b in bags]
        wanted = [t for t in self._p("topics") if t]
        remap = parse_remap(self._p("remap"))
        publish_clock = self._p("publish_clock")
        topics: dict[str, tuple[str, list]] = {}
        for info in infos:
            for name, t in info.topics.items():
                if (wanted and name not in wanted) or (publish_clock and name == contract.CLOCK.name):
                    continue
                if name in topics and topics[name][0] != t.msgtype:
                    raise ValueError(f"topic {name} has types {topics[name][0]} and {t.msgtype} in the bags")
                topics[name] = (t.msgtype, topics.get(name, ("", []))[1] + list(t.offered_qos))
        missing = [t for t in wanted if t not in topics]
        if missing:
            self.get_logger().warning(f"topics not in the bags: {missing}")
        for pub in self._pubs.values():
            self.destroy_publisher(pub)
        self._pubs = {}
        depth = self._p("queue_depth")
        for name, (msgtype, offered) in topics.items():
            out = remap.get(name, name)
            self._pubs[name] = self.create_publisher(
                contract.msg_class(msgtype), out, playback_qos(offered, depth)
            )
        starts = [i.start_ns for i in infos if i.message_count]
        first = min(starts) if starts else 0
        ends = [i.start_ns + i.duration_ns for i in infos if i.message_count]
        self._total = sum(sum(t.count for n, t in i.topics.items() if n in topics) for i in infos)
        return {
            "bags": bags,
            "topics": list(topics),
            "start_ns": first + int(round(self._p("start_offset_s") * 1e9)),
            "end_ns": max(ends) if ends else first,
            "rate": float(self._p("rate")),
            "loop": bool(self._p("loop")),
            "clock": bool(publish_clock),
            "clock_period_s": 1.0 / float(self._p("clock_rate_hz")),
            "wait_for": int(self._p("wait_for_subscribers")),
            "wait_timeout_s": float(self._p("wait_timeout_s")),
            "period_ns": max(1, int(round(float(self._p("lockstep_period_s")) * 1e9))),
            "step_timeout_s": float(self._p("lockstep_timeout_s")),
        }

    def _publish_clock(self, bag_ns: int) -> None:
        from rosgraph_msgs.msg import Clock

        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self._clock_pub.publish(msg)
        self._bag_time_ns = bag_ns

    def _publish_message(self, m) -> None:
        self._pubs[m.topic].publish(m.data)
        self.published += 1

    def _wait_for_subscribers(self, plan, stop) -> None:
        if plan["wait_for"] <= 0:
            return
        self._set_state(OK, f"waiting for {plan['wait_for']} subscriptions")
        deadline = time.monotonic() + plan["wait_timeout_s"]
        while not stop.is_set() and time.monotonic() < deadline:
            if sum(p.get_subscription_count() for p in self._pubs.values()) >= plan["wait_for"]:
                return
            time.sleep(0.02)

    def _run(self, plan: dict, stop: threading.Event) -> None:
        try:
            self._wait_for_subscribers(plan, stop)
            if self.barrier is not None:
                if self._run_lockstep(plan, stop):
                    self._set_state(OK, f"finished: {self.published} messages published in lock-step")
                    self.finished.set()
                return
            clock = plan["clock"]
            pacer = self._pacer = ClockPacer(plan["clock_period_s"], time.monotonic())
            while not stop.is_set():
                self._set_state(OK, f"playing {plan['bags']} at rate {plan['rate']}")
                sched = Schedule(plan["start_ns"], time.monotonic(), plan["rate"])
                self._bag_time_ns = plan["start_ns"] - 1 if clock else self._bag_time_ns  # nothing released yet
                for m in bag_reader.iter_messages(plan["bags"], plan["topics"], start_ns=plan["start_ns"]):
                    due = sched.due(m.timestamp_ns)
                    while True:
                        now = time.monotonic()
                        if stop.is_set():
                            return
                        if clock and pacer.due(now):  # /clock only on the pacer's ticks
                            self._publish_clock(max(min(sched.bag_time(now), plan["end_ns"]), plan["start_ns"]))
                            pacer.tick(now)
                        if now >= due and (not clock or self._bag_time_ns >= m.timestamp_ns):
                            break  # due, and (with /clock) the clock has reached its stamp
                        wake = pacer.next_s if clock and now >= due else min(due, pacer.next_s) if clock else due
                        time.sleep(min(max(wake - now, 0.0), 0.05))
                    self._publish_message(m)
                    if not clock:
                        self._bag_time_ns = max(self._bag_time_ns, m.timestamp_ns)
                self.loops += 1
                if not plan["loop"]:
                    break
            if not stop.is_set():
                self._set_state(OK, f"finished: {self.published} messages published")
                self.finished.set()
        except Exception as exc:  # a damaged bag must not kill the node
            self._set_state(ERROR, f"playback failed: {exc}")
            self.finished.set()

    # -- lock-step playback (the barrier's coordinator)
    def _on_step_complete(self) -> None:
        """Every participant finished the announced step (called from the completing callback)."""
        self._step_done.set()

    def _run_lockstep(self, plan: dict, stop: threading.Event) -> bool:
        """Play the recording step by step on the barrier; False if stopped first."""
        barrier = self.barrier
        said = 0.0
        while not barrier.ready():
            if stop.is_set():
                return False
            barrier.hello()
            now = time.monotonic()
            if now - said >= 1.0:
                waiting = ", ".join(barrier.not_ready()) or "matching their topics"
                self._set_state(OK, f"waiting for the lock-step participants: {waiting}")
                said = now
            stop.wait(0.1)
        self._set_state(OK, f"playing {plan['bags']} in lock-step with {', '.join(barrier.book.expect)}")
        sched = Schedule(plan["start_ns"], time.monotonic(), plan["rate"])
        messages = bag_reader.iter_messages(plan["bags"], plan["topics"], start_ns=plan["start_ns"])
        for t_ns, batch in lockstep_steps(messages, plan["start_ns"], plan["period_ns"]):
            while (wait := sched.due(t_ns) - time.monotonic()) > 0.0:  # rate: an upper bound on the pace
                if stop.wait(min(wait, 0.05)):
                    return False
            self._step_done.clear()
            barrier.begin()  # the first step starts the run
            if plan["clock"]:
                self._publish_clock(t_ns)  # before the step's messages: none is stamped after the clock
            for m in batch:
                self._publish_message(m)
            self._bag_time_ns = t_ns
            barrier.announce(t_ns)
            if not self._await_step(t_ns, plan, stop):
                return False
        self.loops = 1
        return True

    def _await_step(self, t_ns: int, plan: dict, stop: threading.Event) -> bool:
        """Wait until every participant finished step ``t_ns``: nudges, then an ERROR naming who is late."""
        start = nudged = time.monotonic()
        late = False
        while not self._step_done.wait(0.05):
            if stop.is_set():
                return False
            now = time.monotonic()
            if now - nudged >= _NUDGE_S:  # a lost best-effort /clock: say it again (repeats are ignored)
                if plan["clock"]:
                    self._publish_clock(t_ns)
                self.barrier.repeat()
                nudged = now
            if not late and now - start > plan["step_timeout_s"]:
                what = "; ".join(self.barrier.missing())
                self._set_state(ERROR, f"lock-step: step t = {t_ns * 1e-9:.3f} s waits {now - start:.1f} s for: {what}")
                late = True
        if late:
            self._set_state(OK, f"playing {plan['bags']} in lock-step (a late step went on)")
        return True

    def _update_diagnostics(self) -> None:
        level, message = self._state
        self.diagnostics.set(
            "replay",
            level,
            message,
            published=self.published,
            total=self._total,
            loops=self.loops,
            bag_time=f"{self._bag_time_ns * 1e-9:.3f}",
        )

    def destroy_node(self):
        """Stop the playback thread, then destroy the node."""
        if "_thread" in self.__dict__:  # absent: a half-built node
            self.stop()
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_experiments replay``."""
    return run_node(ReplayNode, args, on_shutdown=lambda node: node.stop())


if __name__ == "__main__":
    sys.exit(main())
