"""Experiment runner: start the graph, apply the load profile, record, stop cleanly, report.

``run EXPERIMENT.yaml`` (console script ``run``) does, for the experiment and, when the file asks
for it, its ICE-only baseline twin:

1. starts the recorder, then the virtual sensor, the controller (``autostart``), the water-brake
   bridge (``autostart``) and finally the plant simulator, whose ``/clock`` starts simulated time
   (``graph: processes``: each node as its own process through its installed executable,
   ``<prefix>/lib/PKG/EXE``, exactly what ``ros2 run`` starts; ``graph: composed``: all nodes in
   this process on one executor);
2. follows the bridge's profile status (phase and percentage, printed as a progress display);
3. at the end of the profile stops the nodes with SIGINT in reverse order, the recorder last, and
   checks that each exited cleanly;
4. writes the report folder: ``bag/`` (and ``baseline_bag/``), ``summary.json``, ``summary.md``
   and the PNG figures of :mod:`lambda_experiments.experiment_report`.

Exit status: 0 on success, 1 if a node failed or the profile did not finish, 2 for a bad
experiment file (the message names the field).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from lambda_common import contract as c
from lambda_experiments.experiment import Experiment, ExperimentError, load_experiment

__all__ = ["NodeSpec", "graph_nodes", "run_experiment", "main"]


@dataclass
class NodeSpec:
    """One node of an experiment graph.

    Parameters
    ----------
    package, executable : str
        What ``ros2 run`` would start.
    parameters : dict
        ``-p name:=value`` parameters (YAML-encoded on the command line).
    params_file : Path, optional
        A ``--params-file``.
    """

    package: str
    executable: str
    parameters: dict = field(default_factory=dict)
    params_file: Path | None = None

    def ros_args(self) -> list[str]:
        """Return the ``--ros-args`` part of the command line."""
        args = ["--ros-args"]
        if self.params_file is not None:
            args += ["--params-file", str(self.params_file)]
        for k, v in self.parameters.items():
            args += ["-p", f"{k}:={_yaml_value(v)}"]
        return args


def _yaml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list | tuple):
        return "[" + ",".join(_yaml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return f"'{v}'"
    return repr(v)


def _record_topics(exp: Experiment) -> list[str]:
    if exp.record_topics == "all":
        return ["*"]
    if exp.record_topics == "contract":
        return sorted(c.TOPICS)
    return list(exp.record_topics)


def _first_torque(profile_path: Path) -> float:
    from waterbrake_bridge.loader import load_profile

    prof = load_profile(profile_path)
    return float(prof.segments[0].torque_from)


def graph_nodes(exp: Experiment, bag_dir: Path) -> list[NodeSpec]:
    """Return the nodes of an experiment in start order (the plant simulator last).

    Parameters
    ----------
    exp : Experiment
    bag_dir : Path
        Where the recorder writes the bag (must not exist yet).

    Returns
    -------
    list of NodeSpec
    """
    sim = {"use_sim_time": True} if exp.accelerated else {}
    nodes = [
        NodeSpec(
            "lambda_experiments",
            "recorder",
            {**sim, "output_dir": str(bag_dir), "topics": _record_topics(exp)},
        ),
        NodeSpec("lambda_virtual_sensor", "virtual_sensor", {**sim, "estimator": exp.estimator}),
    ]
    ctl = {**sim, "autostart": True, "feedback_topic": exp.feedback}
    ctl["controller_type"] = {"mu": "state_space", "pi": "pi", "none": "none"}[exp.controller_type]
    ctl.update(exp.controller_parameters)
    nodes.append(NodeSpec("lambda_mu_controller", "mu_controller", ctl, exp.controller_params_file))
    nodes.append(
        NodeSpec(
            "waterbrake_bridge",
            "waterbrake_bridge",
            {**sim, "profile_file": str(exp.load_profile), "autostart": True},
        )
    )
    if exp.target == "simulation":
        plant = {
            "accelerated": exp.accelerated,
            "rate_factor": exp.rate,
            "seed": exp.seed,
            "noise": exp.noise,
            "initial_speed_rpm": exp.speed_rpm,
            "initial_torque_nm": _first_torque(exp.load_profile),
            **{k: v for k, v in exp.uncertainty.items()},
            **exp.plant_parameters,
        }
        nodes.append(NodeSpec("lambda_plant_sim", "plant_sim", plant))
    else:
        nodes.append(NodeSpec("can_gateway", "can_gateway", dict(exp.can)))
    return nodes


class _Progress:
    """Follows the bridge's profile status and prints a progress line."""

    def __init__(self, label: str, stream=sys.stderr):
        self.label = label
        self.stream = stream
        self.status: dict = {}
        self.finished = threading.Event()
        self._last_print = 0.0
        self._tty = stream.isatty()

    def on_status(self, text: str) -> None:
        try:
            st = json.loads(text)
        except (TypeError, ValueError):
            return
        self.status = st
        if st.get("finished") or st.get("state") in ("finished", "aborted"):
            self.finished.set()
        now = time.monotonic()
        if now - self._last_print >= (0.5 if self._tty else 5.0) or self.finished.is_set():
            self._last_print = now
            pct = float(st.get("progress_pct", 0.0))
            bar = "#" * int(pct / 5) + "." * (20 - int(pct / 5))
            line = (
                f"[{self.label}] [{bar}] {pct:5.1f} %  t = {float(st.get('t', 0.0)):6.1f} s  "
                f"{st.get('phase', '')}"
            )
            print(
                ("\r" + line.ljust(100)) if self._tty else line,
                end="" if self._tty else "\n",
                file=self.stream,
                flush=True,
            )

    def done(self) -> None:
        if self._tty:
            print(file=self.stream)


