"""The recorder's bookkeeping on plain data (pure: no ROS).

What :class:`lambda_experiments.recorder_node.RecorderNode` decides without the graph:

* its parameters: defaults and checks (the node's parameter callback and its start-up use the same
  function, so a bad value given at start is refused as one given later), the options of its bag
  writer, the directory of a new bag;
* its subscriptions: the topics to record from the parameters and the graph, the subscriptions to
  make and to drop, the depth of their queues;
* its counts since the current bag was opened (:class:`BagCounts`): per topic received, sequence
  gaps, receive rate (:class:`TopicTally`), DDS losses, write errors; in lock-step, the simulated
  time each message is logged with (:class:`StepLabels`);
* what it reports from those counts: the status line, the ``recorder`` diagnostic (level, message,
  key/values), the ``disk`` diagnostic and the losses a bag records as gaps.

Examples
--------
>>> tally = TopicTally()
>>> [tally.seen(seq, single_publisher=True) for seq in (1, 2, 5, 5)]
[True, True, True, False]
>>> (tally.received, tally.gaps)
(3, 2)
>>> parameter_problem("compression", "lz4")
"compression must be 'zstd' or 'none'"
>>> parameter_problem("queue_depth", 1000)
''
>>> wanted_topics(["*"], ["/rosout"], {"/rosout": ["rcl_interfaces/msg/Log"], "/x": ["std_msgs/msg/Float64"]}, {})
{'/x': 'std_msgs/msg/Float64'}
>>> subscription_depth(queue_depth=1000, queue_s=2.0, max_rate_hz=1000.0)
2000
>>> recorder_diagnostics(RecorderCounts(received=3, written=3, topics=1, bag="/bags/run1", files=1))[:2]
(0, 'recording into /bags/run1')
"""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from lambda_common import contract
from lambda_common.cdr import CDR_LE_HEADER
from lambda_common.diagnostics import ERROR, OK, WARN
from lambda_experiments.bag_writer import DISK_STOP_BYTES, DISK_WARN_BYTES

__all__ = [
    "BagCounts",
    "BARRIER_PREFIX",
    "CHECKED_PARAMETERS",
    "CONTRACT_TYPES",
    "DEFAULT_EXCLUDE",
    "MAX_QUEUE_DEPTH",
    "PARAMETER_DEFAULTS",
    "RATE_WINDOW_S",
    "RecorderCounts",
    "StepLabels",
    "TopicTally",
    "bag_writer_options",
    "completeness_gaps",
    "disk_diagnostic",
    "fast_topics",
    "first_problem",
    "fresh_bag_path",
    "parameter_problem",
    "parameter_problems",
    "recorder_diagnostics",
    "status_line",
    "step_clock_cdr",
    "subscription_changes",
    "subscription_depth",
    "wanted_topics",
]

#: Window of the receive rate [s] (wall time).
RATE_WINDOW_S = 2.0

#: Largest queue of a subscription [messages].
MAX_QUEUE_DEPTH = 100000

#: {topic: message type} of the contract's topics (what ``topics: [""]`` records).
CONTRACT_TYPES: Mapping[str, str] = {name: entry.msg_type for name, entry in contract.TOPICS.items()}

#: Prefix of the lock-step barrier's per-node acknowledgements (``/lockstep/ack/<node>``): never recorded.
BARRIER_PREFIX = contract.LOCKSTEP.name + "/"

#: Graph infrastructure topics not recorded unless listed explicitly (the lock-step barrier's
#: acknowledgements are infrastructure too, ``/lockstep/ack`` and ``/lockstep/ack/<node>``).
DEFAULT_EXCLUDE = ["/rosout", "/parameter_events", contract.LOCKSTEP.name]

