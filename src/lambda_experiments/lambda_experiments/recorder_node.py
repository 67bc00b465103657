"""MCAP recorder of experiment topics (rosbag2 layout): ROS node.

Subscribes raw (no deserialization) to the contract's topics, an explicit list,
or every topic on the graph (``topics: ['*']``, re-discovered periodically),
and writes them with :class:`lambda_experiments.bag_writer.BagWriter`.

Parameters
----------
output_dir : str
    Bag directory to create (``""``: not configured, records nothing, WARN in
    diagnostics).  If it exists, ``_YYYYmmdd-HHMMSS`` is appended.  Setting it at
    run time closes the current bag and starts a new one; ``""`` just closes.
topics : string array
    ``[""]`` (default): every contract topic; ``["*"]``: every topic discovered;
    otherwise the names to record.
exclude : string array
    Topics never recorded (default: ``/rosout``, ``/parameter_events``).
discovery_period_s : float
    Period of graph discovery (new topics, offered QoS) [s].
compression : str
    ``zstd`` (chunk compression) or ``none``.
max_duration_s, max_bytes : float, int
    Split the bag into a new file after this span [s] / size [B] (0: never).
flush_period_s : float
    Period of writing the pending chunk to disk, in (0, 1] [s]: a SIGKILL loses
    at most about this much.
queue_depth : int
    Depth of every subscription (at least; see ``queue_s``).
queue_s, max_rate_hz : float
    Every subscription's queue holds ``queue_s`` seconds of a topic at ``max_rate_hz`` (default
    2 s at 1 kHz: 2000 messages, more than ``queue_depth``): the recorder can fall that far behind
    without losing a message (keep-last 50 lost 3.5 % at 2 kHz x 5 topics).  A topic measured faster
    than its queue holds ``queue_s`` of is a WARN naming it.  In lock-step nothing can queue up.
min_free_warn_mb, min_free_error_mb : float
    Free space on the bag's file system below which the ``disk`` diagnostic is WARN, and the
    reserve below which the bag writer finalises the bag and records what it could not write as a
    gap (:meth:`lambda_experiments.bag_writer.BagWriter.check_space`; checked with every flush).
lockstep : bool
    Take part in the lock-step barrier (:mod:`lambda_common.lockstep`, stage ``LAST``): each
    message is logged with the simulated time of the step it belongs to (not its arrival time),
    and simulated time advances only once the recorder took everything of a step.  ``/clock``
    (when recorded) is written from the barrier: one message per step, at the step's time, when
    the step is announced (:func:`~lambda_experiments.recorder_core.step_clock_cdr`); the samples
    DDS delivers are not written (best effort, not counted by the barrier, and repeated by the
    simulator while a step waits: their number depends on the machine's load).

Diagnostics: component ``recorder`` with ``received``, ``written``, ``not_written``, ``lost``
(DDS message-lost events), ``gaps`` (messages missing in a publisher's sequence numbers, topics
with one publisher), ``topics``, ``bag``, ``files``; per-topic ``lost.<topic>`` / ``gaps.<topic>``
when non-zero (WARN: the bag is not complete).  Every such loss is recorded in the bag
(:meth:`~lambda_experiments.bag_writer.BagWriter.record_gap`), so the closed bag's ``metadata.yaml``
says whether it is complete (``custom_data``: ``lambda_testbed.complete``, ``lambda_testbed.gaps``).
Component ``disk``: the writer's free-space status.

Exit status: 1 (and an ERROR line naming the bag) when the bag could not be finalised, e.g. a full
disk; 0 after a clean stop.

Time going backwards (``use_sim_time``: the plant simulator restarted, a bag replayed
again or in a loop; also ROS time switched on/off): the log time is the node clock, and
a bag is read and replayed in log-time order, so one bag holding both time bases would
interleave the two runs.  On a backward jump of more than 10 ms (``lambda_common.time_jump``; rclpy
``Clock.create_jump_callback``) the bag is closed and recording goes on at once in a new
bag (``output_dir`` with the usual ``_YYYYmmdd-HHMMSS`` suffix, ``_2``, ``_3``... if taken):
one time base per bag.  WARN in the ``time`` diagnostic naming both bags.
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
from pathlib import Path

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from lambda_common import contract, intra, lockstep
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.runtime import run_node
from lambda_common.time_jump import watch_backward_jumps
from lambda_experiments.bag_writer import BagWriter
from lambda_experiments.qos_convert import recording_qos, to_rosbags_qos
from lambda_experiments.recorder_core import (
    CONTRACT_TYPES,
    DEFAULT_EXCLUDE,
    PARAMETER_DEFAULTS,
    BagCounts,
    RecorderCounts,
    StepLabels,
    TopicTally,
    bag_writer_options,
    completeness_gaps,
    disk_diagnostic,
    first_problem,
    fresh_bag_path,
    parameter_problems,
    recorder_diagnostics,
    status_line,
    step_clock_cdr,
    subscription_changes,
    subscription_depth,
    wanted_topics,
)

__all__ = ["RecorderNode", "main", "DEFAULT_EXCLUDE", "TopicTally"]


@explicit_lifetime
class RecorderNode(Node):
    """Record topics into a rosbag2-layout MCAP bag.

    Parameters
    ----------
    **kwargs
        Passed to ``rclpy.node.Node`` (e.g. ``context``, ``parameter_overrides``).
    """

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        # lock-step: the last stage; it takes its messages itself and counts them in _on_message
        self._lockstep = lockstep.Participant(self, stage=lockstep.LAST, track_subscriptions=False)
        self._labels = StepLabels()  # lock-step: the step each message is logged with
        self._lockstep.on_step(self._on_step)
        self.finalise_error = ""
        for name, default in PARAMETER_DEFAULTS.items():
            self.declare_parameter(name, default)
        self._counts = BagCounts()  # since the current bag was opened
        self._tally, self._received = self._counts.tallies, self._counts.received  # per topic (the same dicts)
        self._disk_level = OK
        self._lock = threading.RLock()
        self._bag: BagWriter | None = None
        self._subs: dict[str, tuple] = {}  # topic -> (subscription, msgtype, qos key)
        self._problem = ""
        self.diagnostics = DiagnosticsPublisher(self)
        self.add_on_set_parameters_callback(self._validate)
        self._closed_summary: tuple[str, int] | None = None
        reasons = parameter_problems(self._p)
        ok = not reasons
        # wall-clock timers: discovery and flushing are no step work (they run before simulated time)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(
            self._p("discovery_period_s") if ok else 1.0, self.discover, clock=steady
        )
        self._flush_timer = self.create_timer(
            self._p("flush_period_s") if ok else 0.5, self._on_flush_timer, clock=steady
        )
        self.add_post_set_parameters_callback(self._on_parameters_set)
        if ok:
            self.open_bag(self._p("output_dir"))
        else:  # fail safe: record nothing, say why, wait for valid parameters
            self._problem = "cannot record, invalid parameters: " + "; ".join(reasons)
            self.get_logger().error(self._problem)
        self.discover()
        self._jump_handle = watch_backward_jumps(self, self._on_time_jump)
        self.get_logger().info(f"recorder started ({self.status_line()})")

    # -- parameters
    def _p(self, name):
        return self.get_parameter(name).value

    def _validate(self, params) -> SetParametersResult:
        reason = first_problem((p.name, p.value) for p in params)
        return SetParametersResult(successful=not reason, reason=reason)

    def _on_parameters_set(self, params) -> None:
        names = {p.name for p in params}
        if "flush_period_s" in names:
            self._flush_timer.timer_period_ns = int(self._p("flush_period_s") * 1e9)
        if "discovery_period_s" in names:
            self._discovery_timer.timer_period_ns = int(self._p("discovery_period_s") * 1e9)
        if names & {"output_dir", "compression", "max_duration_s", "max_bytes"}:
            self.close_bag()
            self.open_bag(self._p("output_dir"))
        if names & {"topics", "exclude", "queue_depth", "queue_s", "max_rate_hz"}:
            self._resubscribe_all()

    # -- bag
    @property
    def bag_path(self) -> Path | None:
        """Directory of the bag being written (None if not recording)."""
        bag = self._bag
        return bag.path if bag is not None else None

    def open_bag(self, output_dir: str) -> Path | None:
        """Start a new bag in ``output_dir`` (closing the current one); '' records nothing.

        Returns
        -------
        pathlib.Path or None
            The bag directory actually created.
        """
        with self._lock:
            self.close_bag()
            self._counts.restart()
            if not output_dir:
                self._problem = "output_dir not set: not recording (set the parameter output_dir)"
                self._update_diagnostics()
                return None
            path = fresh_bag_path(output_dir, time.strftime("%Y%m%d-%H%M%S"))
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                self._bag = BagWriter(
                    path,
                    custom_data={"recorder": self.get_fully_qualified_name()},
                    disk_usage=shutil.disk_usage,
                    **bag_writer_options(self._p),
                )
            except (OSError, ValueError) as exc:
                self._bag = None
                self._problem = f"cannot create bag {path}: {exc}"
                self.get_logger().error(self._problem)
                self._update_diagnostics()
                return None
            self._problem = ""
            for topic, (_sub, msgtype, _key) in self._subs.items():
                self._register(topic, msgtype)
            self.get_logger().info(f"recording into {path}")
            self._update_diagnostics()
            return path

    def close_bag(self) -> dict | None:
        """Finalise the current bag (idempotent).

        Returns
        -------
        dict or None
            Its ``rosbag2_bagfile_information``, None if no bag was open.
        """
        with self._lock:
            bag, self._bag = self._bag, None
            if bag is None:
                return None
            if self._labels.waiting:  # lock-step: a step that was never announced
                self._write_all(bag, self._labels.release(self.get_clock().now().nanoseconds))
            self._record_gaps(bag)
            try:
                info = bag.close()
            except Exception as exc:  # full disk, removed directory ...: say so, exit non-zero
                self.finalise_error = f"could not finalise bag {bag.path}: {exc}"
                self.get_logger().error(self.finalise_error)
                self.diagnostics.set("recorder", ERROR, self.finalise_error)
                return None
            self.get_logger().info(f"bag {bag.path} closed: {bag.written} messages")
            self._closed_summary = (str(bag.path), bag.written)
            return info

    def _record_gaps(self, bag: BagWriter) -> None:
        """Hand the per-topic losses to the writer: they go into the bag's completeness record."""
        for topic, count, reason in completeness_gaps(self._tally):
            bag.record_gap(topic, count, reason)

    def _on_time_jump(self, _before, _now, text: str) -> None:
        """Clock jump (lambda_common.time_jump): continue in a new bag so that each bag has one time base."""
        with self._lock:
            old = self.bag_path
            if old is None:
                return
            new = self.open_bag(self._p("output_dir"))
        message = f"{text}: bag {old} closed, recording goes on in {new} (one time base per bag)"
        self.diagnostics.set("time", WARN, message)
        self.get_logger().warning(message)

    def _register(self, topic: str, msgtype: str) -> None:
        if self._bag is None:
            return
        try:
            offered = [to_rosbags_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            self._bag.add_topic(topic, msgtype, offered)
        except Exception as exc:  # unknown type definition: say so, keep recording the rest
            self._counts.last_error = f"{topic}: {exc}"
            self.get_logger().error(f"cannot record {topic} ({msgtype}): {exc}")

    # -- subscriptions
    def _wanted(self) -> dict[str, str]:
        """Return {topic: msgtype} of what should be recorded now."""
        graph = dict(self.get_topic_names_and_types())
        return wanted_topics(self._p("topics"), self._p("exclude"), graph, CONTRACT_TYPES)

    def _depth_for(self) -> int:
        """Queue depth: ``queue_depth``, or ``queue_s`` at ``max_rate_hz`` if that is more."""
        return subscription_depth(self._p("queue_depth"), self._p("queue_s"), self._p("max_rate_hz"))

    def _qos_for(self, topic: str):
        offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
        fallback = contract.qos_profile(contract.TOPICS[topic]) if topic in contract.TOPICS else None
        if fallback is None:
            from rclpy.qos import QoSProfile

            fallback = QoSProfile(depth=10)
        qos = recording_qos(offered, fallback, self._depth_for())
        return qos, (int(qos.reliability), int(qos.durability), qos.depth)

    def discover(self) -> None:
        """Subscribe to newly wanted topics; re-subscribe when the offered QoS needs it."""
        if self._problem.startswith("cannot record"):
            return
        wanted = self._wanted()
        with self._lock:
            qos = {topic: self._qos_for(topic) for topic in wanted}  # topic -> (profile, key)
            have = {topic: (msgtype, key) for topic, (_sub, msgtype, key) in self._subs.items()}
            drop, make = subscription_changes(have, {t: (msgtype, qos[t][1]) for t, msgtype in wanted.items()})
            for topic in drop:
                self._unsubscribe(topic)
            for topic, msgtype in wanted.items():
                if topic in make:
                    self._subscribe(topic, msgtype, *qos[topic])
                elif self._bag is not None and topic in self._bag.topics:
                    self._register(topic, msgtype)  # fills in offered QoS found late
        self._update_diagnostics()

    def _subscribe(self, topic: str, msgtype: str, qos, key) -> None:
        from rclpy.event_handler import SubscriptionEventCallbacks

        try:
            cls = contract.msg_class(msgtype)
        except Exception as exc:
            self._counts.last_error = f"{topic}: cannot import {msgtype}: {exc}"
            return
        events = SubscriptionEventCallbacks(
            message_lost=lambda status, topic=topic: self._on_lost(topic, status), use_default_callbacks=False
        )

        bus = intra.bus_for(self.context)

        def callback(data: bytes, topic=topic) -> None:
            self._on_message(topic, data, None)
            if bus is None or not bus.delivering:  # in-process delivery leaves no DDS backlog
                self._drain(topic)

        try:
            sub = self.create_subscription(cls, topic, callback, qos, raw=True, event_callbacks=events)
        except Exception:  # message-lost events unsupported by the RMW
            sub = self.create_subscription(cls, topic, callback, qos, raw=True)
        self._subs[topic] = (sub, msgtype, key)
        self._counts.add_topic(topic)
        self._register(topic, msgtype)

    def _unsubscribe(self, topic: str) -> None:
        sub = self._subs.pop(topic)[0]
        self.destroy_subscription(sub)

    def _resubscribe_all(self) -> None:
        with self._lock:
            for topic in list(self._subs):
                self._unsubscribe(topic)
        self.discover()

    def _drain(self, topic: str, limit: int = 1000) -> None:
        """Take the messages already queued on a subscription without a round through the executor.

        rclpy rebuilds its wait set for every callback, which caps a Python recorder at a few
        thousand messages per second; taking the backlog here (rclpy's ``handle.take_message``,
        what the executor itself calls) removes that overhead under load.
        """
        entry = self._subs.get(topic)
        if entry is None:
            return
        sub = entry[0]
        try:
            for _ in range(limit):
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, True)
                if taken is None:
                    return
                info = taken[1] if len(taken) > 1 and isinstance(taken[1], dict) else {}
                self._on_message(topic, taken[0], info.get("publication_sequence_number"))
        except Exception:  # destroyed meanwhile, or an rclpy without this API: the executor takes over
            return

    def _on_lost(self, topic: str, status) -> None:
        self._counts.lost_on(topic, int(status.total_count_change))

    def _on_message(self, topic: str, data: bytes, seq: int | None) -> None:
        if topic == contract.CLOCK.name and self._lockstep.enabled:
            return  # written once per step from the barrier (_on_step)
        with self._lock:
            tally = self._tally.get(topic)
            if tally is not None:
                entry = self._subs.get(topic) if seq is not None else None  # only a numbered message asks
                single = entry is not None and self._single_publisher(entry[0])
                if not tally.seen(seq, single):
                    return  # a number seen before: not a new message
            self._received[topic] = self._received.get(topic, 0) + 1
            bag = self._bag
            if bag is not None and self._lockstep.enabled:  # logged with its step's time (which may be on its way)
                self._write_all(bag, self._labels.label(topic, data, self._lockstep.step_ns))
            elif bag is not None:
                self._write(bag, topic, self.get_clock().now().nanoseconds, data)
        if self._lockstep.enabled:
            self._lockstep.taken(topic)

    @staticmethod
    def _single_publisher(sub) -> bool:
        try:
            return sub.get_publisher_count() == 1
        except Exception:
            return False

    def _write(self, bag: BagWriter, topic: str, stamp: int, data) -> None:
        try:
            bag.write(topic, stamp, data)
        except Exception as exc:  # never crash on one bad message; count and report
            self._counts.failed(f"{topic}: {exc}")

    def _write_all(self, bag: BagWriter, labelled) -> None:
        """Write ``(topic, stamp [ns], data)`` messages."""
        for topic, stamp, data in labelled:
            self._write(bag, topic, stamp, data)

    def _on_step(self, t_ns: int) -> None:
        """Lock-step: a step was announced; what arrived before its announcement belongs to it, and its ``/clock``."""
        with self._lock:
            labelled = self._labels.release(t_ns)
            bag = self._bag
            clock = contract.CLOCK.name
            if clock in self._subs:
                tally = self._tally.get(clock)
                if tally is not None:
                    tally.seen(None, False)
                self._received[clock] = self._received.get(clock, 0) + 1
                labelled.append((clock, t_ns, step_clock_cdr(t_ns)))
            if bag is not None:
                self._write_all(bag, labelled)

    # -- periodic work
    def _on_flush_timer(self) -> None:
        with self._lock:
            bag = self._bag
            if bag is not None:
                try:
                    bag.flush()
                except Exception as exc:
                    self._counts.failed(f"flush: {exc}")
        self._counts.update_rates(time.monotonic())
        if bag is not None:
            self._check_disk(bag)
        self._update_diagnostics()

    def _check_disk(self, bag: BagWriter) -> None:
        """Set the ``disk`` diagnostic from the writer's free-space status (logged when it worsens)."""
        st = bag.check_space()
        level, message, values = disk_diagnostic(st.level, st.message, st.free_bytes, st.seconds_left)
        if level != self._disk_level and level == ERROR:  # rclpy: one severity per call site
            self.get_logger().error(f"{message} ({bag.path})")
        elif level != self._disk_level and level == WARN:
            self.get_logger().warning(f"{message} ({bag.path})")
        self._disk_level = level
        self.diagnostics.set("disk", level, message, **values)

    @property
    def received(self) -> int:
        """Messages received since the current bag was opened."""
        return self._counts.total_received

    @property
    def written(self) -> int:
        """Messages written into the current bag."""
        bag = self._bag
        return bag.written if bag is not None else 0

    def status_line(self) -> str:
        """One-line summary of the recording state."""
        bag = self._bag
        return status_line(str(bag.path) if bag is not None else "", len(self._subs), self.received, self.written)

    def _snapshot(self) -> RecorderCounts:
        """Return the state the ``recorder`` diagnostic is made of."""
        bag = self._bag
        return self._counts.snapshot(
            written=self.written,
            topics=len(self._subs),
            bag=str(bag.path) if bag is not None else "",
            files=len(bag.files) if bag is not None else 0,
            depth=self._depth_for(),
            queue_s=float(self._p("queue_s")),
            finalise_error=self.finalise_error,
            problem=self._problem,
        )

    def _update_diagnostics(self) -> None:
        level, message, values = recorder_diagnostics(self._snapshot())
        self.diagnostics.set("recorder", level, message, **values)

    def destroy_node(self):
        """Finalise the bag, then destroy the node."""
        if getattr(self, "_jump_handle", None) is not None:  # None: a half-built node
            self._jump_handle.unregister()
        try:
            if "_bag" in self.__dict__:  # absent: a half-built node
                self.close_bag()
        except Exception as exc:
            self.finalise_error = self.finalise_error or f"closing the bag failed: {exc}"
            self.get_logger().error(f"closing the bag failed: {exc}")
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_experiments recorder``.

    Returns 1 when the bag could not be finalised (the reason is on stderr), else run_node's status.
    """
    made: list[RecorderNode] = []

    def make(**kwargs) -> RecorderNode:
        node = RecorderNode(**kwargs)
        made.append(node)
        return node

    status = run_node(make, args, on_shutdown=lambda node: node.close_bag())
    if made and made[0].finalise_error:
        print(f"recorder: error: {made[0].finalise_error}", file=sys.stderr)
        return 1
    return status


if __name__ == "__main__":
    sys.exit(main())
