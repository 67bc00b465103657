"""Lock-step barrier on simulated time: deterministic SIL runs whatever the machine's load.

In the accelerated SIL graph the plant simulator publishes ``/clock``; free-running, it steps on a
wall timer and each node computes with whatever has arrived by then, so a loaded machine changes the
results.  In lock-step the simulator (the *coordinator*) advances simulated time only when every
*participant* has finished the current step, as simulators with a lock-step option do, and every
participant computes step ``k`` from exactly the same inputs in every run.

Protocol (contract topic ``/lockstep/ack`` for hellos, ``/lockstep/ack/<node>`` for each member's
step acknowledgements; ``std_msgs/String`` holding compact JSON)
-----------------------------------------------------------------------------------------------
Every participant has a *stage* (the coordinator 0; e.g. bridge and virtual sensor 1, controller 2,
recorder :data:`LAST`).  Participants that exchange data must be at different stages.

* *hello* (``t = -1``, re-sent every 0.1 s of wall time until the first step): name, stage, the
  topics the node publishes (``c``) and subscribes (``u``), and whether it is ready (``r``).  The
  coordinator's hello lists the participants it expects (``e``).  A participant is ready when each
  of its subscriptions has matched as many publishers, and each of its publishers as many
  subscriptions, as participants announce for that topic (DDS matches each side on its own), its
  lock-step topic hears everyone, and the node's own ``ready`` predicate holds (e.g. the
  controller is active).  The coordinator starts when all expected participants are ready.
  Messages a member publishes on a counted topic before the start are held and sent when it sees
  the first step: what is counted was sent after every reader was matched, so none is lost.
* *step* ``k`` (time ``t_k`` in ns): the coordinator publishes ``/clock`` = ``t_k`` and its outputs,
  then its acknowledgement of ``t_k`` (the announcement).  A participant of stage ``s`` works on
  ``t_k`` once each of its *producers* (the coordinator and every participant publishing a topic it
  subscribes) has acknowledged ``t_k`` if of a lower stage, else its previous step, and it has
  *taken* what they published up to then: each acknowledgement carries the publisher's message
  count per topic (reliable delivery, nothing published before the readers matched), and a
  subscription's callbacks count what they took (``/diagnostics`` is not counted: health, not
  data; its log times in a recording are those of the step it arrived in).  Its timers on the node
  clock that fire at ``t_k`` are held until then (they are the node's step work), and it
  acknowledges ``t_k`` once they and its subscription callbacks have run, with its own counts.
  Each such timer runs once per period it is due at, even when rclpy's EventsExecutor dispatches
  it twice at one time (a late ``/clock`` event, e.g. of the coordinator's repeat below: see
  :meth:`Participant._redispatched`).
  Each member subscribes only its producers' acknowledgements (the coordinator everyone's).
* the coordinator advances to ``t_{k+1}`` once every participant acknowledged ``t_k`` and it took
  the inputs they published (EM command, brake and speed set-points).  While a step waits it
  repeats ``/clock`` and its announcement (every 0.2 s of wall time, in case the best-effort
  ``/clock`` was lost); participants ignore a repeated announcement, and nothing a run computes
  or records may depend on a repeat (a lock-step recorder writes ``/clock`` once per step from the
  announcement, not what DDS delivers).

So stage ``s`` sees at step ``k`` everything lower stages published up to ``t_k`` and everything
else up to ``t_{k-1}``, never more: a controller at stage 2 uses the estimate the sensor (stage 1)
computed from the plant's outputs at ``t_k``, and the plant applies that command over
``[t_k, t_{k+1}]`` (zero computational delay, a zero-order hold).  Nothing depends on arrival order,
wall time or load.  A recorder at stage :data:`LAST` logs each message with the step it belongs to.

Node side: one line after ``super().__init__`` (the node declares a read-only ``lockstep``
parameter, default False, through :class:`Participant`)::

    self._lockstep = lockstep.Participant(self, stage=2, ready=lambda: self._active)

With ``lockstep`` false the participant only switches off rclpy's default QoS event handlers
(incompatible-QoS/type warnings: two waitables per publisher and subscription in every wait set)
for the publishers and subscriptions the node creates afterwards.  This module needs rclpy (it is a
node helper, not a pure core); the bookkeeping is in :class:`StepBook`, which has no ROS in it.
"""

