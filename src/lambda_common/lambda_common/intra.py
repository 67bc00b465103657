"""Intra-process delivery for a composed graph: nodes of one context exchange messages without DDS.

rclpy has no intra-process communication (rclcpp's ``use_intra_process_comms``): every message a
node publishes is converted to C, serialised, handed to DDS, taken by the executor and converted
back, even when publisher and subscriber share a process.  In the composed experiment graph (every
node on one executor, :func:`lambda_experiments.graph_run.run_composed`) that is most of the cost
of a period.  A :class:`Bus` enabled on the graph's context before the nodes are made gives it the
rclcpp behaviour:

* a publication goes **in-process** when every subscription DDS has matched to its publisher is a
  subscription of a node on the bus (and the bus is open, the publishing thread is the one that
  drains the bus, and the topic is volatile): each such subscription gets its own copy of the
  message (typed subscriptions a field-by-field copy, raw ones the serialised bytes), queued in
  publication order;
* otherwise it goes through DDS, and DDS delivers it to everyone (the local subscriptions
  included), so nothing arrives twice.  A remote reader (the runner's monitor, a live view, a
  ``ros2 topic echo``), a bare rcl subscription the executor does not know (e.g.
  :class:`lambda_common.latest.LatestInput`'s polled reader), a transient-local topic (a late
  joiner must get the last sample from DDS), ``/clock`` (:data:`DDS_ONLY`) or a publication from
  another thread therefore change nothing for anyone.

The spinning thread calls :meth:`Bus.drain` after every ``spin_once`` (:func:`spin`): the queue is
empty whenever the executor waits, so nothing is held back, and the callbacks run in the order the
messages were published.  Nothing is dropped (a subscription's ``depth`` is not applied: the queue
is drained before the executor's next event).  The graph's entities stay what they are (every
publisher and subscription exists in DDS, counts and graph queries are unchanged), so lock-step
readiness and ``ros2 node info`` see the same graph whichever way a message travels.

While the graph stops (:attr:`Bus.stopping`) a publication goes both ways, so what a node sends
on its way out (the controller's safe 0 V) reaches the recorder and any reader outside.

The bookkeeping has no ROS in it (duck-typed publishers and subscriptions); rclpy's and rosbags'
serialisation are imported only for raw subscriptions and serialised publications.
"""

from __future__ import annotations

import array
import struct
import sys
import threading
import time
import weakref
from collections import deque
from collections.abc import Callable

from lambda_common import contract
from lambda_common.cdr import CDR_LE_HEADER, scalar_value

__all__ = ["Bus", "attach", "bus_for", "copy_message", "enable", "spin"]

_BUSES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: Topics that always go through DDS.  ``/clock``: a time source fed from :meth:`Bus.drain`
#: instead of an executor callback made rclpy's EventsExecutor call a node's sim-time timer twice
#: at one time (the second call skipping the next period), observed in the lock-step graph.  (A
#: late /clock event through DDS does it too; :meth:`lambda_common.lockstep.Participant._redispatched`
#: holds such a second call until the period it took away.)
DDS_ONLY = frozenset({contract.CLOCK.name})


def enable(context) -> Bus:
    """Open a :class:`Bus` for ``context`` (an ``rclpy.Context``); nodes made on it afterwards join it."""
    bus = _BUSES.get(context)
    if bus is None:
        bus = _BUSES[context] = Bus()
    bus.opened = True
    return bus


def bus_for(context) -> Bus | None:
    """Return the bus enabled for ``context``, or None (the usual case: separate processes)."""
    try:
        return _BUSES.get(context)
    except TypeError:  # not weak-referenceable (a test double)
        return None


def attach(node) -> Bus | None:
    """Join ``node`` to its context's bus, if one is enabled (:func:`lambda_common.lockstep.quiet_qos_events` calls it).

    The node's existing subscriptions and every publisher and subscription it creates afterwards
    use the bus (but not on :data:`DDS_ONLY` topics: its time source's ``/clock``); its existing
    publishers (``/rosout``, ``/parameter_events``) keep DDS.
    """
    bus = bus_for(getattr(node, "context", None))
    if bus is None or getattr(node, "_lambda_intra", None) is bus:
        return bus
    node._lambda_intra = bus
    for sub in list(node.subscriptions):
        bus.add_subscription(sub)
    make_pub, make_sub = node.create_publisher, node.create_subscription
    destroy_sub = node.destroy_subscription

    def create_publisher(*args, **kwargs):
        pub = make_pub(*args, **kwargs)
        bus.add_publisher(pub)
        return pub

    def create_subscription(*args, **kwargs):
        sub = make_sub(*args, **kwargs)
        bus.add_subscription(sub)
        return sub

    def destroy_subscription(sub):
        bus.remove_subscription(sub)
        return destroy_sub(sub)

    node.create_publisher, node.create_subscription = create_publisher, create_subscription
    node.destroy_subscription = destroy_subscription
    return bus


