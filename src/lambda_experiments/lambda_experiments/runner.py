"""Experiment runner: start the graph, apply the load profile, record, stop cleanly, report.

``run EXPERIMENT.yaml`` (console script ``run``) does, for the experiment and, when the file asks
for it, its ICE-only baseline twin:

1. checks the parameter names the file overrides (``pi.kii`` is refused with the known names) and
   the estimator, before anything starts (exit 2);
2. starts the recorder, the virtual sensor, the controller (``autostart``), the water-brake
   bridge (``autostart``) and the plant simulator together (``graph: processes``: each node as its
   own process through its installed executable, ``<prefix>/lib/PKG/EXE``, exactly what
   ``ros2 run`` starts, spinning on rclpy's EventsExecutor; ``graph: composed``: all nodes in
   this process on one executor), and verifies that each reached its working state with the
   parameters asked for (:func:`lambda_experiments.graph_run.verify`: parameters read back,
   the controller ``active``, no configuration error) -- else it stops and fails with the node's
   reason;
3. in lock-step (``time: lockstep``, the default for accelerated simulation: every node takes part
   in the barrier of :mod:`lambda_common.lockstep`) the plant starts once every node is ready and
   stops at the end of the profile plus ``TAIL_S`` of simulated time; the figures are the same on
   any machine and under any load.  Free-running (``lockstep: false``), the plant starts once
   the joint-state listeners are matched and the run ends 1 s (wall) after the profile;
4. follows the bridge's profile status (phase and percentage, printed as a progress display);
5. stops the nodes with SIGINT, the plant first, then the others together, the recorder last, and
   checks that each exited cleanly (a recorder that could not finalise its bag fails the run);
6. writes the report folder: ``bag/`` (and ``baseline_bag/``), ``summary.json``, ``summary.md``
   and the PNG figures of :mod:`lambda_experiments.experiment_report`.

The ICE-only baseline of a lock-step run of processes runs at the same time as the experiment, on
a second ROS domain (reserved with ``domain_coordinator``): the barrier makes both independent of
the load they put on each other, and their start-up and stopping overlap.  Composed, it runs after
the experiment in the same process (imports and compiled kernels reused).

Identification files (``config/identification_em_prbs.yaml``, see
:mod:`lambda_experiments.experiment`) run another graph: recorder, water-brake bridge (holding
``brake_setpoint_Nm`` with a one-segment step profile written into the report folder as
``brake_profile.yaml``, or the file's ``load_profile``), the plant simulator (started at the
equilibrium of the set-point, the speed and the PRBS offset) and, 2 s later so that the recorder
logs with the simulated time, ``prbs_source`` (the EM command: offset for ``settle_s``, then the
PRBS, then 0 V) -- no virtual sensor and NO controller, so nothing else
publishes the EM command.  The run ends when ``prbs_source`` reports the end of the sequence in
its diagnostics.  Afterwards the runner calls ``identify`` on the bag, limited to the recorded
settling interval and the PRBS (:func:`prbs_window`, found from the first PRBS level in the bag;
the 0 V tail is left out); the settling interval gives the equilibrium values of Eqs. 3.29-3.30
(``--offset equilibrium``) and writes ``identify/model.yaml`` and
``identify/report.md`` next to ``bag/``, and ``summary.json``/``summary.md`` with the identified
poles, zeros and DC gain beside those of the plant's ``em`` section (Eq. 3.48 by default).

Exit status: 0 on success, 1 if a node failed, the profile (PRBS) did not finish or the data gave
no model, 2 for a bad experiment file (the message names the field).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path

from lambda_common import contract as c
from lambda_common.loader import LoadError
from lambda_experiments.experiment import Experiment, ExperimentError, load_experiment
from lambda_experiments.graph_run import (
    Monitor,
    NodeSpec,
    Progress,
    check_parameter_names,
    run_composed,
    run_processes,
)

__all__ = ["NodeSpec", "graph_nodes", "identification_profile", "prbs_window", "run_experiment", "run_once", "main"]

#: Simulated time a lock-step run goes on after the profile (or the PRBS) ends [s].
TAIL_S = 1.0
#: The lock-step participants of the graphs (node names).
PARTICIPANTS = ("recorder", "virtual_sensor", "mu_controller", "waterbrake_bridge", "prbs_source")


def _record_topics(exp: Experiment) -> list[str]:
    if exp.record_topics == "all":
        return ["*"]
    if exp.record_topics == "contract":
        return sorted(c.TOPICS)
    return list(exp.record_topics)


def _first_torque(profile_path: Path, speed_rpm: float) -> float:
    """Brake torque at the profile's start [N*m]: the first segment's, at its start speed for the propeller law."""
    import math

    from waterbrake_bridge.loader import load_profile

    seg = load_profile(profile_path).segments[0]
    omega = seg.speed(0.0)
    return float(seg.torque(0.0, omega if math.isfinite(omega) else speed_rpm * math.pi / 30.0))


def _speed_varies(profile_path: Path) -> bool:
    """Return True if the profile moves the engine speed set-point (e.g. the propeller sweep's speed points)."""
    import math

    from waterbrake_bridge.loader import load_profile

    speeds = {round(v, 6) for s in load_profile(profile_path).segments for v in (s.speed_from, s.speed_to)}
    return len({v for v in speeds if math.isfinite(v)}) > 1


def graph_nodes(exp: Experiment, bag_dir: Path) -> list[NodeSpec]:
    """Return the nodes of an experiment in start order (the plant simulator last; the PRBS source after it).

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
    if exp.identification is not None:
        return _identification_nodes(exp, bag_dir, sim)
    # behind the CAN gateway (one JointState per EEC1 frame, the pressure in its own slower IC1 frame)
    # the sensor estimates each joint sample when it arrives, as in the bench graph
    sensor_trigger = {"trigger": "sample", "wait_for_pressure": False} if exp.target == "testbed" else {}
    nodes = [
        NodeSpec(
            "lambda_experiments",
            "recorder",
            {**sim, "output_dir": str(bag_dir), "topics": _record_topics(exp)},
        ),
        NodeSpec(
            "lambda_virtual_sensor",
            "virtual_sensor",
            {
                **sim,
                "estimator": exp.estimator,
                **sensor_trigger,
                **({"calibration_file": str(exp.calibration_file)} if exp.calibration_file else {}),
            },
        ),
    ]
    ctl = {**sim, "autostart": True, "feedback_topic": exp.feedback}
    ctl["controller_type"] = {"mu": "state_space", "pi": "pi", "none": "none"}[exp.controller_type]
    ctl.update(exp.controller_parameters)
    nodes.append(NodeSpec("lambda_mu_controller", "mu_controller", ctl, exp.controller_params_file))
    # a profile that moves the speed set-point (propeller sweep) drives the governor through the bridge
    speed = {"publish_speed_setpoint": True} if _speed_varies(exp.load_profile) else {}
    nodes.append(
        NodeSpec(
            "waterbrake_bridge",
            "waterbrake_bridge",
            {**sim, "profile_file": str(exp.load_profile), "autostart": True, **speed},
        )
    )
    if exp.target == "simulation":
        nodes.append(_plant_spec(exp, _first_torque(exp.load_profile, exp.speed_rpm)))
    else:
        nodes.append(NodeSpec("can_gateway", "can_gateway", dict(exp.can)))
    return _lockstep(exp, nodes)


def _lockstep(exp: Experiment, nodes: list[NodeSpec]) -> list[NodeSpec]:
    """In lock-step, every node takes part in the barrier and the plant coordinates it."""
    if not (exp.lockstep and exp.target == "simulation"):
        return nodes
    from waterbrake_bridge.loader import load_profile

    idf = exp.identification
    duration = idf.total_s if idf is not None else load_profile(exp.load_profile).duration
    names = [s.name for s in nodes if s.name in PARTICIPANTS]
    for spec in nodes:
        if spec.name in PARTICIPANTS:
            spec.parameters["lockstep"] = True
            spec.start_delay_s = 0.0  # the barrier starts simulated time once everyone is ready
        elif spec.executable == "plant_sim":
            spec.parameters.update(
                {"lockstep_participants": names, "end_time_s": round(duration + TAIL_S, 6), "wait_for_subscribers": 0}
            )
    return nodes


def _plant_spec(exp: Experiment, initial_torque: float, initial_cmd: float = 0.0, listeners: int = 2) -> NodeSpec:
    """Return the plant simulator's node spec.

    The plant holds simulated time at 0 until ``listeners`` nodes subscribe to the joint states
    (recorder, virtual sensor), so the recording misses nothing of the run.
    """
    plant = {
        "wait_for_subscribers": listeners,
        "accelerated": exp.accelerated,
        "rate_factor": exp.rate,
        "seed": exp.seed,
        "noise": exp.noise,
        "initial_speed_rpm": exp.speed_rpm,
        "initial_torque_nm": initial_torque,
        **({"initial_cmd_v": initial_cmd} if initial_cmd else {}),
        **{k: v for k, v in exp.uncertainty.items()},
        **exp.plant_parameters,
    }
    return NodeSpec("lambda_plant_sim", "plant_sim", plant)


def identification_profile(exp: Experiment, path: Path) -> Path:
    """Write the water-brake profile of an identification run: one step at the set-point.

    Parameters
    ----------
    exp : Experiment
        An identification experiment (``exp.identification`` set).
    path : Path
        File to write.

    Returns
    -------
    Path
        ``path``; the profile lasts ``settle_s + duration_s`` plus 30 s, so the brake still holds
        when the PRBS ends (the run stops then).
    """
    import yaml

    idf = exp.identification
    doc = {
        "name": f"{exp.name}_brake",
        "description": f"identification run {exp.name}: brake holds {idf.brake_setpoint_Nm:g} N*m",
        "speed_rpm": exp.speed_rpm,
        "segments": [
            {
                "type": "step",
                "torque": idf.brake_setpoint_Nm,
                "dwell": idf.total_s + 30.0,
                "phase": f"hold {idf.brake_setpoint_Nm:g} N*m",
            }
        ],
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _identification_nodes(exp: Experiment, bag_dir: Path, sim: dict) -> list[NodeSpec]:
    """Return recorder, bridge, plant (or CAN gateway), PRBS source: no virtual sensor, no controller."""
    idf = exp.identification
    if exp.load_profile is None:
        raise ValueError(f"{exp.name}: no brake profile (run_experiment writes one)")
    nodes = [
        NodeSpec(
            "lambda_experiments",
            "recorder",
            {**sim, "output_dir": str(bag_dir), "topics": _record_topics(exp)},
        ),
        NodeSpec(
            "waterbrake_bridge",
            "waterbrake_bridge",
            {**sim, "profile_file": str(exp.load_profile), "autostart": True},
        ),
    ]
    if exp.target == "simulation":  # the plant starts at the equilibrium with the command at the offset
        M0 = _first_torque(exp.load_profile, exp.speed_rpm)
        nodes.append(_plant_spec(exp, M0, float(idf.prbs["offset_V"]), listeners=1))
    else:
        nodes.append(NodeSpec("can_gateway", "can_gateway", dict(exp.can)))
    # the PRBS source last, once the recorder has the simulated time (it logs with it)
    nodes.append(
        NodeSpec(
            "lambda_experiments",
            "prbs_source",
            # start the sequence once the plant (or gateway) and the recorder receive the command
            {**sim, **idf.prbs, "settle_s": idf.settle_s, "duration_s": idf.duration_s, "wait_for_subscribers": 2},
            start_delay_s=2.0,
        )
    )
    return _lockstep(exp, nodes)


def run_once(exp: Experiment, out_dir: Path, bag_name: str = "bag", domain_id: int | None = None) -> Path:
    """Run one experiment (no baseline) and return its bag directory.

    Raises
    ------
    RuntimeError
        If a node failed or the run did not finish (the message lists why).
    """
    from waterbrake_bridge.loader import load_profile

    dom = int(os.environ.get("ROS_DOMAIN_ID", "0")) if domain_id is None else domain_id
    bag_dir = out_dir / bag_name
    idf = exp.identification
    duration = idf.total_s if idf is not None else load_profile(exp.load_profile).duration
    rate = exp.rate if exp.accelerated else 1.0
    # an upper bound only: a run that stalls fails after graph_run.STALL_S; a slow one just takes longer
    timeout = 120.0 + 20.0 * duration / min(rate, 1.0)
    lockstep = exp.lockstep and exp.target == "simulation"
    progress = Progress(exp.name)
    monitor = Monitor(progress, dom, prbs=idf is not None, name=f"experiment_runner_{bag_name}")
    t0 = time.monotonic()
    try:
        nodes = graph_nodes(exp, bag_dir)
        if exp.graph == "processes":
            problems = run_processes(nodes, progress, monitor, timeout, out_dir / "logs" / bag_name, lockstep, dom)
        else:
            problems = run_composed(nodes, progress, monitor, timeout, dom, lockstep)
    finally:
        progress.done()
        monitor.close()
    if problems:
        raise RuntimeError(f"{exp.name}: " + "; ".join(problems))
    _timing[str(bag_dir)] = time.monotonic() - t0
    return bag_dir


#: Wall time of each run (bag directory -> s), for the report's metadata and bench/.
_timing: dict[str, float] = {}


def run_wall_time(bag_dir: Path) -> float | None:
    """Wall time [s] the run that wrote ``bag_dir`` took (start of the nodes to their exit)."""
    return _timing.get(str(bag_dir))


def _check_names(exp: Experiment) -> None:
    """Refuse unknown parameter names and estimators before anything starts (ExperimentError)."""
    problems = check_parameter_names(
        exp.controller_parameters, exp.plant_parameters, exp.estimator if exp.identification is None else None
    )
    if problems:
        raise ExperimentError(f"{exp.path}: " + "; ".join(problems))


def _spare_domain():
    """Return a context manager reserving another ROS domain (domain_coordinator), not the current one or 42."""
    import random

    from domain_coordinator import domain_id

    taken = {int(os.environ.get("ROS_DOMAIN_ID", "0") or 0), 42, 0}
    return domain_id(selector=lambda: random.choice([d for d in range(1, 101) if d not in taken]))


class _Domain:
    """The ROS domain of a run: a reserved one of its own for a simulation, else the environment's.

    A simulated graph is complete in itself; on the user's domain a second graph (another user's
    run, a bench) would talk to it -- the runner's checks catch that, but it is better avoided.
    """

    def __init__(self, exp: Experiment, domain: int | None):
        self._cm = None
        self.id = domain
        if domain is None and exp.target == "simulation":
            self._cm = _spare_domain()
        elif domain is None:
            self.id = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)

    def __enter__(self) -> int:
        if self._cm is not None:
            self.id = self._cm.__enter__()
        return self.id

    def __exit__(self, *exc) -> None:
        if self._cm is not None:
            self._cm.__exit__(*exc)


def _run_with_baseline(exp: Experiment, out: Path, domain: int | None = None) -> tuple[Path, Path]:
    """Run an experiment and its ICE-only twin; concurrently on two domains when that is safe (lock-step).

    Separate processes: the twin's graph is started beside the experiment's.  Composed: the twin's
    graph runs in a child process (:mod:`lambda_experiments.child_run`), so each composed graph has
    a core of its own.
    """
    twin = exp.baseline_twin()
    if not (exp.lockstep and exp.target == "simulation"):
        with _Domain(exp, domain) as dom:
            return run_once(exp, out, "bag", dom), run_once(twin, out, "baseline_bag", dom)
    result: dict[str, object] = {}

    def baseline(dom: int) -> None:
        try:
            if exp.graph == "composed":
                from lambda_experiments.child_run import run_in_child

                bag, wall = run_in_child(twin, out, "baseline_bag", dom)
                if wall is not None:
                    _timing[str(bag)] = wall
                result["base"] = bag
            else:
                result["base"] = run_once(twin, out, "baseline_bag", domain_id=dom)
        except Exception as exc:  # reported with the main run's
            result["base_error"] = exc

    with _Domain(exp, domain) as dom, _spare_domain() as dom_base:
        th = threading.Thread(target=baseline, args=(dom_base,), name="baseline-run")
        th.start()
        try:
            bag = run_once(exp, out, "bag", dom)
        finally:
            th.join()
    if "base_error" in result:
        raise result["base_error"]
    return bag, result["base"]


def run_experiment(
    path: Path | str,
    reports_dir: Path | str = "reports",
    baseline: bool | None = None,
    graph: str | None = None,
    lockstep: bool | None = None,
    domain: int | None = None,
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
    graph : {"processes", "composed"}, optional
        Override the file's ``graph`` field.
    lockstep : bool, optional
        Override the file's ``time: lockstep`` (False: free-running, not deterministic).
    domain : int, optional
        ROS domain of the run; default: a simulation reserves one of its own
        (``domain_coordinator``), a bench run uses ``ROS_DOMAIN_ID``.

    Returns
    -------
    Path
        The report folder.
    """
    import dataclasses

    from lambda_experiments.experiment_report import write_report

    exp = load_experiment(path)
    if graph is not None:
        exp = dataclasses.replace(exp, graph=graph)
    if lockstep is not None:
        exp = dataclasses.replace(exp, lockstep=bool(lockstep) and exp.accelerated)
    _check_names(exp)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    from lambda_common.loader import resolve_under

    out = resolve_under(reports_dir, f"{exp.name}-{stamp}")  # never outside -o (exp.name is a plain name)
    out.mkdir(parents=True, exist_ok=False)
    t0 = time.monotonic()
    if exp.identification is not None:
        return _run_identification(exp, out, t0, domain)
    base_bag = None
    if exp.baseline if baseline is None else baseline:
        bag, base_bag = _run_with_baseline(exp, out, domain)
    else:
        with _Domain(exp, domain) as dom:
            bag = run_once(exp, out, "bag", dom)
    pfile = exp.controller_params_file
    meta = {
        "experiment file": str(exp.path),
        "thesis": exp.thesis or "–",
        "controller": f"{exp.controller_type} ({pfile.name if pfile else 'no file'}), feedback {exp.feedback}",
        "load profile": exp.load_profile.name,
        "plant": f"seed {exp.seed}, noise {exp.noise}, uncertainty {exp.uncertainty or 'nominal'}",
        "time": f"{_time_text(exp)}, graph {exp.graph}",
        "wall time": f"{time.monotonic() - t0:.1f} s",
    }
    write_report(out, bag, base_bag, title=exp.title, meta=meta, window_s=exp.window_s)
    return out


