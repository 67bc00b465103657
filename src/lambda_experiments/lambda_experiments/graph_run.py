"""Start, verify, run and stop one experiment graph: separate processes or composed in one process.

The experiment runner (:mod:`lambda_experiments.runner`) decides *what* runs; this module runs it:

* :class:`NodeSpec` -- one node: package, executable, ``-p`` parameters, parameter file;
* :func:`check_parameter_names` -- unknown parameter names (``pi.kii``) and values the nodes would
  only notice too late, before anything starts;
* :class:`Monitor` -- the runner's own node: profile progress, every node's diagnostics, the plant's
  "run complete", and the checks of :func:`verify`;
* :func:`verify` -- every node reached its working state with the parameters asked for: each
  parameter read back (``get_parameters``) equal to what was asked, none undeclared, the
  controller's lifecycle state ``active``, no configuration ERROR in the diagnostics; otherwise the
  node's own reason;
* :func:`run_processes` / :func:`run_composed` -- start the nodes *together* and wait for them
  together (the plant simulator's start waits for its listeners, or for the lock-step participants),
  follow the run to its end, stop them together (the plant first, the recorder last) and check
  their exit.  Separate processes spin on rclpy's EventsExecutor (``LAMBDA_TESTBED_EXECUTOR``),
  in lock-step under ``SCHED_BATCH`` (:func:`process_env`); the composed graph puts every node on
  one EventsExecutor in this process.

Problems come back as a list of sentences; an empty list is a good run.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from lambda_common import contract as c

__all__ = [
    "process_env",
    "NodeSpec",
    "Monitor",
    "Progress",
    "check_parameter_names",
    "expected_parameters",
    "run_composed",
    "run_processes",
    "same_value",
    "verify",
]

#: Lifecycle nodes and the state they must reach.
LIFECYCLE = {"mu_controller": "active"}
#: Diagnostic components whose ERROR means a node did not configure (its reason is the message);
#: run-time states such as the controller's "no reference received yet" at the start are not.
CONFIG_COMPONENTS = ("config", "configuration", "profile", "recorder")
#: Wall time a node may take to stop after SIGINT, and the graph to come up: generous, so that a loaded
#: machine makes a run slower, never a failure (a node that is stuck still fails the run).
STOP_TIMEOUT_S = 30.0
START_TIMEOUT_S = 300.0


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
    start_delay_s : float, optional
        Wall time to wait before starting this node (``graph: processes``, free-running).
    node_name : str, optional
        Its ROS node name (default: the executable's name).
    """

    package: str
    executable: str
    parameters: dict = field(default_factory=dict)
    params_file: Path | None = None
    start_delay_s: float = 0.0
    node_name: str = ""

    @property
    def name(self) -> str:
        """The node's ROS name."""
        return self.node_name or self.executable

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
        return "'" + v.replace("'", "''") + "'"  # YAML single quotes: a quote is doubled
    if isinstance(v, float) and not math.isfinite(v):
        return ".nan" if math.isnan(v) else (".inf" if v > 0 else "-.inf")
    return repr(v)


# ---------------------------------------------------------------------------- static checks
def check_parameter_names(controller: dict, plant: dict, estimator: str | None = None) -> list[str]:
    """Return the problems of an experiment's parameter overrides, found before anything starts.

    Parameters
    ----------
    controller : dict
        ``controller.parameters`` of the experiment (names of :mod:`lambda_mu_controller`).
    plant : dict
        ``plant.parameters`` (names of :mod:`lambda_plant_sim.plant_sim_node`).
    estimator : str, optional
        ``virtual_sensor.estimator``.

    Returns
    -------
    list of str
        One sentence per unknown name (with the closest known names) or bad estimator.
    """
    import difflib

    from lambda_mu_controller.controller_params import DEFAULTS
    from lambda_plant_sim.params import PARAM_DEFAULTS as _PARAM_DEFAULTS

    problems = []
    common = {"use_sim_time", "lockstep"}
    for where, given, known in (
        ("controller.parameters", controller, set(DEFAULTS) | common),
        ("plant.parameters", plant, set(_PARAM_DEFAULTS) | common),
    ):
        for name in given:
            if name in known or (where.startswith("controller") and name.startswith("metadata.")):
                continue
            near = difflib.get_close_matches(name, sorted(known), n=3)
            hint = f" (did you mean {', '.join(near)}?)" if near else ""
            problems.append(f"{where}: unknown parameter {name!r}{hint}")
    if estimator is not None:
        from lambda_virtual_sensor.virtual_sensor_node import ESTIMATORS

        if estimator not in ESTIMATORS:
            problems.append(f"virtual_sensor.estimator: {estimator!r} is not one of {list(ESTIMATORS)}")
    return problems