from __future__ import annotations

import copy
import functools
import json
import threading
import time
from collections.abc import Callable

from lambda_common import contract, intra

__all__ = [
    "LAST",
    "PARAM",
    "StepBook",
    "Participant",
    "Coordinator",
    "ack_topic",
    "encode",
    "quiet_qos_events",
    "untracked_topics",
]

#: Stage of a participant that consumes everything and produces nothing others need (the recorder).
LAST = 100
#: Name of the node parameter that switches lock-step on (read-only, declared by :class:`Participant`).
PARAM = "lockstep"
#: Topics the barrier never counts or holds: the clock itself, the barrier's own topic, infrastructure,
#: and ``/diagnostics`` (health, not data; it must get out before the start, e.g. a configuration error).
_NOT_COUNTED = frozenset(
    {contract.CLOCK.name, contract.LOCKSTEP.name, contract.DIAGNOSTICS.name, "/rosout", "/parameter_events"}
)
_HELLO = -1
_HELLO_PERIOD_S = 0.1


@functools.lru_cache(maxsize=256)
def _decode(data: str) -> dict:
    """Parse one acknowledgement (cached: every member that subscribes it parses the same text; read-only)."""
    return json.loads(data)


def untracked_topics() -> set[str]:
    """Return the topic names the barrier never counts (``/clock``, ``/lockstep/ack``, ...)."""
    return set(_NOT_COUNTED)


def ack_topic(name: str) -> str:
    """Return the topic of one member's step acknowledgements, ``/lockstep/ack/<node name>``."""
    return f"{contract.LOCKSTEP.name}/{name}"


def _counted(topic: str) -> bool:
    return topic not in _NOT_COUNTED and not topic.startswith(contract.LOCKSTEP.name + "/")


def encode(name: str, stage: int, t_ns: int, counts: dict, **extra) -> str:
    """Return the JSON text of one acknowledgement (``t_ns = -1``: hello)."""
    doc = {"n": name, "s": int(stage), "t": int(t_ns), "c": counts}
    doc.update(extra)
    return json.dumps(doc, separators=(",", ":"))


class _Peer:
    __slots__ = ("name", "stage", "last_t", "counts", "ready", "publishes", "subscribes", "listens")

    def __init__(self, name: str, stage: int):
        self.name = name
        self.stage = stage
        self.last_t = _HELLO - 1  # nothing heard
        self.counts: dict[int, dict[str, int]] = {}  # t_ns -> message counts at that acknowledgement
        self.ready = False
        self.publishes: set[str] = set()
        self.subscribes: set[str] = set()
        self.listens: set[str] = set()  # members whose acknowledgements it subscribes


