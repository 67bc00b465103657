"""Newest-wins inputs that their owner takes at its own pace, never through the executor.

A control loop needs the latest feedback, not every sample: a subscription whose callback the
executor runs for every message lets a flood of that topic take the executor's time (12.6 kHz of
feedback cut a 100 Hz controller to 31 Hz).  :class:`LatestInput` subscribes with keep-last-1
(:data:`lambda_common.contract.QOS_NEWEST`) in a callback group that no executor ever runs: DDS
keeps the newest sample, and the owner takes it when it needs it (the controller at the start of
its period, the CAN gateway in its transmit loop).  A flood then costs the owner one take per
period, whatever its rate.

Each taken sample comes with its DDS source timestamp (the publisher's system clock when it was
written), so its age can be judged from its publication, not from when it was taken.

The polled reader is a bare rcl subscription that is not registered with the node's entities, so
no executor sees it: rclpy's C++ ``EventsExecutor`` does not honour callback groups and would run
the callback of a subscription in a group that refuses execution (the first version did that and
raised in every message).  In lock-step (:mod:`lambda_common.lockstep`, the node's ``lockstep``
parameter true) the input is an ordinary subscription on the topic's contract QoS whose callback
keeps the newest message: the barrier counts what each callback took, so the period's timer runs
only once the inputs of its step have arrived, and a simulated run has no floods to fend off.

Examples
--------
>>> from lambda_common import contract
>>> # fb = LatestInput(node, contract.LAMBDA_VIRTUAL)    # in a node's constructor
>>> # sample = fb.take()                                 # in the periodic callback
>>> # if sample is not None: value, age = sample.msg.data, sample.age_s()
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from lambda_common import contract
from lambda_common.node_lifetime import own

__all__ = ["LatestInput", "Sample"]


@dataclass(frozen=True)
class Sample:
    """One taken message with its DDS timestamps.

    Attributes
    ----------
    msg : object
        The message.
    source_ns : int
        Publication time (publisher's system clock) [ns since the epoch]; 0 if unknown.
    received_ns : int
        Reception time (this process' system clock) [ns since the epoch]; 0 if unknown.
    """

    msg: object
    source_ns: int
    received_ns: int

    def age_s(self, now_ns: int | None = None) -> float:
        """Seconds since publication (system clock; never negative; 0 if the stamp is unknown)."""
        stamp = self.source_ns or self.received_ns
        if not stamp:
            return 0.0
        now = time.time_ns() if now_ns is None else now_ns
        return max(now - stamp, 0) * 1e-9


class LatestInput:
    """A keep-last-1 subscription that is taken, not spun.

    Parameters
    ----------
    node : rclpy.node.Node
        Owning node.
    topic : lambda_common.contract.Topic
        Contract topic (message type and name).
    qos : str
        Contract QoS class of the polled reader (:data:`~lambda_common.contract.QOS_NEWEST`).
    max_takes : int
        Most messages taken by one :meth:`take` (keep-last-1 holds at most one; a bound anyway).
    executed : bool, optional
        Use an executed subscription whose callback keeps the newest message (lock-step).  Default:
        the node's ``lockstep`` parameter if it declares one, else False (polled).

    Attributes
    ----------
    executed : bool
        The mode chosen.
    taken : int
        Samples returned by :meth:`take` so far.
    """

    def __init__(
        self,
        node,
        topic: contract.Topic,
        qos: str = contract.QOS_NEWEST,
        max_takes: int = 4,
        executed: bool | None = None,
    ):
        self.topic = topic
        self._node = node
        self._lock = threading.Lock()
        self._max_takes = int(max_takes)
        self._pending: Sample | None = None
        self.taken = 0
        self._msg_type = contract.msg_class(topic)
        if executed is None:
            executed = bool(node.has_parameter("lockstep") and node.get_parameter("lockstep").value)
        self.executed = bool(executed)
        self._sub = None  # executed: an rclpy Subscription of the node
        self._handle = None  # polled: a bare rcl subscription no executor knows
        if self.executed:
            self._sub = node.create_subscription(self._msg_type, topic.name, self._on_msg, contract.qos_profile(topic))
        else:
            from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
            from rclpy.type_support import check_is_valid_msg_type

            check_is_valid_msg_type(self._msg_type)  # loads the type support, as create_subscription does
            with node.handle:
                self._handle = _rclpy.Subscription(
                    node.handle, self._msg_type, topic.name, contract.qos_profile(qos).get_c_qos_profile()
                )
            own(node, self._handle)  # in none of the node's lists: destroyed with the node, not by the GC

    def _on_msg(self, msg) -> None:
        """Keep the newest message (executed mode: the executor's callback).

        Message-only: rclpy's ``EventsExecutor`` has no message info to give (a callback taking it
        fails in ``spin_once`` with "null argument to internal routine"); the reception time is
        this process' clock when the callback runs.
        """
        with self._lock:
            self._pending = Sample(msg, 0, time.time_ns())

    def _fetch(self) -> None:
        """Move the newest message DDS holds into the pending slot (polled mode; under the lock)."""
        from rclpy.exceptions import InvalidHandle

        handle = self._handle
        if handle is None:
            return
        for _ in range(self._max_takes):
            try:
                with handle:
                    got = handle.take_message(self._msg_type, False)
            except InvalidHandle:
                return
            if got is None:
                return
            msg, info = got
            self._pending = Sample(
                msg, int(info.get("source_timestamp") or 0), int(info.get("received_timestamp") or 0)
            )

    def take(self) -> Sample | None:
        """Return the newest message received since the last take (None if there is none).

        Thread-safe; never blocks; polled, it takes at most ``max_takes`` messages from DDS and keeps
        the last.
        """
        with self._lock:
            self._fetch()
            sample, self._pending = self._pending, None
        if sample is not None:
            self.taken += 1
        return sample

    def peek(self) -> Sample | None:
        """Return the message the next :meth:`take` would return, without taking it.

        For a lock-step owner or a test that must know a sample has arrived before it lets the
        period that takes it run.
        """
        with self._lock:
            self._fetch()
            return self._pending

    def destroy(self) -> None:
        """Destroy the subscription (later takes return None)."""
        with self._lock:
            sub, handle = self._sub, self._handle
            self._sub = self._handle = self._pending = None
        if sub is not None:
            self._node.destroy_subscription(sub)
        if handle is not None:
            handle.destroy_when_not_in_use()