def _time_text(exp: Experiment) -> str:
    if not exp.accelerated:
        return "wall clock"
    if exp.lockstep and exp.target == "simulation":
        return f"accelerated lock-step (deterministic; at most x{exp.rate:g})"
    return f"accelerated x{exp.rate:g} free-running (not deterministic)"


def _poly_str(c) -> str:
    n = len(c) - 1
    return " + ".join(
        f"{v:.6g}" + (f" s^{n - i}" if n - i > 1 else " s" if n - i == 1 else "") for i, v in enumerate(c)
    )


def prbs_window(bag: Path, idf) -> tuple[float, float, float]:
    """Locate the PRBS part of a recorded identification run.

    Parameters
    ----------
    bag : Path
        The run's bag.
    idf : Identification
        The experiment's identification section.

    Returns
    -------
    start_s, end_s, settle_s : float
        Window for ``identify --start-s/--end-s`` (seconds after the first sample of the input
        or output, ``identify``'s time origin): from the start of the recorded settling interval
        (at most ``idf.settle_s`` before the first PRBS level) to the end of the sequence; and
        the recorded settling time before the first PRBS level [s].

    Raises
    ------
    RuntimeError
        If the bag holds no PRBS on the input.
    """
    import numpy as np

    from lambda_experiments.series import read_series

    s = read_series(bag, [idf.input, idf.output])
    su, sy = s[idf.input.strip()], s[idf.output.strip()]
    if len(su.t_ns) < 2 or len(sy.t_ns) < 2:
        raise RuntimeError(f"{bag}: fewer than two samples of {idf.input} or {idf.output}")
    t0 = min(su.t_ns[0], sy.t_ns[0])
    tu, ty = (su.t_ns - t0) * 1e-9, (sy.t_ns - t0) * 1e-9
    off, amp = float(idf.prbs["offset_V"]), float(idf.prbs["amplitude_V"])
    k = np.nonzero(np.abs(np.asarray(su.y, float) - off) > 0.5 * amp)[0]
    if not len(k):
        raise RuntimeError(f"{bag}: the input {idf.input} never leaves the offset {off} V (no PRBS recorded)")
    # a recorder on simulated time logs 0 until its first /clock: those stamps are not times
    valid_u, valid_y = np.nonzero(su.t_ns > 0)[0], np.nonzero(sy.t_ns > 0)[0]
    if not len(valid_u) or not len(valid_y) or k[0] <= valid_u[0]:
        raise RuntimeError(
            f"{bag}: the PRBS started before the recorder had the time (no recorded settling interval); "
            "lengthen settle_s"
        )
    t_prbs = float(tu[k[0] - 1])  # last sample at the offset (the input is held)
    first = max(float(tu[valid_u[0]]), float(ty[valid_y[0]]))
    start = max(first, t_prbs - idf.settle_s)
    return start, t_prbs + idf.duration_s, t_prbs - start


