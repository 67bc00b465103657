"""Benchmark of the plant model and the plant_sim node (issue 3).

1. Real-time factor of the bare model on the Experiment I profile (Sec. 7.1: 300 -> 400 -> 300
   -> 500 -> 300 N*m at 1600 rpm), 600 s simulated, every signal recorded at 1 kHz, one core.
   Printed twice: the compiled kernel alone (HybridPlant.run_inputs) and simulate() with the
   seeded measurement noise of every sensor.
2. The plant_sim node in real-time mode at 100 Hz: timer period jitter (p50, p99, max) and
   missed periods over --node-seconds (default 60 s) of wall time.

Usage: python bench/bench_plant.py [--node-seconds 60] [--skip-node]
"""

import argparse
import os
import time


def bench_model(repeats: int = 3) -> None:
    import numpy as np

    from lambda_model.parameters import load_parameters
    from lambda_model.plant import HybridPlant
    from lambda_model.simulate import experiment_one_schedule, simulate

    p = load_parameters()
    sch = experiment_one_schedule()
    simulate(p, sch, 1.0, dt_out_s=1e-3)  # compile / load the numba cache
    dur = 600.0
    plant = HybridPlant(p, noise=False)
    n = int(round(dur / plant.dt))
    U = sch.sample(np.arange(n) * plant.dt)
    best_k = best_s = float("inf")
    for _ in range(repeats):
        plant.steady_state(1600.0, 300.0)
        t0 = time.perf_counter()
        Y, ok = plant.run_inputs(U, 1)
        best_k = min(best_k, time.perf_counter() - t0)
        assert ok and Y.shape[0] == n and np.all(np.isfinite(Y))
        t0 = time.perf_counter()
        r = simulate(p, sch, dur, dt_out_s=1e-3, seed=0)
        best_s = min(best_s, time.perf_counter() - t0)
    print(f"model: Experiment I profile, {dur:.0f} s simulated, dt = 1 ms, outputs at 1 kHz ({n} rows x {Y.shape[1]})")
    print(f"  kernel (HybridPlant.run_inputs):       {best_k:6.3f} s  -> real-time factor {dur / best_k:7.0f}x")
    print(f"  simulate() incl. noise of 10 sensors:  {best_s:6.3f} s  -> real-time factor {dur / best_s:7.0f}x")
    print(f"  target >= 500x; lambda_cyl range {r['lambda_cyl'].min():.2f}..{r['lambda_cyl'].max():.2f}")


def bench_node(seconds: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from lambda_plant_sim.plant_sim_node import PlantSimNode

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        raise SystemExit("ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = PlantSimNode(context=ctx)  # defaults: real-time, 100 Hz
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        s = node.timing_stats()
        t_sim = node.plant.time
    finally:
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    print(f"node: real-time mode, 100 Hz, {seconds:.0f} s wall ({s['periods']} periods, simulated {t_sim:.2f} s)")
    print(
        f"  period jitter p50 {s['jitter_p50_s'] * 1e3:.3f} ms, p99 {s['jitter_p99_s'] * 1e3:.3f} ms, "
        f"max {s['jitter_max_s'] * 1e3:.3f} ms; missed periods {s['missed_periods']}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--node-seconds", type=float, default=60.0, help="wall time of the node benchmark [s]")
    ap.add_argument("--skip-node", action="store_true", help="only the model benchmark")
    a = ap.parse_args()
    bench_model()
    if not a.skip_node:
        bench_node(a.node_seconds)


if __name__ == "__main__":
    main()
