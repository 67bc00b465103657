"""The graph at the pace of its physics (issue 21): real-time factors side by side, in one run.

Prints:

1. bare kernel: ``HybridPlant.run_inputs`` over the Experiment I schedule (simulated s per wall s);
2. plant node: ``plant_sim`` alone, accelerated as fast as it goes (rate factor 1000, no listeners,
   EventsExecutor), simulated s per wall s and per CPU s (the latter is what it would reach on a core
   of its own); with every topic every period (the default) and with the truth and the exhaust
   analysers thinned to 20 Hz (``truth_rate_hz``, ``analyser_rate_hz``);
3. the main job's graph (Experiment I and its ICE-only baseline, lock-step, ``exp1_mu.yaml``) as
   separate processes and composed in one process (in-process delivery; the baseline's graph in a
   child process beside it): simulated seconds (both runs) per wall second of the runs, and the
   whole ``run`` including the report;
4. synthesis: seconds per controller family (``bench_synth.synth_family``).

Run with the workspace environment: ``. env.sh && python bench/bench_graph.py [--quick] [--skip-graph] [--skip-synth]``.
``--quick`` runs the graphs on the first 40 s of the profile.  The machine is shared: the load
average is printed with the figures.
"""

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path


def bare_kernel(seconds: float = 120.0) -> float:
    import numpy as np

    from lambda_model.parameters import load_parameters
    from lambda_model.plant import HybridPlant
    from lambda_model.simulate import experiment_one_schedule

    p = load_parameters()
    plant = HybridPlant(p, noise=False)
    sch = experiment_one_schedule()
    n = int(round(seconds / plant.dt))
    U = sch.sample(np.arange(n) * plant.dt)
    plant.run_inputs(U[:10], 1)  # compiled / loaded from the cache
    best = float("inf")
    for _ in range(3):
        plant.steady_state(1600.0, 300.0)
        t0 = time.perf_counter()
        plant.run_inputs(U, 10)
        best = min(best, time.perf_counter() - t0)
    return seconds / best


def plant_node(seconds: float = 6.0, thinned: bool = False) -> tuple[float, float]:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from lambda_plant_sim.plant_sim_node import PlantSimNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO, domain_id=_domain())
    over = [Parameter("accelerated", value=True), Parameter("rate_factor", value=1000.0)]
    if thinned:  # the contract's rate limits: truth and exhaust analysers at 20 Hz (plant_sim parameters)
        over += [Parameter("truth_rate_hz", value=20.0), Parameter("analyser_rate_hz", value=20.0)]
    node = PlantSimNode(context=ctx, parameter_overrides=over)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    try:
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        t0, s0, c0 = time.monotonic(), node.plant.time, time.process_time()
        end = t0 + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        wall, sim, cpu = time.monotonic() - t0, node.plant.time - s0, time.process_time() - c0
    finally:
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    return sim / wall, sim / cpu


def _domain() -> int:
    return int(os.environ.get("ROS_DOMAIN_ID", "42") or 42)


def main_job(graph: str, quick: bool) -> tuple[float, float, float]:
    """Return (simulated s of both runs, wall s of the runs, wall s of the whole run incl. report)."""
    import yaml

    from lambda_experiments import runner
    from lambda_experiments.experiment import resolve_config

    exp_file = resolve_config("lambda_experiments", "experiments/exp1_mu.yaml")
    tmp = Path(tempfile.mkdtemp(prefix="bench_graph_"))
    doc = yaml.safe_load(exp_file.read_text())
    doc["controller"]["params_file"] = str(resolve_config("lambda_mu_controller", doc["controller"]["params_file"]))
    doc["graph"] = graph
    profile = resolve_config("waterbrake_bridge", doc["load_profile"], exp_file.parent)
    if quick:
        prof = yaml.safe_load(profile.read_text())
        kept, total = [], 0.0
        for seg in prof["segments"]:
            if total >= 40.0:
                break
            kept.append(seg)
            total += float(seg.get("dwell", 0.0)) + float(seg.get("duration", 0.0))
        prof["segments"] = kept
        (tmp / "profile.yaml").write_text(yaml.safe_dump(prof))
        doc["load_profile"] = str(tmp / "profile.yaml")
    else:
        doc["load_profile"] = str(profile)
    path = tmp / "exp.yaml"
    path.write_text(yaml.safe_dump(doc))
    t0 = time.monotonic()
    out = runner.run_experiment(path, tmp / "reports")
    whole = time.monotonic() - t0
    walls = [runner.run_wall_time(out / b) for b in ("bag", "baseline_bag")]
    summary = json.loads((out / "summary.json").read_text())
    sim = 0.0
    from lambda_experiments import bag_reader

    for b in ("bag", "baseline_bag"):
        sim += bag_reader.bag_info(out / b).duration_ns * 1e-9
    # lock-step: the baseline runs beside the experiment (a child process when composed), so the
    # runs' wall time is the longer one
    runs_wall = max(walls)
    assert summary["steps"], "no load step in the report"
    return sim, runs_wall, whole


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="graphs on the first 40 s of the profile")
    ap.add_argument("--skip-graph", action="store_true", help="no main-job graphs")
    ap.add_argument("--skip-synth", action="store_true", help="no synthesis timings")
    args = ap.parse_args()
    load = []

    def sample_load():
        while True:
            load.append(os.getloadavg()[0])
            time.sleep(2.0)

    threading.Thread(target=sample_load, daemon=True).start()
    rows = [("bare kernel (run_inputs, Exp. I schedule)", f"{bare_kernel():8.0f} x", "")]
    wall_rtf, cpu_rtf = plant_node()
    rows.append(("plant node alone (accelerated, EventsExecutor)", f"{wall_rtf:8.1f} x", f"{cpu_rtf:.1f} x per CPU s"))
    wall_rtf, cpu_rtf = plant_node(thinned=True)
    rows.append(("  same, truth and analysers at 20 Hz", f"{wall_rtf:8.1f} x", f"{cpu_rtf:.1f} x per CPU s"))
    if not args.skip_graph:
        for graph in ("processes", "composed"):
            sim, runs, whole = main_job(graph, args.quick)
            rows.append(
                (
                    f"main job graph, {graph} (lock-step, both runs)",
                    f"{sim / runs:8.2f} x",
                    f"{sim:.0f} simulated s in {runs:.1f} s of runs, {whole:.1f} s with start-up and report",
                )
            )
    synth = []
    if not args.skip_synth:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_synth import synth_family

        with tempfile.TemporaryDirectory() as tmp:
            for fam in ("1600", "1500", "propeller"):
                wall, cpu, _design, order = synth_family(fam, Path(tmp))
                synth.append((f"synth {fam} rpm" if fam != "propeller" else "synth propeller", wall, cpu, order))
    print("\nreal-time factors (simulated s per wall s):")
    for name, value, note in rows:
        print(f"  {name:50s} {value}   {note}")
    if synth:
        print("design pipeline (one synth_cli process per family, as scripts/design-controllers.sh runs it):")
        for name, wall, cpu, order in synth:
            print(f"  {name:50s} {wall:8.1f} s   {cpu:.1f} CPU s, controller order {order}")
    if load:
        print(f"load average (1 min) during the bench: median {sorted(load)[len(load) // 2]:.1f}, max {max(load):.1f}")


if __name__ == "__main__":
    main()