class StepBook:
    """Bookkeeping of the barrier for one node (pure: no ROS).

    Parameters
    ----------
    name : str
        This node's name.
    stage : int
        This node's stage (0: the coordinator).

    Notes
    -----
    :meth:`on_ack` takes every acknowledgement heard, :meth:`taken` every message the node's
    subscriptions took; :meth:`missing` says what the current step still waits for (see the module
    docstring), empty when its inputs are complete.
    """

    def __init__(self, name: str, stage: int):
        self.name = name
        self.stage = int(stage)
        self.peers: dict[str, _Peer] = {}
        self.expect: list[str] | None = None  # from the coordinator's hello (the coordinator: its own)
        self.coordinator: str | None = None
        self.current: int | None = None  # announced step not yet acknowledged [ns]
        self.done = _HELLO  # last step acknowledged [ns]
        self.received: dict[str, int] = {}  # topic -> messages taken
        self.subscribed: set[str] = set()
        self.own: dict[str, int] = {}  # messages this node published (it may hear itself)
        self._want_step: int | None = None  # the step whose wanted counts are in _want
        self._want: dict[str, int] = {}
        self._version = 0  # bumped when what producers() depends on changes
        self._producers: tuple | None = None  # (key, names): producers() of that key

    # ---------------------------------------------------------------- input
    def on_ack(self, doc: dict) -> bool:
        """Take one acknowledgement; return True if it announced a new step (participants only)."""
        name = str(doc["n"])
        if name == self.name:
            return False
        peer = self.peers.get(name)
        if peer is None:
            peer = self.peers[name] = _Peer(name, int(doc["s"]))
            self._version += 1
        stage = int(doc["s"])
        if stage != peer.stage:
            peer.stage = stage
            self._version += 1
        t = int(doc["t"])
        counts = {str(k): int(v) for k, v in doc.get("c", {}).items()}
        known = len(peer.publishes)
        peer.publishes.update(counts)
        if len(peer.publishes) != known:
            self._version += 1
        if t == _HELLO:
            self._version += 1
            peer.ready = bool(doc.get("r", False))
            peer.subscribes = {str(u) for u in doc.get("u", [])}
            peer.listens = {str(a) for a in doc.get("a", [])}
            if "e" in doc:
                self.coordinator = name
                if self.stage != 0:
                    self.expect = [str(e) for e in doc["e"]]
            if peer.last_t < _HELLO:
                peer.last_t = _HELLO
            return False
        if t <= peer.last_t:
            return False  # a repeated announcement (the coordinator's nudge)
        peer.last_t = t
        peer.counts[t] = counts
        self._want_step = None
        if len(peer.counts) > 4:
            for old in sorted(peer.counts)[:-4]:
                del peer.counts[old]
        if peer.stage == 0 and self.stage != 0 and t > self.done and self.current != t:
            if self.coordinator != name:
                self._version += 1
            self.coordinator = name
            self.current = t
            return True
        return False

    def taken(self, topic: str, n: int = 1) -> None:
        """Count ``n`` messages a subscription of this node took from ``topic``."""
        self.received[topic] = self.received.get(topic, 0) + n

    # ---------------------------------------------------------------- queries
    def participants(self) -> list[str]:
        """Return the names this node waits for (the expected participants and the coordinator, not itself)."""
        names = list(self.expect or [])
        if self.coordinator is not None and self.coordinator not in names:
            names.append(self.coordinator)
        return [n for n in names if n != self.name]

    def heard_everyone(self) -> bool:
        """Return True when a hello (or more) of every participant has been heard."""
        return self.expect is not None and all(n in self.peers for n in self.participants())

    def producers(self) -> list[str]:
        """Return the members whose acknowledgements this node needs.

        The coordinator needs everyone's; a participant the coordinator's and those of every
        participant that publishes a topic it subscribes.  (Kept until a hello, a new peer or
        topic, or a change of the subscribed set: it is asked several times in every step.)
        """
        key = (self._version, id(self.subscribed), len(self.subscribed), self.coordinator, id(self.expect))
        if self._producers is not None and self._producers[0] == key:
            return list(self._producers[1])
        names = self.participants()
        if self.stage != 0:
            names = [
                n
                for n in names
                if n == self.coordinator or (n in self.peers and self.peers[n].publishes & self.subscribed)
            ]
        self._producers = (key, tuple(names))
        return names

    def listeners_of_me(self) -> int:
        """Return the number of participants that subscribe this node's acknowledgements."""
        names = set(self.participants())
        return sum(1 for p in self.peers.values() if p.name in names and self.name in p.listens)

    def publishers_of(self, topic: str) -> int:
        """Return the number of participants (other than this node) that publish ``topic``."""
        names = set(self.participants())
        return sum(1 for p in self.peers.values() if p.name in names and topic in p.publishes)

    def subscribers_of(self, topic: str) -> int:
        """Return the number of participants (other than this node) that subscribe ``topic``."""
        names = set(self.participants())
        return sum(1 for p in self.peers.values() if p.name in names and topic in p.subscribes)

    def _need_t(self, peer: _Peer, step: int) -> int:
        if self.stage == 0:
            return step  # the coordinator needs everyone's acknowledgement of the step it published
        return step if peer.stage < self.stage else self.done

    def missing(self, step: int | None = None) -> list[str]:
        """Describe what the step still waits for (empty when its inputs are complete)."""
        step = self.current if step is None else step
        if step is None:
            return ["no step announced"]
        if self.stage != 0 and self.expect is None:
            return ["the coordinator's hello"]
        out = []
        want = {t: self.own.get(t, 0) for t in self.subscribed}  # a node may hear itself
        for name in self.producers():
            peer = self.peers.get(name)
            if peer is None:
                out.append(f"{name}: never heard")
                continue
            need = self._need_t(peer, step)
            if peer.last_t < need:
                out.append(f"{name}: acknowledgement of t = {need * 1e-9:.3f} s")
                continue
            counts = peer.counts.get(need, {})  # nothing counted before the first step
            for topic in self.subscribed:
                want[topic] += counts.get(topic, 0)
        for topic in sorted(want):
            have = self.received.get(topic, 0)
            if have < want[topic]:
                out.append(f"{topic}: {have} of {want[topic]} messages taken")
        return out

    def inputs_complete(self, step: int | None = None) -> bool:
        """Return True when everything the step depends on has been acknowledged and taken.

        The fast path of :meth:`missing`: the counts wanted are summed once per step, when the last
        acknowledgement it needs arrives; then only the taken counts are compared.
        """
        step = self.current if step is None else step
        if step is None or (self.stage != 0 and self.expect is None):
            return False
        if self._want_step != step:
            want = dict.fromkeys(self.subscribed, 0)
            for name in self.producers():
                peer = self.peers.get(name)
                if peer is None:
                    return False
                need = self._need_t(peer, step)
                if peer.last_t < need:
                    return False
                counts = peer.counts.get(need, {})
                for topic in self.subscribed:
                    want[topic] += counts.get(topic, 0)
            self._want_step, self._want = step, want
        received, own = self.received, self.own
        for topic, n in self._want.items():
            if received.get(topic, 0) < n + own.get(topic, 0):
                return False
        return True