def expected_parameters(spec: NodeSpec) -> dict:
    """Return the parameters a node must report: its parameter file's values, then ``-p`` ones."""
    values = {}
    if spec.params_file is not None:
        from lambda_mu_controller.controller_params import read_params_file

        values.update(read_params_file(spec.params_file))
    values.update(spec.parameters)
    return values


def same_value(asked, got) -> bool:
    """Return True if a parameter read back equals what was asked (numbers exactly; NaN equals NaN).

    Examples
    --------
    >>> same_value(4, 4.0), same_value(float("nan"), float("nan")), same_value([1, 2], [1.0, 2.0])
    (True, True, True)
    >>> same_value("ntc-only", "ntc_only"), same_value(True, 1)
    (False, False)
    """
    if isinstance(asked, bool) or isinstance(got, bool):
        return isinstance(asked, bool) and isinstance(got, bool) and asked == got
    if isinstance(asked, int | float) and isinstance(got, int | float):
        return (math.isnan(asked) and math.isnan(got)) or float(asked) == float(got)
    if isinstance(asked, list | tuple) and isinstance(got, list | tuple):
        return len(asked) == len(got) and all(same_value(a, b) for a, b in zip(asked, got, strict=True))
    return asked == got


# ---------------------------------------------------------------------------- monitor
class Progress:
    """Follows the bridge's profile status and prints a progress line."""

    def __init__(self, label: str, stream=sys.stderr):
        self.label = label
        self.stream = stream
        self.status: dict = {}
        self.finished = threading.Event()
        self._last_print = 0.0
        self._tty = stream.isatty()

    def on_status(self, text: str) -> None:
        """Take one profile status (JSON text)."""
        try:
            st = json.loads(text)
        except (TypeError, ValueError):
            return
        self.status = st
        was_finished = self.finished.is_set()
        if st.get("finished") or st.get("state") in ("finished", "aborted"):
            self.finished.set()
        if was_finished:
            return  # the final line is out; the bridge repeats its status until the nodes stop
        now = time.monotonic()
        if now - self._last_print >= (0.5 if self._tty else 5.0) or self.finished.is_set():
            self._last_print = now
            pct = float(st.get("progress_pct", 0.0))
            bar = "#" * int(pct / 5) + "." * (20 - int(pct / 5))
            line = f"[{self.label}] [{bar}] {pct:5.1f} %  t = {float(st.get('t', 0.0)):6.1f} s  {st.get('phase', '')}"
            print(
                ("\r" + line.ljust(100)) if self._tty else line,
                end="" if self._tty else "\n",
                file=self.stream,
                flush=True,
            )

    def done(self) -> None:
        """End the progress display."""
        if self._tty:
            print(file=self.stream)