#: Every node parameter and its default (their meaning: :mod:`lambda_experiments.recorder_node`).
PARAMETER_DEFAULTS = {
    "output_dir": "",
    "topics": [""],
    "exclude": DEFAULT_EXCLUDE,
    "discovery_period_s": 1.0,
    "compression": "zstd",
    "max_duration_s": 0.0,
    "max_bytes": 0,
    "flush_period_s": 0.5,
    "queue_depth": 1000,
    "queue_s": 2.0,
    "max_rate_hz": 1000.0,
    "min_free_warn_mb": DISK_WARN_BYTES / 1e6,
    "min_free_error_mb": DISK_STOP_BYTES / 1e6,
}

#: Node parameters with a check in :func:`parameter_problem`, in the order the node reports them.
CHECKED_PARAMETERS = (
    "topics",
    "exclude",
    "discovery_period_s",
    "compression",
    "max_duration_s",
    "max_bytes",
    "flush_period_s",
    "queue_depth",
    "queue_s",
    "max_rate_hz",
    "min_free_warn_mb",
    "min_free_error_mb",
)


class TopicTally:
    """Per-topic counts of one subscription: received, rate, DDS losses, sequence gaps (pure).

    Gaps come from the publication sequence numbers of the messages the recorder took itself
    (rclpy's message info); they are exact for a topic with one publisher and not counted with
    several (their numbers interleave).  A message the executor took (no number) is taken as the
    next one in the sequence.
    """

    def __init__(self):
        self.received = 0
        self.lost = 0
        self.gaps = 0
        self.last_seq: int | None = None
        self._rate_t0: float | None = None
        self._rate_n = 0
        self.rate_hz = 0.0

    def seen(self, seq: int | None, single_publisher: bool) -> bool:
        """Account one message (``seq`` None: unknown); return False for a repeated number."""
        if seq is not None and single_publisher:
            if self.last_seq is not None:
                if seq <= self.last_seq:
                    return False
                self.gaps += seq - self.last_seq - 1
            self.last_seq = seq
        elif seq is None and self.last_seq is not None:
            self.last_seq += 1  # taken by the executor: the next one in the sequence
        self.received += 1
        return True

    def rate(self, now: float) -> float:
        """Update and return the receive rate [Hz] over windows of 2 s (``now``: wall time [s])."""
        if self._rate_t0 is None:
            self._rate_t0, self._rate_n = now, self.received
        elif now - self._rate_t0 >= RATE_WINDOW_S:
            self.rate_hz = (self.received - self._rate_n) / (now - self._rate_t0)
            self._rate_t0, self._rate_n = now, self.received
        return self.rate_hz


class StepLabels:
    """Lock-step: the simulated time [ns] each message is logged with (pure).

    A message belongs to the step announced last.  One taken before its step's announcement
    arrived (the announcement is still on its way) waits and is labelled with the step announced
    next.
    """

    def __init__(self):
        self._waiting: list[tuple[str, bytes]] = []

    @property
    def waiting(self) -> int:
        """Messages waiting for their step's announcement."""
        return len(self._waiting)

    def label(self, topic: str, data, step_ns: int | None) -> list[tuple[str, int, bytes]]:
        """Return ``(topic, stamp [ns], data)`` to write now: none while the step is unknown (``step_ns`` None)."""
        if step_ns is None:
            self._waiting.append((topic, bytes(data)))
            return []
        return [(topic, step_ns, data)]

    def release(self, t_ns: int) -> list[tuple[str, int, bytes]]:
        """Return every waiting message labelled with ``t_ns`` [ns] (a step announced, or the bag closed)."""
        waiting, self._waiting = self._waiting, []
        return [(topic, t_ns, data) for topic, data in waiting]


_CLOCK = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec


def step_clock_cdr(t_ns: int) -> bytes:
    """Return the CDR of the ``rosgraph_msgs/Clock`` message of time ``t_ns`` [ns] (a lock-step step's ``/clock``).

    In lock-step the recorder writes a step's ``/clock`` itself when the step is announced: the
    simulator publishes exactly one ``/clock`` per step, but on a best-effort topic (not counted by
    the barrier) and again while a step waits (the nudge after a lost sample, a question of wall
    time), so what DDS delivers is not what a bag of the run must hold.

    Examples
    --------
    >>> step_clock_cdr(1_020_000_000).hex()
    '0001000001000000002d3101'
    """
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return CDR_LE_HEADER + _CLOCK.pack(sec, nanosec)


class BagCounts:
    """What the recorder counted since its current bag was opened (pure).

    Attributes
    ----------
    tallies : dict
        {topic: :class:`TopicTally`} of every topic subscribed to so far.
    received : dict
        {topic: messages received} of the same topics.
    lost : int
        DDS message-lost events, all topics.
    write_errors : int
        Messages and flushes the bag writer refused.
    last_error : str
        The last write or subscription error ('' if none; a new bag keeps it).
    """

    def __init__(self):
        self.tallies: dict[str, TopicTally] = {}
        self.received: dict[str, int] = {}
        self.lost = 0
        self.write_errors = 0
        self.last_error = ""

    @property
    def total_received(self) -> int:
        """Messages received, all topics."""
        return sum(self.received.values())

    def add_topic(self, topic: str) -> None:
        """Count a topic subscribed to (its counts so far are kept if it was before)."""
        self.received.setdefault(topic, 0)
        self.tallies.setdefault(topic, TopicTally())

    def restart(self) -> None:
        """Start the counts of a new bag: every count zero, the topics kept (in the same dicts)."""
        for topic in self.received:
            self.received[topic] = 0
        for topic in self.tallies:
            self.tallies[topic] = TopicTally()
        self.lost = self.write_errors = 0

    def update_rates(self, now: float) -> None:
        """Update every topic's receive rate (``now``: wall time [s]; :meth:`TopicTally.rate`)."""
        for tally in list(self.tallies.values()):
            tally.rate(now)

    def lost_on(self, topic: str, n: int) -> None:
        """Count ``n`` messages of ``topic`` lost before the recorder (DDS message-lost event)."""
        self.lost += n
        tally = self.tallies.get(topic)
        if tally is not None:
            tally.lost += n

    def failed(self, error: str) -> None:
        """Count a message or flush the bag writer refused, and why."""
        self.write_errors += 1
        self.last_error = error

    def snapshot(self, **state) -> RecorderCounts:
        """Return these counts with the rest of the recorder's ``state`` (:class:`RecorderCounts` fields)."""
        return RecorderCounts(
            received=self.total_received,
            lost=self.lost,
            write_errors=self.write_errors,
            tallies=self.tallies,
            last_error=self.last_error,
            **state,
        )


def parameter_problem(name: str, value) -> str:
    """Return why ``value`` is not acceptable for recorder parameter ``name``, or ''."""
    if name == "discovery_period_s" and not (0.05 <= value <= 60.0):
        return "discovery_period_s must be in [0.05, 60] s"
    if name == "flush_period_s" and not (0.0 < value <= 1.0):
        return "flush_period_s must be in (0, 1] s (a SIGKILL loses at most about that much)"
    if name == "compression" and value not in ("zstd", "none"):
        return "compression must be 'zstd' or 'none'"
    if name in ("max_duration_s", "max_bytes") and value < 0:
        return f"{name} must be >= 0"
    if name == "queue_depth" and not (1 <= value <= 100000):
        return "queue_depth must be in [1, 100000]"
    if name == "queue_s" and not (0.0 <= value <= 60.0):
        return "queue_s must be in [0, 60] s (0: queue_depth only)"
    if name == "max_rate_hz" and not (0.0 <= value <= 100000.0):
        return "max_rate_hz must be in [0, 100000] Hz"
    if name in ("min_free_warn_mb", "min_free_error_mb") and not (0.0 <= value <= 1.0e7):
        return f"{name} must be in [0, 1e7] MB"
    if name in ("topics", "exclude"):
        bad = [t for t in value if t not in ("", "*") and not t.startswith("/")]
        if bad:
            return f"{name}: topic names must be absolute ('/...'), got {bad}"
    return ""


