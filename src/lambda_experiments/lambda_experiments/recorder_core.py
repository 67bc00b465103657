"""The recorder's bookkeeping on plain data (pure: no ROS).

What :class:`lambda_experiments.recorder_node.RecorderNode` decides without the graph: the
per-topic counts of a subscription (received, sequence gaps, receive rate) and the checks of its
parameters (the node's parameter callback and its start-up use the same function, so a bad value
given at start is refused as one given later), the choice of the topics to record from the parameters
and the graph, and the depth of a subscription's queue.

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
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

from lambda_common import contract

__all__ = [
    "BARRIER_PREFIX",
    "CHECKED_PARAMETERS",
    "CONTRACT_TYPES",
    "MAX_QUEUE_DEPTH",
    "RATE_WINDOW_S",
    "TopicTally",
    "parameter_problem",
    "parameter_problems",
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


def subscription_depth(queue_depth: int, queue_s: float, max_rate_hz: float) -> int:
    """Return a subscription's depth: ``queue_depth``, or ``queue_s`` [s] at ``max_rate_hz`` [Hz] if that is more.

    At most :data:`MAX_QUEUE_DEPTH`.
    """
    holds_queue_s = int(math.ceil(float(queue_s) * float(max_rate_hz)))
    return min(max(int(queue_depth), holds_queue_s), MAX_QUEUE_DEPTH)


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