def quiet_qos_events(node) -> None:
    """Create the node's future publishers and subscriptions without rclpy's default QoS event handlers.

    rclpy adds two event handlers (incompatible QoS and incompatible type, which only log a warning)
    to every publisher and subscription created without ``event_callbacks``; each is a waitable the
    executor polls in every wait.  Explicit ``event_callbacks`` (e.g. the recorder's message-lost
    counter) are kept; entities created before the call keep theirs.
    """
    if getattr(node, "_lambda_quiet_qos", False):
        return
    node._lambda_quiet_qos = True
    intra.attach(node)  # a composed graph's in-process delivery, if its context has one
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks

    make_pub, make_sub = node.create_publisher, node.create_subscription

    def create_publisher(*args, **kwargs):
        if kwargs.get("event_callbacks") is None:
            kwargs["event_callbacks"] = PublisherEventCallbacks(use_default_callbacks=False)
        return make_pub(*args, **kwargs)

    def create_subscription(*args, **kwargs):
        if kwargs.get("event_callbacks") is None:
            kwargs["event_callbacks"] = SubscriptionEventCallbacks(use_default_callbacks=False)
        return make_sub(*args, **kwargs)

    node.create_publisher = create_publisher
    node.create_subscription = create_subscription


def _declare_flag(node) -> bool:
    from rcl_interfaces.msg import ParameterDescriptor

    if not node.has_parameter(PARAM):
        desc = ParameterDescriptor(
            description="lock-step barrier on simulated time (lambda_common.lockstep); set at start only",
            read_only=True,
        )
        node.declare_parameter(PARAM, False, desc)
    return node.get_parameter(PARAM).value is True