def first_problem(named_values: Iterable[tuple[str, object]]) -> str:
    """Return the problem of the first invalid ``(name, value)`` of a parameter change, or '' if all are valid."""
    for name, value in named_values:
        if reason := parameter_problem(name, value):
            return reason
    return ""


def parameter_problems(value_of) -> list[str]:
    """Return the problems of every checked parameter (empty: all valid).

    Parameters
    ----------
    value_of : callable
        ``value_of(name)`` gives the current value of parameter ``name``.

    Returns
    -------
    list of str
        One text per invalid parameter, in the order of :data:`CHECKED_PARAMETERS`.
    """
    return [reason for name in CHECKED_PARAMETERS if (reason := parameter_problem(name, value_of(name)))]


def bag_writer_options(value_of) -> dict[str, object]:
    """Return the :class:`~lambda_experiments.bag_writer.BagWriter` options the parameters give.

    Parameters
    ----------
    value_of : callable
        ``value_of(name)`` gives the current value of parameter ``name``.

    Returns
    -------
    dict
        ``compression``, ``max_duration_s`` [s], ``max_bytes`` [B], ``disk_warn_bytes`` and
        ``disk_stop_bytes`` [B] (the WARN threshold is never below the reserve).
    """
    warn_mb, stop_mb = float(value_of("min_free_warn_mb")), float(value_of("min_free_error_mb"))
    return dict(
        compression=value_of("compression"),
        max_duration_s=value_of("max_duration_s"),
        max_bytes=value_of("max_bytes"),
        disk_warn_bytes=int(max(warn_mb, stop_mb) * 1e6),
        disk_stop_bytes=int(stop_mb * 1e6),
    )


def fresh_bag_path(output_dir: str, stamp: str) -> Path:
    """Return the bag directory to create: ``output_dir`` if it does not exist, else a free sibling.

    Parameters
    ----------
    output_dir : str
        The ``output_dir`` parameter (``~`` expanded).
    stamp : str
        Local time as ``YYYYmmdd-HHMMSS``: an existing ``output_dir`` gets ``_<stamp>``, and
        ``_2``, ``_3``... after that when several bags start in one second (time jumps).
    """
    path = Path(output_dir).expanduser()
    if not path.exists():
        return path
    stem = f"{path.name}_{stamp}"
    path, k = path.with_name(stem), 2
    while path.exists():
        path, k = path.with_name(f"{stem}_{k}"), k + 1
    return path


def subscription_depth(queue_depth: int, queue_s: float, max_rate_hz: float) -> int:
    """Return a subscription's depth: ``queue_depth``, or ``queue_s`` [s] at ``max_rate_hz`` [Hz] if that is more.

    At most :data:`MAX_QUEUE_DEPTH`.
    """
    holds_queue_s = int(math.ceil(float(queue_s) * float(max_rate_hz)))
    return min(max(int(queue_depth), holds_queue_s), MAX_QUEUE_DEPTH)


def subscription_changes(
    subscribed: Mapping[str, tuple[str, object]], wanted: Mapping[str, tuple[str, object]]
) -> tuple[list[str], list[str]]:
    """Return the topics to unsubscribe from and those to subscribe to (in the order of ``wanted``).

    Parameters
    ----------
    subscribed, wanted : mapping
        {topic: (message type, QoS key)} of the subscriptions there are / there should be.  A
        subscription no longer wanted, or wanted with another type or QoS, is dropped; one wanted
        and not there with that type and QoS is made.
    """
    drop = [topic for topic, have in subscribed.items() if wanted.get(topic) != have]
    make = [topic for topic, want in wanted.items() if subscribed.get(topic) != want]
    return drop, make