def spin(executor, bus: Bus | None, stop: threading.Event, period_s: float = 0.1, on_exception=None) -> None:
    """Spin ``executor`` and drain ``bus`` after every event until ``stop`` is set or the context ends.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Executor with the graph's nodes.
    bus : Bus or None
        The context's bus (None: plain spinning).
    stop : threading.Event
        Ends the loop.
    period_s : float
        Longest wait of one ``spin_once`` [s].
    on_exception : callable, optional
        ``on_exception(exc) -> keep_spinning`` for an exception a callback raised.
    """
    from lambda_common.runtime import spin_until_shutdown

    if bus is None:
        spin_until_shutdown(executor, stop, period_s, on_exception)
        return
    bus.owner = threading.get_ident()
    try:
        # what a drain left (a flood: see Bus.DRAIN_LIMIT) waits for no event
        spin_until_shutdown(executor, stop, period_s, on_exception, after_event=bus.drain, work_left=bus.pending)
    finally:
        bus.owner = None


class Bus:
    """In-process queue of one context's publications (see the module docstring).

    Attributes
    ----------
    opened : bool
        Publications may go in-process (False: everything through DDS, e.g. while the graph stops).
    owner : int or None
        Thread that drains the queue (:func:`spin`); publications from other threads use DDS.
    stopping : bool
        The graph stops and nothing spins any more: a publication goes to the bus's subscriptions
        *and* through DDS (to any reader outside; the local subscriptions never take the DDS copy),
        so e.g. the controller's safe 0 V reaches both the recorder and a remote gateway.
    delivered, via_dds : int
        Publications delivered in-process, and publications of bus publishers that went to DDS.
    """

    #: Wall time between two reads of a publisher's matched-reader count [s].
    GRAPH_REFRESH_S = 0.25
    #: Deliveries of one :meth:`drain` at most: callbacks that publish to each other without end (a
    #: flood) still let the executor run the nodes' timers (watchdogs) and services in between.
    DRAIN_LIMIT = 2000

    def __init__(self):
        self.opened = False
        self.stopping = False
        self.owner: int | None = None
        self._subs: dict[str, list] = {}
        self._queue: deque = deque()
        self._draining = False
        self._lock = threading.Lock()
        self._counts: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self.delivered = 0
        self.via_dds = 0

    # ------------------------------------------------------------------ membership
    def add_subscription(self, sub) -> None:
        """Deliver ``sub``'s topic to it from the bus (``/clock`` excepted)."""
        if sub.topic_name in DDS_ONLY:
            return
        entry = (sub, bool(getattr(sub, "raw", False)), _with_info(sub))
        with self._lock:
            self._subs.setdefault(sub.topic_name, []).append(entry)
            self._counts.clear()

    def remove_subscription(self, sub) -> None:
        """Stop delivering to ``sub`` (it is being destroyed)."""
        with self._lock:
            entries = self._subs.get(sub.topic_name, [])
            entries[:] = [e for e in entries if e[0] is not sub]
            self._counts.clear()  # DDS's counts change with it: read them again

    def add_publisher(self, pub) -> None:
        """Route ``pub.publish`` through the bus (volatile topics only)."""
        if _transient_local(pub) or pub.topic_name in DDS_ONLY:
            return
        dds_publish = pub.publish
        topic = pub.topic_name

        def publish(msg):
            if not self._local_publish(pub, topic, msg) or self.stopping:
                self.via_dds += 1
                dds_publish(msg)

        pub.publish = publish

    # ------------------------------------------------------------------ delivery
    def _local_publish(self, pub, topic: str, msg) -> bool:
        if not self.opened or self.owner != threading.get_ident():
            return False
        subs = self._subs.get(topic)
        if not subs:
            return False
        if self._readers(pub) > len(subs) and not self.stopping:
            return False  # a reader outside the bus: DDS delivers to everyone
        serialised = msg if isinstance(msg, (bytes, bytearray, memoryview)) else None
        try:
            items = []
            for entry in subs:
                sub, raw, _info = entry
                if raw:
                    if serialised is None:
                        serialised = _serialize(msg)
                    items.append((entry, bytes(serialised)))
                elif serialised is not None and msg is serialised:
                    items.append((entry, _deserialize(bytes(serialised), sub.msg_type)))
                else:
                    items.append((entry, copy_message(msg)))
        except Exception:  # a type the copy or the serialiser cannot handle: DDS does it
            return False
        self._queue.extend(items)
        self.delivered += 1
        return True

    def _readers(self, pub) -> int:
        """Subscriptions DDS matched to ``pub``, re-read every :attr:`GRAPH_REFRESH_S` of wall time.

        The count changes only when a reader comes or goes; a reader that appears is served by DDS
        from the next refresh on (a volatile topic's new reader misses what came before it in any
        case).  A publisher that cannot be asked counts as having a reader outside.
        """
        now = time.monotonic()
        cached = self._counts.get(pub)
        if cached is not None and now - cached[1] < self.GRAPH_REFRESH_S:
            return cached[0]
        try:
            n = int(pub.get_subscription_count())
        except Exception:
            n = 1 << 30
        self._counts[pub] = (n, now)
        return n

    @property
    def delivering(self) -> bool:
        """True while :meth:`drain` runs a callback (e.g. the recorder skips its DDS backlog take)."""
        return self._draining

    def pending(self) -> int:
        """Return the number of deliveries queued."""
        return len(self._queue)

    def drain(self) -> None:
        """Run the queued subscription callbacks in publication order, including what they publish.

        At most :attr:`DRAIN_LIMIT` deliveries; an exception from a callback propagates (as from
        ``spin_once``).  What is still queued is delivered by the next call.
        """
        if self._draining:
            return  # a callback of this drain published: the loop below takes it
        self._draining = True
        queue = self._queue
        budget = self.DRAIN_LIMIT
        try:
            while queue and budget > 0:
                budget -= 1
                (sub, _raw, with_info), msg = queue.popleft()
                if with_info:
                    sub.callback(msg, {"source_timestamp": 0, "received_timestamp": 0})
                else:
                    sub.callback(msg)
        finally:
            self._draining = False