class Monitor:
    """The runner's node (own context on the run's domain): progress, diagnostics, checks.

    Parameters
    ----------
    progress : Progress
        Fed with the profile status (or, with ``prbs``, the PRBS source's diagnostics).
    domain_id : int
        ROS domain of the run.
    prbs : bool
        Identification run: progress from ``prbs_source``'s diagnostics.
    name : str
        Node name (one per concurrent run in a process).
    """

    def __init__(self, progress: Progress, domain_id: int, prbs: bool = False, name: str = "experiment_runner"):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        from lambda_common.node_lifetime import make

        self.progress = progress
        self.prbs = prbs
        self.diag: dict[tuple[str, str], tuple[int, str]] = {}
        self.run_complete = threading.Event()
        self.sim_end_s: float | None = None
        self._ctx = rclpy.Context()
        rclpy.init(context=self._ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = None
        try:  # a failure half-way leaves neither the node nor the context to the garbage collector
            self.node = make(Node, name, context=self._ctx)
            t = c.DIAGNOSTICS
            self.node.create_subscription(c.msg_class(t), t.name, self._on_diagnostics, c.qos_profile(t))
            if not prbs:
                t = c.WATERBRAKE_PROFILE_STATUS
                on_status = progress.on_status
                self.node.create_subscription(c.msg_class(t), t.name, lambda m: on_status(m.data), c.qos_profile(t))
            self._ex = SingleThreadedExecutor(context=self._ctx)
            self._ex.add_node(self.node)
        except BaseException:
            if self.node is not None:
                self.node.destroy_node()
            self._ctx.try_shutdown()
            raise
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._clients: dict[str, object] = {}
        self._thread = threading.Thread(target=self._spin, daemon=True, name="runner-monitor")
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._ctx.ok():
            try:
                self._ex.spin_once(timeout_sec=0.1)
            except Exception:  # shut down under us
                return

    def _on_diagnostics(self, msg) -> None:
        for st in msg.status:
            node, _, component = st.name.partition(": ")
            with self._lock:
                level = st.level[0] if isinstance(st.level, bytes) else int(st.level)
                self.diag[(node, component)] = (level, st.message)
            if node == "plant_sim" and component == "lockstep" and st.message.startswith("run complete"):
                self.run_complete.set()
            if self.prbs and node == "prbs_source":
                _prbs_status(self.progress, st)

    def config_errors(self, node: str, components=CONFIG_COMPONENTS) -> list[str]:
        """Return the ERROR messages of a node's diagnostic components (configuration ones by default; None: all)."""
        with self._lock:
            return [
                f"{comp}: {text}"
                for (n, comp), (level, text) in sorted(self.diag.items())
                if n == node and level >= 2 and (components is None or comp in components)
            ]

    def _call(self, srv_type, name: str, request, timeout_s: float):
        with self._lock:
            cli = self._clients.get(name)
            if cli is None:
                cli = self._clients[name] = self.node.create_client(srv_type, name)
        if not cli.wait_for_service(timeout_sec=timeout_s):
            return None
        fut = cli.call_async(request)
        done = threading.Event()
        fut.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout_s):
            return None
        return fut.result()

    def get_parameters(self, node: str, names: list[str], timeout_s: float = 10.0) -> dict | None:
        """Read parameters of a node; undeclared ones come back as None.  None if it does not answer."""
        from rcl_interfaces.msg import ParameterType
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        srv = f"/{node}/get_parameters"
        res = self._call(GetParameters, srv, GetParameters.Request(names=names), timeout_s)
        if res is None:
            return None
        if len(res.values) != len(names):  # rclpy answers an empty list if any name is undeclared
            out = {}
            for name in names:
                one = self._call(GetParameters, srv, GetParameters.Request(names=[name]), timeout_s)
                if one is None:
                    return None
                out[name] = one.values[0] if len(one.values) == 1 else None
        else:
            out = dict(zip(names, res.values, strict=True))
        return {
            k: parameter_value_to_python(v) if v is not None and v.type != ParameterType.PARAMETER_NOT_SET else None
            for k, v in out.items()
        }

    def lifecycle_state(self, node: str, timeout_s: float = 10.0) -> str | None:
        """Return a lifecycle node's state label (``active`` ...), None if it does not answer."""
        from lifecycle_msgs.srv import GetState

        res = self._call(GetState, f"/{node}/get_state", GetState.Request(), timeout_s)
        return None if res is None else res.current_state.label

    def wait_on_graph(self, names: list[str], timeout_s: float) -> list[str]:
        """Wait until every node name is on the graph; return those that are not."""
        deadline = time.monotonic() + timeout_s
        while True:
            missing = [n for n in names if n not in self.node.get_node_names()]
            if not missing or time.monotonic() > deadline:
                return missing
            time.sleep(0.05)

    def close(self) -> None:
        """Tear the monitor down (the node and the context also if a step before fails)."""
        self._stop.set()
        try:
            self._thread.join(timeout=2.0)
            self._ex.shutdown()
        finally:
            try:
                self.node.destroy_node()
            finally:
                self._ctx.try_shutdown()