def wanted_topics(
    topics: Iterable[str], exclude: Iterable[str], graph: Mapping[str, Sequence[str]], known: Mapping[str, str]
) -> dict[str, str]:
    """Return {topic: message type} of what should be recorded.

    Parameters
    ----------
    topics : iterable of str
        The ``topics`` parameter ('' entries ignored): none left, every topic of ``known``; ``"*"`` among
        them, every topic on the graph (its first type); otherwise these names, those neither known nor
        on the graph left out until they appear.
    exclude : iterable of str
        Topics never recorded ('' entries ignored); nor are the lock-step barrier's per-node
        acknowledgements (:data:`BARRIER_PREFIX`).
    graph : mapping
        {topic: [message types]} on the graph now.
    known : mapping
        {topic: message type} of the contract (:data:`CONTRACT_TYPES`): their type wins over the graph's.

    Returns
    -------
    dict
        {topic: message type}.
    """
    names = [t for t in topics if t]
    if not names:
        wanted = dict(known)
    elif "*" in names:
        wanted = {name: types[0] for name, types in graph.items() if types}
    else:
        wanted = _named_topics(names, graph, known)
    skipped = {t for t in exclude if t}
    return {k: v for k, v in wanted.items() if k not in skipped and not k.startswith(BARRIER_PREFIX)}


def _named_topics(names: Iterable[str], graph: Mapping[str, Sequence[str]], known: Mapping[str, str]) -> dict[str, str]:
    """Return {topic: message type} of the named topics whose type is known or on the graph."""
    wanted: dict[str, str] = {}
    for name in names:
        if name in known:
            wanted[name] = known[name]
        elif graph.get(name):
            wanted[name] = graph[name][0]
    return wanted


# -- what the recorder reports
@dataclasses.dataclass(frozen=True)
class RecorderCounts:
    """The recorder's state at one moment as plain data: what its ``recorder`` diagnostic says.

    Attributes
    ----------
    received, written : int
        Messages received since the current bag was opened / written into it.
    lost, write_errors : int
        DDS message-lost events / messages (and flushes) the bag writer refused.
    topics : int
        Subscriptions.
    bag : str
        Directory of the bag being written ('': not recording).
    files : int
        Files of that bag so far.
    tallies : mapping
        {topic: :class:`TopicTally`}.
    depth : int
        Depth of every subscription's queue [messages].
    queue_s : float
        Span the queues should hold [s] (the ``queue_s`` parameter).
    last_error, finalise_error, problem : str
        The last write or subscription error, why the last bag could not be finalised, why the
        recorder does not record ('cannot ...': an ERROR, else a WARN); '' if none.
    """

    received: int = 0
    written: int = 0
    lost: int = 0
    write_errors: int = 0
    topics: int = 0
    bag: str = ""
    files: int = 0
    tallies: Mapping[str, TopicTally] = dataclasses.field(default_factory=dict)
    depth: int = 1000
    queue_s: float = 2.0
    last_error: str = ""
    finalise_error: str = ""
    problem: str = ""

    @property
    def gaps(self) -> int:
        """Messages missing in the publishers' sequence numbers, over all topics."""
        return sum(t.gaps for t in self.tallies.values())


def status_line(bag: str, topics: int, received: int, written: int) -> str:
    """Return the one-line summary of the recording state (``bag`` '': not recording)."""
    return f"{bag or 'not recording'}; topics {topics}; received {received}; written {written}"


def fast_topics(tallies: Mapping[str, TopicTally], depth: int, queue_s: float) -> list[str]:
    """Return ``"<topic> (<rate> Hz)"`` of every topic that comes faster than ``depth`` messages per ``queue_s``."""
    return [f"{t} ({n.rate_hz:.0f} Hz)" for t, n in sorted(tallies.items()) if n.rate_hz * queue_s > depth]


