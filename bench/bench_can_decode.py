"""Sustained decode throughput of the CAN gateway core (frames/s) with zero drops.

1. Core: the pure FrameDecoder on emulator-encoded test-bed frames (no bus).
2. Bus: a TestbedEmulator sends the same frames over python-can's virtual bus to a GatewayCore
   (Notifier receive thread -> decoder -> callback); every sent frame must be decoded.

Run: python bench/bench_can_decode.py [seconds]
"""

import math
import sys
import time

import can

from can_gateway.gateway import GatewayConfig, GatewayCore, bus_config
from can_gateway.testbed_emulator import TestbedEmulator

SENSORS = {
    "N_e": 1600 * math.pi / 30,
    "T_e": 300.0,
    "N_tc": 62000 * math.pi / 30,
    "p_im": 1.62e5,
    "T_im": 318.0,
    "lambda": 2.3,
    "NOx": 600.0,
    "O2": 13.0,
    "opacity": 4.0,
    "T_em": 80.0,
    "M_wb": 300.0,
}


def bench_core(seconds):
    emu = TestbedEmulator()
    frames = emu.encode(SENSORS)
    core = GatewayCore(GatewayConfig())
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for msg in frames * 100:
            core.decoder.decode(msg)
        n += len(frames) * 100
    dt = time.perf_counter() - t0
    c = core.decoder.counters
    assert c.decoded == n and c.decode_errors == 0
    return n / dt, c


def bench_bus(seconds, batch=200):
    chan = "bench_can_decode"
    core = GatewayCore(GatewayConfig(bus=bus_config("virtual", chan, 250000)), on_values=lambda v, name: None)
    core.start()
    tx = can.Bus(interface="virtual", channel=chan)
    frames = TestbedEmulator().encode(SENSORS)
    sent = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(batch // len(frames) + 1):
            for msg in frames:
                tx.send(msg)
                sent += 1
        # keep the queue bounded: wait until the receiver caught up (sustained, not burst)
        while core.decoder.counters.decoded < sent - 2000:
            time.sleep(0.0005)
    while core.decoder.counters.decoded < sent and time.perf_counter() - t0 < seconds + 5:
        time.sleep(0.001)
    dt = time.perf_counter() - t0
    c = core.counters()
    core.stop(send_zero=False)
    tx.shutdown()
    return sent, c, dt


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
    rate, c = bench_core(seconds)
    print(f"core decode:   {rate:,.0f} frames/s  ({c.decoded} frames, {c.published} values, 0 errors)")
    sent, c, dt = bench_bus(seconds)
    drops = sent - c["decoded"]
    print(
        f"virtual bus:   {c['decoded'] / dt:,.0f} frames/s sustained  (sent {sent}, decoded {c['decoded']},"
        f" dropped {drops + c['dropped']}, decode errors {c['decode_errors']})"
    )
    db = TestbedEmulator().db
    traffic = sum(1000.0 / m.cycle_time for m in db.messages)
    capacity = 250e3 / 150  # 29-bit id, 8 bytes: ~150 bits with stuffing at 250 kbit/s
    print(
        f"test-bed traffic at the DBC cycle times: {traffic:.0f} frames/s"
        f" ({100 * traffic / capacity:.0f} % of a 250 kbit/s bus, ~{capacity:.0f} frames/s)"
    )
    assert drops == 0 and c["dropped"] == 0 and c["decode_errors"] == 0


if __name__ == "__main__":
    main()