class _Barrier:
    """What participants and the coordinator share: the lock-step topic, counts and the wrappers."""

    def __init__(self, node, stage: int, enabled: bool | None, track_subscriptions: bool = True):
        self.node = node
        quiet_qos_events(node)
        self.enabled = _declare_flag(node) if enabled is None else bool(enabled)
        self.book = StepBook(node.get_name(), stage)
        self.started = False
        self._sent: dict[str, int] = {}
        self._held: list[tuple[Callable, object, str]] = []  # publishes before the start
        self._pubs: list = []
        self._subs: list = []
        self._track = bool(track_subscriptions)
        self._lock = threading.RLock()
        if not self.enabled:
            return
        from std_msgs.msg import String

        self._string = String
        topic = contract.LOCKSTEP
        self._qos = contract.qos_profile(topic)
        self._make_sub = node.create_subscription
        # hellos on the shared topic; step acknowledgements on this member's own topic, subscribed
        # only by the members that need them (the coordinator: everyone's; see StepBook.producers)
        self._pub = node.create_publisher(String, topic.name, self._qos)
        self._sub = node.create_subscription(String, topic.name, self._on_ack_msg, self._qos)
        self._ack_pub = node.create_publisher(String, ack_topic(self.book.name), self._qos)
        self._ack_subs: dict[str, object] = {}
        for pub in list(node.publishers):
            self._count_publisher(pub)
        make_pub = node.create_publisher

        def create_publisher(*args, **kwargs):
            pub = make_pub(*args, **kwargs)
            self._count_publisher(pub)
            return pub

        node.create_publisher = create_publisher
        if track_subscriptions:
            for sub in list(node.subscriptions):
                self._track_subscription(sub)
            make_sub = node.create_subscription

            def create_subscription(*args, **kwargs):
                sub = make_sub(*args, **kwargs)
                self._track_subscription(sub)
                return sub

            node.create_subscription = create_subscription

    # ---------------------------------------------------------------- counting
    def _count_publisher(self, pub) -> None:
        topic = pub.topic_name
        if not _counted(topic):
            return
        with self._lock:
            self._sent.setdefault(topic, 0)
            self._pubs.append(pub)
        publish = pub.publish

        def counted(msg):
            with self._lock:
                if not self.started:  # held until every reader is matched (see the module docstring)
                    self._held.append((publish, copy.deepcopy(msg), topic))
                    return
                self._sent[topic] += 1
                self.book.own[topic] = self._sent[topic]
            publish(msg)

        pub.publish = counted

    def _release_held(self) -> None:
        """Mark the run started and send what was held, in order (under the lock's protection)."""
        with self._lock:
            self.started = True
            held, self._held = self._held, []
            for _publish, _msg, topic in held:
                self._sent[topic] += 1
                self.book.own[topic] = self._sent[topic]
        for publish, msg, _topic in held:
            publish(msg)

    def _track_subscription(self, sub) -> None:
        topic = sub.topic_name
        if not _counted(topic):
            return
        self.book.subscribed.add(topic)
        self._subs.append(sub)
        callback, with_info = sub.callback, sub._callback_type.name == "WithMessageInfo"

        if with_info:

            def tracked_info(msg, info):
                callback(msg, info)
                self.taken(topic)

            sub.callback = tracked_info
        else:

            def tracked(msg):
                callback(msg)
                self.taken(topic)

            sub.callback = tracked

    def taken(self, topic: str, n: int = 1) -> None:
        """Count messages the node took from ``topic`` (nodes that take messages themselves)."""
        with self._lock:
            self.book.taken(topic, n)
        self._changed()

    def counts(self) -> dict[str, int]:
        """Return the messages sent so far per counted topic (what acknowledgements carry)."""
        with self._lock:
            return dict(self._sent)

    def _publish(self, t_ns: int, **extra) -> None:
        pub = self._pub if t_ns == _HELLO else self._ack_pub
        pub.publish(self._string(data=encode(self.book.name, self.book.stage, t_ns, self.counts(), **extra)))

    def _on_ack_msg(self, msg) -> None:
        try:
            doc = _decode(msg.data)
            with self._lock:
                new = self.book.on_ack(doc)
        except (ValueError, KeyError, TypeError):
            return  # not ours
        if doc.get("t") == _HELLO:
            self._listen()
        self._after_ack(new)

    def _listen(self) -> None:
        """Subscribe the acknowledgements of every member this node needs (before the start)."""
        if self.started:
            return
        self._refresh_subscribed()
        with self._lock:
            names = [n for n in self.book.producers() if n not in self._ack_subs]
        for name in names:
            self._ack_subs[name] = self._make_sub(self._string, ack_topic(name), self._on_ack_msg, self._qos)

    def _after_ack(self, new_step: bool) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _changed(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _entities(self):
        """Return the node's counted subscriptions and publishers now (destroyed ones are gone)."""
        node = self.node
        subs = [s for s in node.subscriptions if _counted(s.topic_name)]
        pubs = [p for p in node.publishers if _counted(p.topic_name)]
        return subs, pubs

    def _counts_takes(self, sub) -> bool:
        """Return whether the step waits for what ``sub`` takes.

        A wrapped subscription, or any counted one of a node that counts its takes itself
        (``track_subscriptions=False``, the recorder: without its topics the step waited for nothing
        but the coordinator, and the recorder labelled a message that came after its acknowledgement
        with the next step's time).
        """
        return sub in self._subs or not self._track

    def _refresh_subscribed(self) -> None:
        """Before the start: the subscribed topics are the node's current subscriptions."""
        subs, _ = self._entities()
        with self._lock:
            if not self.started:
                self.book.subscribed = {s.topic_name for s in subs if self._counts_takes(s)}

    def _matched(self) -> bool:
        """Every counted topic is matched both ways with every participant that uses it."""
        book = self.book
        if not book.heard_everyone():
            return False
        everyone = len(book.participants()) + 1  # the others and this node itself
        try:
            if self._sub.get_publisher_count() < everyone or self._pub.get_subscription_count() < everyone:
                return False
            if any(n not in self._ack_subs for n in book.producers()):
                return False
            if any(sub.get_publisher_count() < 1 for sub in self._ack_subs.values()):
                return False
            if self._ack_pub.get_subscription_count() < book.listeners_of_me():
                return False
            subs, pubs = self._entities()
            for sub in subs:
                if self._counts_takes(sub) and sub.get_publisher_count() < book.publishers_of(sub.topic_name):
                    return False
            for pub in pubs:
                if pub.get_subscription_count() < book.subscribers_of(pub.topic_name):
                    return False
        except Exception:  # destroyed meanwhile: not ready (yet)
            return False
        return True

    def _hello_extra(self) -> dict:
        self._listen()
        with self._lock:
            return {"u": sorted(self.book.subscribed), "a": sorted(self._ack_subs)}


class Participant(_Barrier):
    """A node's side of the barrier (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        The node; call right after ``super().__init__`` so that everything it creates is seen.
    stage : int
        Its stage (1, 2, ... or :data:`LAST`); nodes exchanging data must be at different stages.
    ready : callable, optional
        Extra start condition (e.g. ``lambda: self._active`` for a lifecycle node).
    enabled : bool, optional
        Override of the ``lockstep`` parameter (tests).
    track_subscriptions : bool
        Wrap the node's subscription callbacks to count what they took (default).  A node that
        takes messages itself (the recorder) passes False and calls :meth:`taken` for every message
        it takes: each step then waits until it took what its producers counted on every topic it
        subscribes.

    Attributes
    ----------
    enabled : bool
        Lock-step on (the ``lockstep`` parameter).
    """

    def __init__(
        self,
        node,
        stage: int,
        *,
        ready: Callable[[], bool] | None = None,
        enabled: bool | None = None,
        track_subscriptions: bool = True,
    ):
        super().__init__(node, stage, enabled, track_subscriptions)
        self._ready_fn = ready
        self._deferred: list[Callable[[], None]] = []
        self._late: list[tuple[int, Callable[[], None]]] = []  # (due [ns], callback): see _redispatched
        #: Timer dispatches rclpy repeated at one clock time (each held until the period it took away).
        self.redispatched = 0
        self._gated: list = []
        self._checking = False
        self._again = False
        self._on_step: list[Callable[[int], None]] = []
        if not self.enabled:
            return
        from rclpy.clock import Clock, ClockType, JumpThreshold
        from rclpy.duration import Duration

        for tmr in list(node.timers):
            self._gate_timer(tmr)
        make_timer = node.create_timer

        def create_timer(*args, **kwargs):
            tmr = make_timer(*args, **kwargs)
            self._gate_timer(tmr)
            return tmr

        node.create_timer = create_timer
        threshold = JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None, on_clock_change=False)
        self._jump = node.get_clock().create_jump_callback(threshold, post_callback=lambda _j: self.check())
        self._hello_timer = make_timer(_HELLO_PERIOD_S, self._hello, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---------------------------------------------------------------- wrappers
    def _gate_timer(self, tmr) -> None:
        from rclpy.clock import ClockType

        if tmr.clock.clock_type != ClockType.ROS_TIME:
            return  # wall-clock timers are not step work
        callback = tmr.callback
        self._gated.append(tmr)
        last = [None]  # node clock at the timer's last dispatch [ns]

        def gated():
            t_ns = self.node.get_clock().now().nanoseconds
            with self._lock:
                if t_ns == last[0]:  # dispatched twice at one time: see _redispatched
                    self._redispatched(tmr, t_ns, callback)
                    return
                last[0] = t_ns
                now = self.book.current is not None and self.book.inputs_complete()
                if not now:
                    self._deferred.append(callback)
            if now:
                callback()
                self.check()

        tmr.callback = gated

    def _redispatched(self, tmr, t_ns: int, callback: Callable[[], None]) -> None:
        """Hold the period rclpy took from a timer it dispatched twice at one clock time (under the lock).

        rclpy's EventsExecutor (Jazzy) enqueues a dispatch for every ready timer each time it
        updates a clock's timers, without looking whether one is queued already; it updates on
        every jump of the clock and after the last dispatch.  When a ``/clock`` sample's event was
        queued before a timer's dispatch and takes the next step's time once that dispatch's step
        is complete (depth 1: the simulator's repeated ``/clock`` in a composed graph, whose next
        step is published from the last acknowledgement's callback), two updates find the timer
        ready and it is dispatched twice; each ``rcl_timer_call`` moves it one period on, so it
        would run twice at ``t_k`` and not at ``t_{k+1}``.  The second dispatch is that skipped
        period: it waits for its time (now + time to the next call - period) and runs then.
        """
        try:
            left = tmr.time_until_next_call()
            period = int(tmr.timer_period_ns)
        except Exception:  # destroyed meanwhile
            return
        if left is not None:
            self._late.append((t_ns + int(left) - period, callback))
            self.redispatched += 1

    def _take_late(self) -> None:
        """Move the held periods whose time has come to the deferred callbacks (under the lock)."""
        if not self._late:
            return
        t_ns = self.node.get_clock().now().nanoseconds
        due = [item for item in self._late if item[0] <= t_ns]
        if due:
            self._late = [item for item in self._late if item[0] > t_ns]
            self._deferred.extend(callback for _t, callback in sorted(due, key=lambda item: item[0]))

    def _changed(self) -> None:
        self.check()

    # ---------------------------------------------------------------- API
    def on_step(self, callback: Callable[[int], None]) -> None:
        """Call ``callback(t_ns)`` when a step is announced (before its work; e.g. the recorder's log time)."""
        self._on_step.append(callback)

    @property
    def step_ns(self) -> int | None:
        """The step being worked on [ns of simulated time], None between steps or when off."""
        return self.book.current

    def waiting_for(self) -> list[str]:
        """Return what the current step still waits for (diagnostics)."""
        with self._lock:
            return self.book.missing()

    def _hello(self) -> None:
        if self.started:
            self._hello_timer.cancel()
            return
        with self._lock:
            ready = self._matched()
        if ready and self._ready_fn is not None:
            try:
                ready = bool(self._ready_fn())
            except Exception:
                ready = False
        self._publish(_HELLO, r=ready, **self._hello_extra())

    def _after_ack(self, new_step: bool) -> None:
        if new_step:
            if not self.started:
                self._release_held()
            for cb in self._on_step:
                cb(self.book.current)
        self.check()

    def check(self) -> None:
        """Run held timer callbacks and acknowledge the step once it is complete (idempotent)."""
        if not self.enabled:
            return
        with self._lock:
            if self._checking:
                self._again = True
                return
            self._checking = True
        try:
            while True:
                with self._lock:
                    self._again = False
                    step = self.book.current
                    if step is None or not self.book.inputs_complete():
                        return
                    self._take_late()
                    deferred, self._deferred = self._deferred, []
                for callback in deferred:
                    callback()
                with self._lock:
                    self._take_late()
                    if self._deferred or self._again:
                        continue
                    if self.node.get_clock().now().nanoseconds < step:
                        return  # /clock of this step not processed yet: its timers have not fired
                    if self._timer_due():
                        return  # the executor runs it, and it checks again
                    self.book.done, self.book.current = step, None
                self._publish(step)
                return
        finally:
            with self._lock:
                self._checking = False
                again = self._again
            if again:
                self.check()

    def _timer_due(self) -> bool:
        for tmr in list(self._gated):
            try:
                if tmr.is_canceled():
                    continue
                left = tmr.time_until_next_call()
            except Exception:  # destroyed
                self._gated.remove(tmr)
                continue
            if left is not None and left <= 0:
                return True
        return False


class Coordinator(_Barrier):
    """The simulator's side of the barrier: waits for every participant before the next step.

    Parameters
    ----------
    node : rclpy.node.Node
        The simulator node.
    participants : list of str
        Node names to wait for (empty: no barrier, ``enabled`` False).
    on_complete : callable
        Called (from the callback that completed it) when the announced step is complete.
    """

    def __init__(self, node, participants: list[str], on_complete: Callable[[], None]):
        super().__init__(node, 0, enabled=bool(participants))
        self.book.expect = list(participants)
        self._on_complete = on_complete
        self._announced: int | None = None
        self._announced_at = 0.0
        self._complete = False

    def _changed(self) -> None:
        self._check()

    def hello(self) -> None:
        """Announce the expected participants (call periodically until the first step)."""
        self._publish(_HELLO, e=self.book.expect, r=True, **self._hello_extra())

    def ready(self) -> bool:
        """Return True when every expected participant is ready and the simulator's topics are matched."""
        with self._lock:
            for name in self.book.expect:
                peer = self.book.peers.get(name)
                if peer is None or not peer.ready:
                    return False
            return self._matched()

    def not_ready(self) -> list[str]:
        """Return the names of the expected participants not (yet) ready."""
        with self._lock:
            return [n for n in self.book.expect if not getattr(self.book.peers.get(n), "ready", False)]

    def begin(self) -> None:
        """Call before publishing a step's outputs: the first one starts the run (held messages go out)."""
        if not self.started:
            self._release_held()

    def announce(self, t_ns: int) -> None:
        """Acknowledge step ``t_ns`` after publishing ``/clock`` and the outputs (starts the step)."""
        self.begin()
        with self._lock:
            self._announced = int(t_ns)
            self._announced_at = time.monotonic()
            self._complete = False
        self._publish(int(t_ns))
        self._check()

    def repeat(self) -> None:
        """Publish the announcement again (a nudge after a lost ``/clock``; participants ignore repeats)."""
        if self._announced is not None:
            self._publish(self._announced)

    def complete(self) -> bool:
        """Return True when every participant acknowledged the announced step and its inputs were taken."""
        with self._lock:
            return self._announced is not None and self.book.inputs_complete(self._announced)

    def missing(self) -> list[str]:
        """Return what the announced step still waits for."""
        with self._lock:
            return self.book.missing(self._announced) if self._announced is not None else ["not started"]

    def waited_s(self) -> float:
        """Return the wall time since the announcement [s]."""
        return time.monotonic() - self._announced_at

    def _after_ack(self, new_step: bool) -> None:
        self._check()

    def _check(self) -> None:
        with self._lock:
            if self._complete or self._announced is None or not self.book.inputs_complete(self._announced):
                return
            self._complete = True
        self._on_complete()
