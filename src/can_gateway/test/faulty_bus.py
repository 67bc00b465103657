"""A python-can bus wrapper that injects error frames, send failures and a bus-off (test helper)."""

import queue
import time

import can

from can_gateway.decoder import CAN_ERR_BUSOFF

CAN_ERR_CRTL = 0x00000004  # controller problem (error-passive etc.), linux/can/error.h


class FaultyBus(can.BusABC):
    """Wrap a real bus; faults are injected from the test thread.

    - ``inject_error_frames(n)``: the next receptions deliver n error frames (controller class).
    - ``fail_sends(n)``: the next n ``send`` calls raise ``can.CanOperationError``.
    - ``bus_off()``: delivers a bus-off error frame, then every recv/send raises until shutdown.
    """

    def __init__(self, inner: can.BusABC):
        self.inner = inner
        self._pending: queue.Queue = queue.Queue()
        self._fail_sends = 0
        self._off = False
        self.channel_info = f"faulty({inner.channel_info})"
        super().__init__(channel=None)

    def inject_error_frames(self, n, bus_off=False):
        for _ in range(n):
            self._pending.put(
                can.Message(is_error_frame=True, arbitration_id=CAN_ERR_BUSOFF if bus_off else CAN_ERR_CRTL)
            )

    def fail_sends(self, n):
        self._fail_sends = n

    def bus_off(self):
        self.inject_error_frames(1, bus_off=True)
        self._off = True

    def _recv_internal(self, timeout):
        # poll in short slices so injected frames are delivered at once (as a controller would)
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                return self._pending.get_nowait(), True
            except queue.Empty:
                pass
            if self._off:
                raise can.CanOperationError("bus-off: controller stopped")
            msg = self.inner.recv(0.002)
            if msg is not None:
                return msg, True
            if deadline is not None and time.monotonic() >= deadline:
                return None, True

    def send(self, msg, timeout=None):
        if self._off:
            raise can.CanOperationError("bus-off: transmit refused")
        if self._fail_sends > 0:
            self._fail_sends -= 1
            raise can.CanOperationError("No buffer space available (injected)")
        self.inner.send(msg, timeout)

    def shutdown(self):
        self.inner.shutdown()
        super().shutdown()
