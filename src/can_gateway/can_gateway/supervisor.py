"""Bus supervision: open, receive, detect faults, reconnect with back-off.

The supervisor opens a python-can bus from a configuration, receives through a Notifier,
detects faults (receive exceptions, bus-off, repeated send failures) and reconnect with an
exponential back-off, without ever raising into the caller.

The supervisor is driven by :meth:`BusSupervisor.service`, called periodically from one thread
(the gateway's service thread); the Notifier's receive thread only flags faults, so the bus is
always torn down and re-opened from the service thread.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

import can

__all__ = ["BusSupervisor", "SupervisorCounters", "CONNECTED", "BACKOFF", "CLOSED", "open_bus"]

CONNECTED, BACKOFF, CLOSED = "connected", "backoff", "closed"


def open_bus(config: Mapping) -> can.BusABC:
    """Open a python-can bus from a configuration mapping (``can.Bus(**config)``).

    Parameters
    ----------
    config : mapping
        ``interface``, ``channel``, ``bitrate``, ``can_filters`` and interface-specific keys.

    Returns
    -------
    can.BusABC
    """
    return can.Bus(**dict(config))


@dataclass
class SupervisorCounters:
    """Bus-level counters."""

    tx: int = 0
    tx_failed: int = 0
    dropped: int = 0
    rx_exceptions: int = 0
    bus_off: int = 0
    faults: int = 0  # fault incidents that tore the bus down
    reconnects: int = 0
    connect_failures: int = 0

    def as_dict(self) -> dict[str, int]:
        """Return the counters as a plain dict."""
        return asdict(self)


class _Listener(can.Listener):
    def __init__(self, sup: BusSupervisor):
        self._sup = sup

    def on_message_received(self, msg: can.Message) -> None:
        self._sup._deliver(msg)

    def on_error(self, exc: Exception) -> None:
        self._sup._rx_failed(exc)
        time.sleep(0.02)  # the Notifier calls recv() again at once: do not spin on a dead bus

    def stop(self) -> None:
        pass


class BusSupervisor:
    """Own one python-can bus and keep it alive.

    Parameters
    ----------
    config : mapping
        Bus configuration for ``bus_factory`` (``can.Bus`` keyword arguments).
    on_message : callable
        ``on_message(msg)``, called in the Notifier thread for every received frame.
    bus_factory : callable, optional
        ``bus_factory(config) -> can.BusABC``; :func:`open_bus` by default (tests inject
        fault-injecting wrappers here).
    backoff_initial, backoff_max : float
        First and largest wait before a reconnection attempt [s]; the wait doubles on every
        failed attempt and is reset after ``stable_s`` of fault-free operation.
    stable_s : float
        Fault-free time after which the back-off is reset [s].
    max_send_failures : int
        Consecutive send failures that count as a bus fault (reconnect).
    clock : callable
        Monotonic clock [s].
    log : callable, optional
        ``log(level, text)`` for state changes (level ``"info"``, ``"warn"``, ``"error"``).
    """

    def __init__(
        self,
        config: Mapping,
        on_message: Callable[[can.Message], None],
        bus_factory: Callable[[Mapping], can.BusABC] | None = None,
        backoff_initial: float = 0.1,
        backoff_max: float = 5.0,
        stable_s: float = 2.0,
        max_send_failures: int = 3,
        clock: Callable[[], float] = time.monotonic,
        log: Callable[[str, str], None] | None = None,
    ):
        self.config = dict(config)
        self._on_message = on_message
        self._factory = bus_factory or open_bus
        self.backoff_initial = float(backoff_initial)
        self.backoff_max = float(backoff_max)
        self.stable_s = float(stable_s)
        self.max_send_failures = int(max_send_failures)
        self._clock = clock
        self._log = log or (lambda level, text: None)
        self.counters = SupervisorCounters()
        self.state = CLOSED
        self.last_error = ""
        self.bus: can.BusABC | None = None
        self._notifier: can.Notifier | None = None
        self._fault = threading.Event()
        self._fault_reason = ""
        self._fault_counts = True
        self._send_failures = 0
        self._backoff = self.backoff_initial
        self._next_attempt = 0.0
        self._connected_since = 0.0
        self._ever_connected = False
        self._next_state_poll = 0.0
        self._lock = threading.RLock()

    # ----------------------------------------------------------------- life cycle
    def start(self, now: float | None = None) -> bool:
        """Open the bus (or schedule retries if that fails); return True if connected."""
        now = self._clock() if now is None else now
        self._next_attempt = now
        self.state = BACKOFF
        self.service(now)
        return self.state == CONNECTED

    def close(self) -> None:
        """Stop the Notifier and shut the bus down; the supervisor stays closed."""
        with self._lock:
            self._teardown()
            self.state = CLOSED

    def reconfigure(self, config: Mapping) -> None:
        """Switch to a new bus configuration (re-opened on the next :meth:`service`)."""
        with self._lock:
            self.config = dict(config)
            self._backoff = self.backoff_initial
            self.request_reconnect("configuration changed", fault=False)

    def request_reconnect(self, reason: str, fault: bool = True) -> None:
        """Ask for the bus to be torn down and re-opened (thread-safe, returns at once)."""
        self._fault_reason = reason
        self._fault_counts = fault
        self._fault.set()

    # ----------------------------------------------------------------- threads
    def _deliver(self, msg: can.Message) -> None:
        self._on_message(msg)

    def _rx_failed(self, exc: Exception) -> None:
        self.counters.rx_exceptions += 1
        self.request_reconnect(f"receive failed: {exc}")

    def notify_bus_off(self, reason: str = "bus-off error frame") -> None:
        """Report a bus-off seen in the received traffic (an error frame); reconnects."""
        self.counters.bus_off += 1
        self.request_reconnect(reason)

    # ----------------------------------------------------------------- sending
    def send(self, msg: can.Message) -> bool:
        """Send one frame; never raises.

        Returns
        -------
        bool
            True if the frame was handed to the bus; False if it was dropped (bus not connected)
            or the send failed (counted; ``max_send_failures`` in a row trigger a reconnect).
        """
        bus = self.bus
        if self.state != CONNECTED or bus is None or self._fault.is_set():
            self.counters.dropped += 1
            return False
        try:
            bus.send(msg, timeout=0.01)
        except Exception as exc:
            self.counters.tx_failed += 1
            self._send_failures += 1
            self.last_error = f"send failed: {exc}"
            if self._send_failures >= self.max_send_failures:
                self.request_reconnect(f"{self._send_failures} consecutive send failures: {exc}")
            return False
        self._send_failures = 0
        self.counters.tx += 1
        return True

    # ----------------------------------------------------------------- service
    def service(self, now: float | None = None) -> None:
        """Handle faults and reconnection; call periodically from one thread."""
        now = self._clock() if now is None else now
        with self._lock:
            if self.state == CLOSED:
                return
            if self._fault.is_set() and self.state == CONNECTED:
                self.last_error = self._fault_reason
                if self._fault_counts:
                    self.counters.faults += 1
                self._log(
                    "warn", f"CAN bus fault: {self._fault_reason}; reconnecting in {self._backoff:.2f} s"
                )
                self._teardown()
                self.state = BACKOFF
                self._next_attempt = now + self._backoff
                self._backoff = min(self._backoff * 2.0, self.backoff_max)
            if self.state == BACKOFF and now >= self._next_attempt:
                self._try_open(now)
            if self.state == CONNECTED:
                if now - self._connected_since >= self.stable_s:
                    self._backoff = self.backoff_initial
                if now >= self._next_state_poll:
                    self._next_state_poll = now + 0.5
                    self._poll_state()

    def _poll_state(self) -> None:
        try:
            state = self.bus.state
        except Exception:
            return
        if state == can.BusState.ERROR:
            self.notify_bus_off("bus state ERROR (bus-off)")

    def _try_open(self, now: float) -> None:
        self._fault.clear()
        self._send_failures = 0
        try:
            bus = self._factory(self.config)
        except Exception as exc:
            self.counters.connect_failures += 1
            self.last_error = f"cannot open bus {self.config}: {exc}"
            self._next_attempt = now + self._backoff
            self._log("error", f"{self.last_error}; retry in {self._backoff:.2f} s")
            self._backoff = min(self._backoff * 2.0, self.backoff_max)
            return
        try:
            self._notifier = can.Notifier(bus, [_Listener(self)], timeout=0.05)
        except Exception as exc:
            self.counters.connect_failures += 1
            self.last_error = f"cannot start receiver: {exc}"
            try:
                bus.shutdown()
            except Exception:
                pass
            self._next_attempt = now + self._backoff
            self._backoff = min(self._backoff * 2.0, self.backoff_max)
            return
        self.bus = bus
        if self._ever_connected:
            self.counters.reconnects += 1
            self._log("info", f"CAN bus reconnected ({self.counters.reconnects} reconnects)")
        else:
            self._log("info", f"CAN bus open: {self.config.get('interface')} {self.config.get('channel')}")
        self._ever_connected = True
        self._connected_since = now
        self.state = CONNECTED

    def _teardown(self) -> None:
        notifier, bus = self._notifier, self.bus
        self._notifier, self.bus = None, None
        if notifier is not None:
            try:
                notifier.stop(timeout=1.0)
            except Exception:
                pass
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:
                pass