def recorder_diagnostics(counts: RecorderCounts) -> tuple[int, str, dict[str, object]]:
    """Return the ``recorder`` diagnostic: level, message and key/values.

    The level is the worst of: ERROR when the bag could not be finalised, the recorder cannot
    record or the writer refused messages; WARN when it is not configured, messages are missing
    (DDS losses, sequence gaps: the bag is not complete) or a topic comes faster than its queue
    holds ``queue_s`` of; else OK.
    """
    fast = fast_topics(counts.tallies, counts.depth, counts.queue_s)
    level, message = _level_and_message(counts, fast)
    return level, message, _diagnostic_values(counts)


def _level_and_message(counts: RecorderCounts, fast: list[str]) -> tuple[int, str]:
    """Return the level and message of the ``recorder`` diagnostic, the most severe reason first."""
    if counts.finalise_error:
        return ERROR, counts.finalise_error
    if counts.problem:
        return (ERROR if counts.problem.startswith("cannot") else WARN), counts.problem
    if counts.write_errors:
        return ERROR, f"{counts.write_errors} write errors; last: {counts.last_error}"
    if counts.lost or counts.gaps:
        return WARN, f"messages missing: {counts.lost} lost, {counts.gaps} gaps (the bag is not complete)"
    if fast:
        held = f"queue of {counts.depth} holds less than {counts.queue_s:g} s of {', '.join(fast)}"
        return WARN, f"{held}: raise max_rate_hz"
    return OK, f"recording into {counts.bag}"


def _diagnostic_values(counts: RecorderCounts) -> dict[str, object]:
    """Return the key/values of the ``recorder`` diagnostic (per-topic losses only where non-zero)."""
    recording = bool(counts.bag)
    values: dict[str, object] = dict(
        received=counts.received,
        written=counts.written,
        not_written=counts.received - counts.written if recording else 0,
        lost=counts.lost,
        write_errors=counts.write_errors,
        topics=counts.topics,
        bag=counts.bag,
        files=counts.files if recording else 0,
        gaps=counts.gaps,
    )
    for topic, tally in sorted(counts.tallies.items()):
        if tally.lost:
            values[f"lost.{topic}"] = tally.lost
        if tally.gaps:
            values[f"gaps.{topic}"] = tally.gaps
    if counts.last_error:
        values["last_error"] = counts.last_error
    return values


def disk_diagnostic(level: int, message: str, free_bytes: int, seconds_left: float | None):
    """Return the ``disk`` diagnostic (level, message, key/values) of the bag writer's free-space status.

    Parameters
    ----------
    level : int
        The writer's level: 0 OK, 1 WARN, 2 ERROR (others are clamped to that range).
    message : str
        The writer's one line.
    free_bytes : int
        Free bytes of the bag's file system [B].
    seconds_left : float or None
        Time until the reserve is reached [s] (None: rate unknown).

    Returns
    -------
    tuple
        ``(level, message, {"free_mb": ..., "seconds_left": ...})``: free space in MB with one
        decimal, seconds left whole ('' if unknown).
    """
    level = (OK, WARN, ERROR)[min(max(int(level), 0), 2)]
    left = "" if seconds_left is None else f"{seconds_left:.0f}"
    return level, message, dict(free_mb=f"{free_bytes / 1e6:.1f}", seconds_left=left)


def completeness_gaps(tallies: Mapping[str, TopicTally]) -> list[tuple[str, int, str]]:
    """Return ``(topic, count, reason)`` of every loss a bag records as a gap (by topic).

    A DDS loss is also a sequence gap where those are counted: only the losses beyond the gaps add.
    """
    gaps = []
    for topic, tally in sorted(tallies.items()):
        if tally.gaps:
            gaps.append((topic, tally.gaps, "missing in the publisher's sequence numbers (not received)"))
        if tally.lost > tally.gaps:
            gaps.append((topic, tally.lost - tally.gaps, "lost before the recorder (QoS message-lost event)"))
    return gaps