def _prbs_status(progress: Progress, st) -> None:
    """Feed the ``prbs_source`` diagnostics into the progress display (identification runs)."""
    v = {kv.key: kv.value for kv in st.values}
    try:
        status = {
            "progress_pct": float(v.get("progress_pct", 0.0)),
            "t": float(v.get("t_s", 0.0)),
            "phase": f"PRBS: {v.get('phase', '')}",
            "finished": v.get("finished") == "true",
        }
    except ValueError:
        return
    progress.on_status(json.dumps(status))


# ---------------------------------------------------------------------------- verification
def verify(
    monitor: Monitor, specs: list[NodeSpec], timeout_s: float = START_TIMEOUT_S, alive=None, reason=None
) -> list[str]:
    """Check that every node runs with the parameters asked for (see the module docstring).

    Parameters
    ----------
    monitor : Monitor
    specs : list of NodeSpec
    timeout_s : float
        Wall time for a node to come up and answer.
    alive : callable, optional
        ``alive(spec)`` returns a problem text when the node's process has died (processes graph).
    reason : callable, optional
        ``reason(spec)``: the node's own account of a failure when its diagnostic did not reach the
        runner (published before the runner's subscription matched): the last ERROR of its log, or
        its diagnostics read in-process (composed graph).

    Returns
    -------
    list of str
        Problems, each naming the node and its reason.
    """
    problems: list[str] = []
    deadline = time.monotonic() + timeout_s
    for spec in specs:
        name = spec.name
        while name not in monitor.node.get_node_names():
            dead = alive(spec) if alive else None
            if dead:
                problems.append(dead)
                break
            if time.monotonic() > deadline:
                problems.append(f"{name} did not appear on the ROS graph within {timeout_s:.0f} s")
                break
            time.sleep(0.05)
        else:
            problems += _verify_one(monitor, spec, max(deadline - time.monotonic(), 5.0), reason)
    return problems


def _verify_one(monitor: Monitor, spec: NodeSpec, timeout_s: float, reason=None) -> list[str]:
    name = spec.name
    asked = expected_parameters(spec)
    got = monitor.get_parameters(name, list(asked), timeout_s)
    if got is None:
        return [f"{name}: does not answer get_parameters within {timeout_s:.0f} s"]
    out = []
    for key, value in asked.items():
        if got.get(key) is None:
            out.append(f"{name}: parameter {key!r} is not declared by the node (unknown name)")
        elif not same_value(value, got[key]):
            out.append(f"{name}: parameter {key!r} is {got[key]!r}, not {value!r} as asked")
    want = LIFECYCLE.get(spec.executable)
    if want is not None:
        state = None
        t_end = time.monotonic() + min(timeout_s, 60.0)
        while time.monotonic() < t_end:  # an autostart may still be on its way
            state = monitor.lifecycle_state(name, timeout_s)
            if state == want or state in ("unconfigured", "inactive", "finalized"):
                break
            time.sleep(0.1)
        if state != want:
            time.sleep(0.3)  # the reason's diagnostic follows the transition
            why = "; ".join(monitor.config_errors(name, None)) or (reason(spec) if reason else "") or "see its log"
            out.append(f"{name}: lifecycle state {state or 'unknown'}, not {want}: {why}")
    errors = monitor.config_errors(name)
    if errors and not any(name in p for p in out):
        out.append(f"{name}: " + "; ".join(errors))
    return out