def _watch_status(progress: _Progress, domain_id: int):
    """Create a context + node that subscribes the profile status; returns (context, node, thread)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("experiment_runner", context=ctx)
    t = c.WATERBRAKE_PROFILE_STATUS
    node.create_subscription(c.msg_class(t), t.name, lambda m: progress.on_status(m.data), c.qos_profile(t))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set() and ctx.ok():
            ex.spin_once(timeout_sec=0.1)

    th = threading.Thread(target=spin, daemon=True)
    th.start()

    def close():
        stop.set()
        th.join(timeout=2.0)
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()

    return close


def _executable(spec: NodeSpec) -> Path:
    from ament_index_python.packages import get_package_prefix

    return Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable


def _run_processes(nodes: list[NodeSpec], progress: _Progress, timeout_s: float, log_dir: Path) -> list[str]:
    """Start every node as a process, wait for the profile to finish, stop them; return problems."""
    procs: list[tuple[NodeSpec, subprocess.Popen, object]] = []
    problems: list[str] = []
    log_dir.mkdir(parents=True, exist_ok=True)
    try:
        for spec in nodes:
            log = open(log_dir / f"{spec.executable}.log", "w")
            proc = subprocess.Popen(
                [str(_executable(spec)), *spec.ros_args()], stdout=log, stderr=subprocess.STDOUT
            )
            procs.append((spec, proc, log))
            time.sleep(1.0 if spec.executable == "recorder" else 0.3)
        deadline = time.monotonic() + timeout_s
        while not progress.finished.is_set():
            if time.monotonic() > deadline:
                problems.append(f"the load profile did not finish within {timeout_s:.0f} s (wall)")
                break
            for spec, proc, _ in procs:
                if proc.poll() is not None:
                    problems.append(f"{spec.executable} exited early with status {proc.returncode}")
            if problems:
                break
            time.sleep(0.2)
        time.sleep(1.0)  # let the last messages reach the recorder
    finally:
        for spec, proc, log in reversed(procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=15.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                    problems.append(f"{spec.executable} did not stop within 15 s of SIGINT (killed)")
            if proc.returncode not in (0, None) and not any(spec.executable in p for p in problems):
                problems.append(f"{spec.executable} exited with status {proc.returncode} (log: {log.name})")
            log.close()
    return problems


def _run_composed(nodes: list[NodeSpec], progress: _Progress, timeout_s: float, domain_id: int) -> list[str]:
    """Run every node in this process on one multi-threaded executor; return problems."""
    import importlib.metadata

    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from lambda_common.runtime import spin_until_shutdown

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    ex = MultiThreadedExecutor(context=ctx)
    made = []
    problems: list[str] = []
    stop = threading.Event()
    th = None
    try:
        for spec in nodes:
            ep = next(
                e
                for e in importlib.metadata.distribution(spec.package).entry_points
                if e.group == "console_scripts" and e.name == spec.executable
            )
            module = importlib.import_module(ep.value.split(":")[0])
            cls = getattr(module, getattr(module, "NODE_CLASS", "") or _node_class_name(module))
            params = dict(spec.parameters)
            if spec.params_file is not None:
                from lambda_mu_controller.controller_params import read_params_file

                params = {**read_params_file(spec.params_file), **params}
            overrides = [Parameter(k, value=v) for k, v in params.items()]
            node = cls(context=ctx, parameter_overrides=overrides)
            made.append(node)
            ex.add_node(node)
        th = threading.Thread(target=spin_until_shutdown, args=(ex, stop), daemon=True)
        th.start()
        if not progress.finished.wait(timeout_s):
            problems.append(f"the load profile did not finish within {timeout_s:.0f} s (wall)")
        time.sleep(1.0)
    finally:
        stop.set()
        if th is not None:
            th.join(timeout=5.0)
        for node in reversed(made):
            hook = getattr(node, "on_process_shutdown", None)
            if hook is not None:
                hook()
            node.destroy_node()
        ex.shutdown()
        ctx.try_shutdown()
    return problems


def _node_class_name(module) -> str:
    from rclpy.node import Node

    for name in dir(module):
        obj = getattr(module, name)
        if isinstance(obj, type) and issubclass(obj, Node) and obj.__module__ == module.__name__:
            return name
    raise RuntimeError(f"{module.__name__} defines no node class")


def run_once(exp: Experiment, out_dir: Path, bag_name: str = "bag", domain_id: int | None = None) -> Path:
    """Run one experiment (no baseline) and return its bag directory.

    Raises
    ------
    RuntimeError
        If a node failed or the profile did not finish (the message lists why).
    """
    from waterbrake_bridge.loader import load_profile

    dom = int(os.environ.get("ROS_DOMAIN_ID", "0")) if domain_id is None else domain_id
    bag_dir = out_dir / bag_name
    duration = load_profile(exp.load_profile).duration
    rate = exp.rate if exp.accelerated else 1.0
    timeout = 60.0 + 3.0 * duration / rate
    progress = _Progress(exp.name)
    close = _watch_status(progress, dom)
    try:
        nodes = graph_nodes(exp, bag_dir)
        if exp.graph == "processes":
            problems = _run_processes(nodes, progress, timeout, out_dir / "logs" / bag_name)
        else:
            problems = _run_composed(nodes, progress, timeout, dom)
    finally:
        progress.done()
        close()
    if problems:
        raise RuntimeError(f"{exp.name}: " + "; ".join(problems))
    return bag_dir


def run_experiment(
    path: Path | str, reports_dir: Path | str = "reports", baseline: bool | None = None
) -> Path:
    """Run an experiment file (and its ICE-only baseline) and write its report folder.

    Parameters
    ----------
    path : path-like
        Experiment file.
    reports_dir : path-like
        Parent of the report folder ``<name>-<UTC timestamp>``.
    baseline : bool, optional
        Override the file's ``baseline`` field.

    Returns
    -------
    Path
        The report folder.
    """
    from lambda_experiments.experiment_report import write_report

    exp = load_experiment(path)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    out = Path(reports_dir) / f"{exp.name}-{stamp}"
    out.mkdir(parents=True, exist_ok=False)
    t0 = time.monotonic()
    bag = run_once(exp, out, "bag")
    base_bag = None
    if exp.baseline if baseline is None else baseline:
        base_bag = run_once(exp.baseline_twin(), out, "baseline_bag")
    pfile = exp.controller_params_file
    meta = {
        "experiment file": str(exp.path),
        "thesis": exp.thesis or "–",
        "controller": f"{exp.controller_type} ({pfile.name if pfile else 'no file'}), feedback {exp.feedback}",
        "load profile": exp.load_profile.name,
        "plant": f"seed {exp.seed}, noise {exp.noise}, uncertainty {exp.uncertainty or 'nominal'}",
        "time": f"{'accelerated x' + str(exp.rate) if exp.accelerated else 'wall clock'}, graph {exp.graph}",
        "wall time": f"{time.monotonic() - t0:.1f} s",
    }
    write_report(out, bag, base_bag, title=exp.title, meta=meta, window_s=exp.window_s)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``run EXPERIMENT.yaml``."""
    ap = argparse.ArgumentParser(prog="run", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "experiment", help="experiment YAML (path or name in lambda_experiments/config/experiments)"
    )
    ap.add_argument(
        "-o", "--reports", default="reports", help="parent folder of the report (default: reports)"
    )
    ap.add_argument("--no-baseline", action="store_true", help="skip the ICE-only baseline run")
    args = ap.parse_args(argv)
    try:
        out = run_experiment(args.experiment, args.reports, baseline=False if args.no_baseline else None)
    except (ExperimentError, FileNotFoundError) as exc:
        print(f"run: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"run: failed: {exc}", file=sys.stderr)
        return 1
    print(f"report: {out.resolve()}")
    print(f"summary: {(out / 'summary.md').resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