def _transient_local(pub) -> bool:
    try:
        from rclpy.qos import DurabilityPolicy

        return pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    except Exception:
        return False


def _with_info(sub) -> bool:
    kind = getattr(sub, "_callback_type", None)
    return getattr(kind, "name", "") == "WithMessageInfo"


_SERDES: list = []
#: Serialiser per message class (:func:`serialize`).
_SERIALIZERS: dict[type, Callable] = {}


def _serdes():
    if not _SERDES:
        from rclpy.serialization import deserialize_message, serialize_message

        _SERDES[:] = [serialize_message, deserialize_message]
    return _SERDES


def serialize(msg) -> bytes:
    """Return the CDR bytes of an rclpy message exactly as DDS delivers them to a raw subscription.

    rclpy's ``serialize_message`` (rmw_fastrtps ``rmw_serialize`` in Jazzy) returns the *estimated*
    size: a message with an empty sequence of doubles (the applied EM command's ``JointState``) gets
    trailing bytes of uninitialised memory, which rosbags refuses ("CDR message size mismatch"),
    and padding is not zeroed.  So ``std_msgs/Float64`` is packed directly (header and
    little-endian double), and other types go through rosbags' CDR serialiser (the typestore of
    the ROS 2 distribution, on a read-only view of the message's fields); a type rosbags does not
    know falls back to rclpy.
    """
    cls = type(msg)
    fn = _SERIALIZERS.get(cls)
    if fn is None:
        fn = _SERIALIZERS[cls] = _make_serializer(cls)
    return fn(msg)


_serialize = serialize


def _make_serializer(cls) -> Callable:
    module = cls.__module__.split(".")
    typename = f"{module[0]}/{module[1]}/{cls.__name__}" if len(module) >= 2 else cls.__name__
    if typename == "std_msgs/msg/Float64" and sys.byteorder == "little":
        pack = struct.Struct("<d").pack
        return lambda m: CDR_LE_HEADER + pack(m.data)
    try:
        from rosbags.typesys import Stores, get_typestore

        store = _STORE[0] if _STORE else _STORE.append(get_typestore(Stores.ROS2_JAZZY)) or _STORE[0]
        store.get_msgdef(typename)
        to_cdr = store.serialize_cdr
    except Exception:  # not a type rosbags knows: rclpy's (see above)
        fallback = _serdes()[0]
        return fallback

    def ser(m):
        return bytes(to_cdr(_view(m), typename))

    return ser