# ---------------------------------------------------------------------------- processes
def process_env(lockstep: bool, domain_id: int | None = None, base: dict | None = None) -> dict:
    """Return the environment of the node processes of a separate-process run.

    The runner's environment plus: the EventsExecutor (``LAMBDA_TESTBED_EXECUTOR=events``),
    unbuffered output, the run's ``ROS_DOMAIN_ID``, and in lock-step ``SCHED_BATCH``
    (``LAMBDA_TESTBED_SCHED=batch``, :func:`lambda_common.runtime.apply_sched_policy`: a lock-step
    run is throughput work, and the scheduler no longer preempts a publisher for every reader it
    wakes).
    """
    from lambda_common.runtime import EXECUTOR_ENV, SCHED_ENV

    env = {**(os.environ if base is None else base), EXECUTOR_ENV: "events", "PYTHONUNBUFFERED": "1"}
    if lockstep:
        env[SCHED_ENV] = "batch"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def _executable(spec: NodeSpec) -> Path:
    from ament_index_python.packages import get_package_prefix

    return Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable


def _stop_order(procs):
    """Return the stop groups: the plant first (no more data), the other nodes together, the recorder last."""
    first = [p for p in procs if p[0].executable in ("plant_sim", "can_gateway")]
    last = [p for p in procs if p[0].executable == "recorder"]
    middle = [p for p in procs if p not in first and p not in last]
    return [g for g in (first, middle, last) if g]


def _stop_processes(procs) -> list[str]:
    problems = []
    for group in _stop_order(procs):
        for _spec, proc, _log in group:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for spec, proc, log in group:
            try:
                proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                problems.append(f"{spec.name} did not stop within {STOP_TIMEOUT_S:.0f} s of SIGINT (killed)")
            if proc.returncode not in (0, None) and not any(spec.name in p for p in problems):
                problems.append(f"{spec.name} exited with status {proc.returncode} (log: {log.name}){_tail(log)}")
            log.close()
    return problems


def _tail(log) -> str:
    """Return the last ERROR line of a node's log, for the problem text."""
    try:
        lines = Path(log.name).read_text(errors="replace").splitlines()
    except OSError:
        return ""
    errs = [ln for ln in lines if "error" in ln.lower()]
    return f": {errs[-1].strip()[:300]}" if errs else ""


def run_processes(
    nodes: list[NodeSpec],
    progress: Progress,
    monitor: Monitor,
    timeout_s: float,
    log_dir: Path,
    lockstep: bool,
    domain_id: int | None = None,
) -> list[str]:
    """Run the graph as processes (see the module docstring) on ``domain_id``; return the problems."""
    log_dir.mkdir(parents=True, exist_ok=True)
    env = process_env(lockstep, domain_id)
    procs: list[tuple[NodeSpec, subprocess.Popen, object]] = []
    problems: list[str] = []

    def start(spec: NodeSpec) -> None:
        log = open(log_dir / f"{spec.name}.log", "w")
        proc = subprocess.Popen(
            [str(_executable(spec)), *spec.ros_args()], stdout=log, stderr=subprocess.STDOUT, env=env
        )
        procs.append((spec, proc, log))

    def alive(spec: NodeSpec):
        for s, proc, log in procs:
            if s is spec and proc.poll() is not None:
                return f"{spec.name} exited at start with status {proc.returncode} (log: {log.name}){_tail(log)}"
        return None

    def reason(spec: NodeSpec) -> str:
        for s, _proc, log in procs:
            if s is spec:
                log.flush()
                return _tail(log).lstrip(": ")
        return ""

    sources = [s for s in nodes if s.executable in ("plant_sim", "can_gateway")]
    rest = [s for s in nodes if s not in sources]
    try:
        if lockstep:  # everything at once: the plant's start waits for every participant to be ready
            for spec in nodes:
                start(spec)
            problems += verify(monitor, nodes, alive=alive, reason=reason)
        else:  # the others together; the plant once their joint-state subscriptions are on the graph
            for spec in sorted(rest, key=lambda s: s.start_delay_s):
                if spec.start_delay_s and not sources:
                    time.sleep(spec.start_delay_s)
                start(spec)
            problems += verify(monitor, [s for s in rest if not s.start_delay_s], alive=alive, reason=reason)
            if not problems and "recorder" in [s.executable for s in rest]:
                problems += _wait_recorder(monitor, next(s for s in rest if s.executable == "recorder"))
            for spec in sources:
                if spec.executable == "plant_sim":
                    listeners = len(monitor.node.get_subscriptions_info_by_topic(c.JOINT_STATES.name))
                    spec.parameters["wait_for_subscribers"] = max(listeners, 1)
                if not problems:
                    start(spec)
            if not problems:
                problems += verify(monitor, sources + [s for s in rest if s.start_delay_s], alive=alive, reason=reason)
        if not problems:
            problems += _follow(progress, monitor, timeout_s, procs, lockstep)
            problems += _late_errors(monitor, nodes)
            _write_cpu(log_dir / "cpu.json", procs)
    finally:
        problems += _stop_processes(procs)
    return problems