def _run_identification(exp: Experiment, out: Path, t0: float, domain: int | None = None) -> Path:
    """Run an identification experiment, then ``identify``; write the summary (see the module docstring)."""
    import dataclasses

    import numpy as np

    from lambda_experiments import identify_cli
    from lambda_model.identification import IdentificationError, load_identified_model
    from lambda_model.parameters import load_parameters

    idf = exp.identification
    if exp.load_profile is None:
        exp = dataclasses.replace(exp, load_profile=identification_profile(exp, out / "brake_profile.yaml"))
    with _Domain(exp, domain) as dom:
        bag = run_once(exp, out, "bag", dom)
    if idf.input == "auto":  # the plant's applied command when recorded (simulation), else the command
        idf = dataclasses.replace(idf, input=identify_cli.default_input(bag))
    start, end, settle = prbs_window(bag, idf)
    argv = [
        str(bag),
        "--input",
        idf.input,
        "--output",
        idf.output,
        "--poles",
        str(idf.poles),
        "--zeros",
        str(idf.zeros),
        "--out",
        str(out / "identify"),
        "--start-s",
        f"{start:.6f}",
        "--end-s",
        f"{end:.6f}",
    ]
    if settle >= 0.5 and "--offset" not in idf.args:  # equilibrium values (3.29-3.30) from the settling
        argv += ["--offset", "equilibrium", "--equilibrium-s", f"{0.9 * settle:.6f}"]
    argv += idf.args
    try:
        result = identify_cli.run(argv)
    except (IdentificationError, FileNotFoundError, KeyError, ValueError) as exc:
        raise RuntimeError(f"{exp.name}: identify found no model in {bag}: {exc}") from exc
    model = load_identified_model(result["model"])
    val = model.info.get("validation", {})
    pfile = exp.plant_parameters.get("parameter_file") or None
    ref = load_parameters(pfile).em if exp.target == "simulation" else None
    summary = {
        "experiment": exp.name,
        "experiment_file": str(exp.path),
        "bag": str(bag),
        "model_file": result["model"],
        "identify_argv": argv,
        "prbs": {**idf.prbs, "settle_s": idf.settle_s, "duration_s": idf.duration_s},
        "brake_setpoint_Nm": idf.brake_setpoint_Nm,
        "speed_rpm": exp.speed_rpm,
        "num": model.num.tolist(),
        "den": model.den.tolist(),
        "poles": [[float(p.real), float(p.imag)] for p in model.poles],
        "zeros": [[float(z.real), float(z.imag)] for z in model.zeros],
        "dc_gain": float(model.dc_gain),
        "fit_percent": result.get("fit_percent"),
        "residual_tests_passed": bool(result.get("passed")),
        "validation": val,
        "wall_time_s": time.monotonic() - t0,
    }
    lines = [
        f"# {exp.title}",
        "",
        f"Experiment file `{exp.path}`; bag `{bag.name}`; identify: `identify {' '.join(argv)}`.",
        "",
        f"PRBS: {idf.prbs}, settle {idf.settle_s:g} s, PRBS part {idf.duration_s:g} s; brake "
        f"{idf.brake_setpoint_Nm:g} N*m at {exp.speed_rpm:g} rpm; plant seed {exp.seed}, noise {exp.noise}.",
        "",
        f"Identified G(s) = ({_poly_str(model.num)}) / ({_poly_str(model.den)})",
        "",
        f"- poles: {', '.join(f'{p:.5g}' for p in model.poles)}",
        f"- zeros: {', '.join(f'{z:.5g}' for z in model.zeros) or 'none'}",
        f"- DC gain: {model.dc_gain:.6g}",
        f"- validation fit: {summary['fit_percent']:.2f} %; residual tests "
        f"{'passed' if summary['residual_tests_passed'] else 'FAILED'}",
    ]
    if ref is not None:
        rnum, rden = np.asarray(ref.num, float), np.asarray(ref.den, float)
        rp, rz = np.roots(rden), np.roots(rnum)
        summary["plant_em"] = {
            "num": rnum.tolist(),
            "den": rden.tolist(),
            "poles": [[float(p.real), float(p.imag)] for p in rp],
            "zeros": [[float(z.real), float(z.imag)] for z in rz],
            "dc_gain": float(rnum[-1] / rden[-1]),
            "source": ref.model_file or "Eq. 3.48 (parameter file em.num/em.den)",
        }
        lines += [
            "",
            f"Plant's EM model ({summary['plant_em']['source']}): poles "
            f"{', '.join(f'{p:.5g}' for p in rp)}; zeros {', '.join(f'{z:.5g}' for z in rz) or 'none'}; "
            f"DC gain {summary['plant_em']['dc_gain']:.6g}.",
        ]
    lines += ["", "Use it in the plant: `em: {model_file: <this model.yaml>}` in a parameter file.", ""]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.md").write_text("\n".join(lines))
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``run EXPERIMENT.yaml``."""
    ap = argparse.ArgumentParser(prog="run", description=__doc__.split("\n\n")[0])
    ap.add_argument("experiment", help="experiment YAML (path or name in lambda_experiments/config/experiments)")
    ap.add_argument("-o", "--reports", default="reports", help="parent folder of the report (default: reports)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the ICE-only baseline run")
    ap.add_argument("--graph", choices=("processes", "composed"), help="override the file's graph")
    ap.add_argument(
        "--free-running", action="store_true", help="no lock-step barrier (faster nodes win; not deterministic)"
    )
    ap.add_argument(
        "--domain", type=int, help="ROS domain of the run (default: simulations reserve one of their own)"
    )
    args = ap.parse_args(argv)
    try:
        out = run_experiment(
            args.experiment,
            args.reports,
            baseline=False if args.no_baseline else None,
            graph=args.graph,
            lockstep=False if args.free_running else None,
            domain=args.domain,
        )
    except (ExperimentError, LoadError, FileNotFoundError) as exc:  # a bad file: file:line: field: reason
        for line in str(exc).splitlines():
            print(f"run: {line}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"run: failed: {exc}", file=sys.stderr)
        return 1
    print(f"report: {out.resolve()}")
    print(f"summary: {(out / 'summary.md').resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