_STORE: list = []


class _View:
    """Attributes of a message under their field names, sequences as numpy arrays (what rosbags reads)."""


def _view_value(v):
    if isinstance(v, array.array):
        import numpy as np

        return np.frombuffer(v, dtype=v.typecode)  # the same memory, read-only
    if isinstance(v, list):
        return [_view_value(x) for x in v]
    if hasattr(type(v), "SLOT_TYPES"):
        return _view(v)
    return v


def _view(msg) -> _View:
    cls = type(msg)
    plan = _PLANS.get(cls)
    if plan is None:
        plan = _PLANS[cls] = _plan(cls)
    out = _View()
    d = out.__dict__
    for name, slot, kind in plan:
        v = getattr(msg, slot)
        d[name] = v if kind == 0 else _view(v) if kind == 1 else _view_value(v) if kind == 2 else scalar_value(v)
    return out



_PLANS: dict[type, list] = {}


def _plan(cls) -> list:
    """Return (field name, slot, kind) per field.

    Kinds: 0 immutable value, 1 nested message, 2 sequence or array, 3 ``byte``/``char`` scalar
    (e.g. ``DiagnosticStatus.level``).
    """
    from rosidl_parser.definition import AbstractGenericString, BasicType, NamespacedType

    slots = [s for s in cls.__slots__ if s != "_check_fields"]
    types = list(getattr(cls, "SLOT_TYPES", [None] * len(slots)))
    plan = []
    for slot, typ in zip(slots, types, strict=True):
        if isinstance(typ, BasicType) and typ.typename in ("byte", "char", "octet"):
            kind = 3
        elif isinstance(typ, (BasicType, AbstractGenericString)):
            kind = 0
        else:
            kind = 1 if isinstance(typ, NamespacedType) else 2
        plan.append((slot[1:], slot, kind))
    return plan


def _deserialize(data: bytes, msg_type):
    return (_SERDES or _serdes())[1](data, msg_type)


def copy_message(msg):
    """Return an independent copy of a ROS message (generated rosidl Python class), field by field.

    Much faster than :func:`copy.deepcopy` (which goes through ``__reduce_ex__`` and the field
    setters' checks): nested messages are copied recursively, ``array.array`` and numpy arrays
    copied, lists of messages copied element-wise; numbers, strings and bytes are immutable.

    Examples
    --------
    >>> from std_msgs.msg import Float64
    >>> a = Float64(data=1.5); b = copy_message(a); b.data = 2.0
    >>> a.data, b.data
    (1.5, 2.0)
    """
    cls = type(msg)
    copier = _COPIERS.get(cls)
    if copier is None:
        copier = _COPIERS[cls] = _make_copier(cls)
    return copier(msg)


_COPIERS: dict[type, Callable] = {}


def _copy_value(v):
    if isinstance(v, (float, int, str, bool, bytes)) or v is None:
        return v
    if isinstance(v, array.array):
        return v[:]
    if isinstance(v, list):
        return [_copy_value(x) for x in v]
    if hasattr(v, "copy") and type(v).__module__ == "numpy":
        return v.copy()
    if hasattr(type(v), "SLOT_TYPES"):
        return copy_message(v)
    import copy

    return copy.deepcopy(v)


def _make_copier(cls) -> Callable:
    slots = [s for s in getattr(cls, "__slots__", ()) if s != "_check_fields"]
    types = list(getattr(cls, "SLOT_TYPES", ()))
    if not slots or len(types) != len(slots):
        import copy

        return copy.deepcopy
    from rosidl_parser.definition import AbstractGenericString, BasicType

    # fields of basic and string types hold immutable values: assigned, not copied
    plain = [s for s, t in zip(slots, types, strict=True) if isinstance(t, (BasicType, AbstractGenericString))]
    nested = [s for s, t in zip(slots, types, strict=True) if not isinstance(t, (BasicType, AbstractGenericString))]
    new = object.__new__

    def copier(msg):
        out = new(cls)
        out._check_fields = getattr(msg, "_check_fields", False)
        for slot in plain:
            setattr(out, slot, getattr(msg, slot))
        for slot in nested:
            setattr(out, slot, _copy_value(getattr(msg, slot)))
        return out

    return copier