def _write_cpu(path: Path, procs) -> None:
    """Write each node process's CPU time [s] (user + system, from /proc) beside its log (Linux only)."""
    ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    cpu = {}
    for spec, proc, _log in procs:
        try:
            fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
            cpu[spec.name] = (int(fields[11]) + int(fields[12])) / ticks
        except (OSError, IndexError, ValueError):
            continue
    try:
        path.write_text(json.dumps(cpu, indent=1))
    except OSError:
        pass


def _late_errors(monitor: Monitor, specs: list[NodeSpec]) -> list[str]:
    """Return the configuration errors said during the run (one published at start may reach the runner late)."""
    return [f"{s.name}: " + "; ".join(errs) for s in specs if (errs := monitor.config_errors(s.name))]


def _wait_recorder(monitor: Monitor, spec: NodeSpec, timeout_s: float = 30.0) -> list[str]:
    """Free-running start: the recorder subscribes every contract topic it records before the plant starts.

    Topics it never records unless asked by name (``/lockstep/ack``: nobody publishes it when free
    running, so waiting for it failed every free-running run of processes) are not waited for.
    """
    from lambda_experiments.recorder_node import DEFAULT_EXCLUDE

    deadline = time.monotonic() + timeout_s
    for topic in [t for t in spec.parameters.get("topics", []) if t in c.TOPICS and t not in DEFAULT_EXCLUDE]:
        while not any(i.node_name == spec.name for i in monitor.node.get_subscriptions_info_by_topic(topic)):
            if time.monotonic() > deadline:
                return [f"the recorder did not subscribe to {topic} within {timeout_s:.0f} s"]
            time.sleep(0.05)
    return []


#: A run whose simulated time does not move for this long (wall) has stalled; slow is not stalled.
STALL_S = 120.0


def _follow(progress: Progress, monitor: Monitor, timeout_s: float, procs, lockstep: bool) -> list[str]:
    """Wait for the end of the run: the plant's "run complete" (lock-step) or the profile's end.

    A run fails when a node exits, when its profile time stands still for :data:`STALL_S` of wall
    time (with the simulator's own account of what it waits for), or after ``timeout_s``; a loaded
    machine makes a run slower, which is no failure.
    """
    end = monitor.run_complete if lockstep else progress.finished
    deadline = time.monotonic() + timeout_s
    last_t, moved_at = None, time.monotonic()
    while not end.wait(0.2):
        now = time.monotonic()
        t = progress.status.get("t")
        if t != last_t:
            last_t, moved_at = t, now
        if now > deadline or now - moved_at > STALL_S:
            why = monitor.diag.get(("plant_sim", "lockstep"), (0, ""))[1]
            what = f"did not finish within {timeout_s:.0f} s" if now > deadline else f"stalled for {STALL_S:.0f} s"
            return [f"the run {what} (wall) at profile t = {last_t}" + (f": {why}" if why else "")]
        if procs is not None:
            dead = [f"{s.name} exited early with status {p.returncode}{_tail(log)}" for s, p, log in procs if p.poll()]
            dead += [f"{s.name} exited early with status 0" for s, p, _log in procs if p.poll() == 0]
            if dead:
                return dead
    if not lockstep:
        time.sleep(1.0)  # free-running: let the last messages reach the recorder
    return []


# ---------------------------------------------------------------------------- composed
def _node_class(spec: NodeSpec):
    import importlib
    import importlib.metadata

    from rclpy.node import Node

    ep = next(
        e
        for e in importlib.metadata.distribution(spec.package).entry_points
        if e.group == "console_scripts" and e.name == spec.executable
    )
    module = importlib.import_module(ep.value.split(":")[0])
    for name in dir(module):
        obj = getattr(module, name)
        if isinstance(obj, type) and issubclass(obj, Node) and obj.__module__ == module.__name__:
            return module, obj
    raise RuntimeError(f"{module.__name__} defines no node class")


def _local_errors(node) -> str:
    """Return the ERROR components of an in-process node's diagnostics (composed graph)."""
    diag = getattr(node, "diagnostics", None)
    status = dict(getattr(diag, "_status", {}) or {})
    return "; ".join(f"{comp}: {text}" for comp, (level, text, _v) in sorted(status.items()) if level >= 2)


def run_composed(
    nodes: list[NodeSpec], progress: Progress, monitor: Monitor, timeout_s: float, domain_id: int, lockstep: bool
) -> list[str]:
    """Run every node in this process on one executor (EventsExecutor); return the problems.

    Messages between the nodes are delivered in-process (:mod:`lambda_common.intra`) unless a
    reader outside the process subscribes the topic.

    The nodes are made together (the plant simulator's start waits for its listeners or the
    lock-step participants), verified like separate processes, and destroyed at the end (the
    recorder finalises its bag then; a failure to do so is a problem).
    """
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from lambda_common import intra

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    bus = intra.enable(ctx)  # messages between the graph's nodes stay in this process
    try:
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor(context=ctx)
    except ImportError:  # an rclpy without it
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor(context=ctx)
    made: list[tuple[object, object]] = []
    problems: list[str] = []
    stop = threading.Event()
    th = None
    try:
        for spec in nodes:
            module, cls = _node_class(spec)
            if spec.executable == "plant_sim" and not lockstep:  # verified like the others: in the spec
                spec.parameters["wait_for_subscribers"] = sum(
                    1 for s in nodes if s.executable in ("recorder", "virtual_sensor", "mu_controller")
                )
            params = expected_parameters(spec)
            node = cls(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
            made.append((module, node))
        for _module, node in made:
            ex.add_node(node)
        th = threading.Thread(target=intra.spin, args=(ex, bus, stop), daemon=True, name="composed-graph")
        th.start()
        by_name = {node.get_name(): node for _module, node in made}
        problems += verify(monitor, nodes, reason=lambda spec: _local_errors(by_name.get(spec.name)))
        if not problems:
            problems += _follow(progress, monitor, timeout_s, None, lockstep)
            problems += _late_errors(monitor, nodes)
    finally:
        stop.set()
        if th is not None:
            th.join(timeout=5.0)
        # stopped in the order of separate processes (the plant, the others, the recorder last); what a
        # node publishes while it stops (the controller's safe 0 V) reaches the recorder in-process
        stopping = th is None or not th.is_alive()
        bus.owner = threading.get_ident() if stopping else None
        bus.stopping = True
        # made holds the nodes constructed (all, unless one failed)
        made_specs = [(spec, module, node) for spec, (module, node) in zip(nodes, made, strict=False)]
        for group in _stop_order(made_specs):
            for _spec, module, node in group:
                hook = getattr(module, "_on_process_shutdown", None)
                try:
                    if hook is not None:
                        hook(node)
                    node.destroy_node()
                except Exception as exc:
                    problems.append(f"{node.get_name()}: stopping failed: {exc}")
                if getattr(node, "finalise_error", ""):
                    problems.append(f"{node.get_name()}: {node.finalise_error}")
            if stopping:
                try:
                    bus.drain()
                except Exception as exc:
                    problems.append(f"delivering what the nodes published while stopping failed: {exc}")
        bus.opened = False
        ex.shutdown()
        ctx.try_shutdown()
    return problems
