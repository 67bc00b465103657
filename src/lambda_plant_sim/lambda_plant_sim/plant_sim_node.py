"""Plant simulator of the hybrid test bed (thesis Ch. 2-3) as a ROS 2 node.

The node integrates :class:`lambda_model.plant.HybridPlant` (the physics has no ROS in it) and
maps it onto the topic contract: it subscribes the EM command, the water-brake set-point and
the governor set speed, and publishes the test-bed topics (joint states, intake pressure and
temperature, exhaust lambda/O2/NOx/opacity, brake torque), the ``/sim/...`` truth and diagnostics.
The O2 reading is the wet O2 fraction of a lean C_aH_b exhaust at the probe's lambda.

Applied command: after every step the node publishes ``/sim/em/command_applied``
(``contract.SIM_EM_COMMAND_APPLIED``, a one-joint ``JointState``, effort = cmd [V]) with the EM
command the plant held during that step (after clamping and the stale fallback) and stamped with
the time at which the step began.  A command arriving between two steps takes effect at the next
one, up to a period after it was published; this topic says when, so an identification of
command -> EM torque (thesis Sec. 3.7) can use the input the plant really had.  Published in every
mode and interface (it is simulator truth, like the other ``/sim/...`` topics).

Modes
-----
real time (default)
    A wall timer at ``publish_rate_hz``; every tick advances the plant by one period (late
    ticks catch up whole periods and are counted as missed: simulated time stays locked to the
    wall clock).  Messages are stamped with the node clock.
accelerated (``accelerated:=true``)
    The wall timer runs ``rate_factor`` times faster and every tick advances exactly one period
    and publishes ``/clock`` with the simulated time; run the rest of the graph with
    ``use_sim_time:=true``.  When the machine cannot keep up, the simulation runs slower than
    requested instead of skipping periods: the ``timing`` diagnostic reports the achieved rate
    factor and the late ticks (:mod:`lambda_plant_sim.schedule`).  Messages are stamped with the
    simulated time.
accelerated lock-step, deterministic (``accelerated:=true`` and ``lockstep_participants:=[names]``)
    The simulator coordinates a barrier on simulated time (:mod:`lambda_common.lockstep`): it
    starts once every named participant (nodes started with ``lockstep:=true``) says it is ready,
    and advances to the next period only when every participant has acknowledged the current one
    and the commands they published for it have been taken.  Every node then computes each period
    from the same inputs whatever the machine's load, so a run gives the same numbers every time.
    ``rate_factor`` is an upper bound (no bound above 20x at 100 Hz: a sub-0.5 ms wall period); the
    EM command's staleness is judged on simulated time.  A period that waits more than
    ``lockstep_timeout_s`` of wall time is an ERROR in the ``lockstep`` diagnostic naming what it
    waits for; ``/clock`` and the announcement are repeated every 0.2 s while it waits (a lost
    best-effort ``/clock``).  Whether a repeat happens is a question of wall time, so nothing may
    follow from it: participants ignore a repeated announcement, the lock-step recorder writes
    ``/clock`` once per step itself, and a participant's timer that rclpy dispatches twice because
    of a repeat's late event runs once per period all the same (:mod:`lambda_common.lockstep`).
lock-step (``lockstep:=true``)
    No timer: the owner calls :meth:`PlantSimNode.advance` (e.g. from a test) to step the plant
    by whole periods without waiting for wall time; ``/clock`` and stamps as in accelerated mode.
    With ``lockstep_participants`` the owner waits with :meth:`PlantSimNode.wait_participants`
    and, after each :meth:`PlantSimNode.advance`, :meth:`PlantSimNode.wait_step` (an event, no
    polling) for the barrier.

``end_time_s`` (> 0) stops advancing at that simulated time (timer modes): a lock-step run then
ends at the same simulated time every time.  ``truth_rate_hz`` and ``analyser_rate_hz`` thin the
``/sim/...`` truth and the exhaust analysers (:mod:`lambda_plant_sim.outputs`; 0: every period).
The ``timing`` diagnostic carries the period statistics of the steps
(:class:`lambda_common.period_stats.PeriodStats`: achieved rate, missed periods, worst lateness
against the wall period of the mode) besides the achieved rate factor.

In real-time mode the applied command's stamp is the node clock at publication minus the length of
the step (the wall time the step's start corresponds to); with simulated time it is exact.

Test-bed interface (``interface``)
----------------------------------
``topics`` (default)
    Sensors are published on the contract topics, the EM command and the water-brake set-point
    are subscribed.
``can``
    The test bed as CAN frames with the project DBC (:mod:`lambda_plant_sim.can_link`, the
    encoder of :mod:`can_gateway.testbed_emulator`) on a python-can bus (``can.interface``:
    ``virtual`` for tests/SIL, ``socketcan`` on a bench; ``can.channel``, ``can.bitrate``):
    sensor frames at their DBC cycle times in simulated time, EM_COMMAND and WB_SETPOINT frames
    from the gateway applied as plant inputs (same clamping/WARN rules as the topics).  The
    test-bed topics are neither published nor subscribed; ``/sim/...``, ``/clock`` and the
    governor set speed stay on topics.  A bus that cannot be opened is an ERROR diagnostic
    (``can``) and is retried every 2 s.
``both``
    Topics and CAN (inputs from either: the newest value wins).

Safety: a non-finite EM command applies 0 V, a non-finite set-point is ignored, out-of-range
values are clamped, all with a WARN diagnostic; a stale EM command (``command_timeout_s``) falls
back to 0 V with a WARN; a non-finite plant state stops test-bed publication with an ERROR diagnostic -- the node never
publishes NaN.  A bad parameter file leaves the node up, publishing nothing but an ERROR
diagnostic, until a valid ``parameter_file`` is set.

The decisions live in pure cores (no ROS), the node maps them onto topics, parameters, timers and
diagnostics: :mod:`lambda_plant_sim.inputs` (acceptance, clamping, staleness),
:mod:`lambda_plant_sim.run_state` (halting, end of the run, period counts, the start's wait),
:mod:`lambda_plant_sim.schedule` (timer plans, tick schedule, rate bound, timing figures),
:mod:`lambda_plant_sim.params` (parameters, refusals, the plant build) and
:mod:`lambda_plant_sim.can_link` (the CAN side); :mod:`lambda_plant_sim.outputs` publishes.
"""

from __future__ import annotations

import sys
import threading
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from lambda_common import contract
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.lockstep import Coordinator, quiet_qos_events
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.period_stats import PeriodStats
from lambda_common.runtime import run_node
from lambda_model import kernel as K  # noqa: N812 (output columns K.Y_*)
from lambda_plant_sim.can_link import CanConnection, plant_sensor_values
from lambda_plant_sim.inputs import BRAKE, SPEED, SPEED_SET_MAX, SPEED_SET_MIN, STALE_FALLBACK_V, InputGuard
from lambda_plant_sim.params import CAN as _CAN
from lambda_plant_sim.params import (
    INTERFACES,  # noqa: F401 (re-exported)
    build_errors,
    build_plant,
    refusal,
)
from lambda_plant_sim.params import PARAM_DEFAULTS as _PARAM_DEFAULTS
from lambda_plant_sim.params import READ_ONLY as _READ_ONLY
from lambda_plant_sim.params import REBUILD as _REBUILD
from lambda_plant_sim.params import RETIME as _RETIME
from lambda_plant_sim.params import check_parameter as _check_parameter  # noqa: F401 (re-exported)
from lambda_plant_sim.run_state import HALT_TEXT, RunBook, StartGate, at_end, running_values
from lambda_plant_sim.schedule import Every, SlotPacer, mode_name, plan_timer, timing_report, timing_stats, wall_period

_CAN_RETRY_S = 2.0  # [s] wall time between attempts to open the CAN bus


@explicit_lifetime
class PlantSimNode(Node):
    """Plant simulator of the hybrid test bed (thesis Ch. 2-3).

    Parameters
    ----------
    **kwargs
        Passed to ``rclpy.node.Node`` (e.g. ``context=``, ``parameter_overrides=``).

    Notes
    -----
    ROS parameters: :data:`lambda_plant_sim.params.PARAM_DEFAULTS` (names, defaults, units;
    ``parameter_file`` is a YAML of :mod:`lambda_model.parameters`, '' = the default CAT 3176B
    file; ``delta_*`` the uncertainties of Table 5.1), checked by :func:`lambda_plant_sim.params.refusal`.
    In-process use: :meth:`advance` steps whole periods in lock-step (``publish_clock=False``
    plus :meth:`publish_clock` lets a lock-step owner deliver the CAN side's topics before the
    graph's clock moves on); :attr:`plant` is the :class:`lambda_model.plant.HybridPlant`;
    :attr:`can_link` the :class:`lambda_plant_sim.can_link.PlantCanLink` (CAN modes);
    :meth:`timing_stats` gives the timer's jitter, late ticks and achieved rate factor.
    """

    def __init__(self, **kwargs):
        super().__init__("plant_sim", **kwargs)
        quiet_qos_events(self)
        from rcl_interfaces.msg import ParameterDescriptor

        for name, default in _PARAM_DEFAULTS.items():
            self.declare_parameter(name, default, ParameterDescriptor(read_only=name in _READ_ONLY))
        self._lock = threading.RLock()
        self.diagnostics = DiagnosticsPublisher(self)
        self.plant = None
        self._config_error: str | None = None
        self._run = RunBook()  # halted, end of the run, period count
        self._timer = self._house_timer = None
        self._schedule = None  # TickSchedule of the wall timer (None in lock-step)
        self._stats_schedule = None  # the last timer's schedule (kept for timing_stats in lock-step)
        self._timing_diag = Every(1.0)  # the timing/lockstep diagnostics' refresh (wall time)
        self._start_gate = StartGate()  # the wait for wait_for_subscribers (released: satisfied or timed out)
        self._can = CanConnection(_CAN_RETRY_S)  # CAN link, retries, diagnostic texts
        self._inputs = InputGuard()  # acceptance, clamping, EM command staleness
        self._step_event = threading.Event()
        self._ready_event = threading.Event()
        self._pacer = SlotPacer()  # wall slots of the barrier's rate bound
        self._nudge = Every(0.2, strict=True)  # repeat /clock and the announcement while a period waits
        self._timeout_said = Every(0.0, strict=True)  # the barrier's timeout ERROR, once per timeout
        self._period_stats: PeriodStats | None = None
        self._make_publishers()
        self._make_subscriptions()
        participants = [n for n in self._p("lockstep_participants") if n]
        self.barrier = Coordinator(self, participants, self._on_barrier_complete)
        self._build_plant()
        self._configure_can()
        self._make_timer()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.diagnostics.set("inputs", OK, "no command received yet")
        mode = mode_name(self._p("lockstep"), self._p("accelerated"), self.barrier.enabled)
        self.get_logger().info(
            f"plant_sim started ({mode} mode, {self._p('publish_rate_hz'):.0f} Hz, "
            f"test-bed interface {self._p('interface')})"
            + (f"; configuration error: {self._config_error}" if self._config_error else "")
        )

    # ------------------------------------------------------------------ set-up
    def _p(self, name: str):
        return self.get_parameter(name).value

    def _diag(self, component: str, *statuses) -> None:
        """Set the ``(level, text[, values])`` statuses a core returned, in order (None: nothing to say)."""
        for st in statuses:
            if st is not None:
                self.diagnostics.set(component, st[0], st[1], **(st[2] if len(st) > 2 else {}))

    @property
    def can_link(self):
        """The :class:`lambda_plant_sim.can_link.PlantCanLink` (CAN modes; None otherwise or while down)."""
        return self._can.link

    @property
    def _sim_time(self) -> bool:
        """Stamps and ``/clock`` are simulated time (accelerated or lock-step)."""
        return bool(self._timing_now["accelerated"] or self._timing_now["lockstep"])

    def _values(self, names, overrides: dict | None = None) -> dict:
        """Values of the parameters ``names``, with ``overrides`` (a parameter callback's, not yet set)."""
        over = overrides or {}
        return {n: over[n] if n in over else self._p(n) for n in names}

    def _make_publishers(self) -> None:
        from lambda_plant_sim.outputs import OutputPublisher

        self._out = OutputPublisher(self)
        self._pub = self._out.pub

    def _make_subscriptions(self) -> None:
        c = contract
        for topic, callback in (
            (c.EM_COMMAND, self._on_cmd),
            (c.WATERBRAKE_TORQUE_SETPOINT, self._on_brake),
            (c.ENGINE_SPEED_SETPOINT, self._on_speed),
        ):
            self.create_subscription(c.msg_class(topic), topic.name, callback, c.qos_profile(topic))

    def _build_plant(self, overrides: dict | None = None) -> bool:
        """(Re)build the plant from the parameters; on failure keep the node up with an ERROR."""
        try:
            plant, unc = build_plant(self._values(_PARAM_DEFAULTS, overrides))  # lambda_plant_sim.params
        except build_errors() as exc:
            with self._lock:
                self.plant = None
                self._config_error = str(exc)
            self.diagnostics.set("config", ERROR, f"plant not configured: {exc}")
            self.diagnostics.set("plant", ERROR, "no plant: nothing is published")
            return False
        with self._lock:
            self.plant = plant
            self._config_error = None
            self._run.reset()
        self.diagnostics.set("config", OK, f"parameters from {plant.params.source}", uncertainty=str(unc))
        self.diagnostics.set("plant", OK, "running", t_sim=0.0)
        return True

    def _make_timer(self, overrides: dict | None = None) -> None:
        """(Re)create the wall timer; ``overrides`` are parameter values not yet set."""
        from rclpy.clock import Clock, ClockType

        v = self._values(_RETIME, overrides)
        self._timing_now = v
        self._out.set_rates(float(v["truth_rate_hz"]), float(v["analyser_rate_hz"]), float(v["publish_rate_hz"]))
        for attr in ("_timer", "_house_timer"):
            timer = getattr(self, attr)
            if timer is not None:
                # cancel, not destroy: this may run outside the executor's thread (parameter
                # callback) while the executor waits on the timer; the node destroys it at the end
                timer.cancel()
                setattr(self, attr, None)
        self._schedule = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        plan = plan_timer(v["publish_rate_hz"], v["accelerated"], v["rate_factor"], v["lockstep"], self.barrier.enabled)
        self._timing_diag.last = time.monotonic()
        if self.barrier.enabled:  # hellos, start, nudges and timeouts of the barrier
            self._house_timer = self.create_timer(0.05, self._on_housekeeping, clock=steady)
        if plan.kind == "lockstep":
            return
        if plan.kind == "barrier":
            self._pacer.cap_s = plan.period_s  # 0: no rate bound, no timer (the barrier drives)
        self._schedule = self._stats_schedule = plan.schedule()
        self._period_stats = plan.period_stats()
        if plan.period_s:  # a wall-clock timer in every timer mode: the simulator is the source of /clock
            callback = self._on_cap_timer if plan.kind == "barrier" else self._on_timer
            self._timer = self.create_timer(plan.period_s, callback, clock=steady)

    def _on_set_parameters(self, params) -> SetParametersResult:
        reason = refusal((p.name, p.value) for p in params)  # lambda_plant_sim.params
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        names, overrides = {p.name for p in params}, {p.name: p.value for p in params}
        if names & _REBUILD and not self._build_plant(overrides):
            return SetParametersResult(successful=False, reason=self._config_error or "plant not built")
        if names & _CAN:
            self._configure_can(overrides)
        if names & _RETIME:
            self._make_timer(overrides)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ CAN side
    def _configure_can(self, overrides: dict | None = None) -> None:
        """Open (or close) the CAN link for the ``interface``/``can.*`` values (``overrides`` not yet set)."""
        cfg = self._values(_CAN, overrides)
        with self._lock:
            self._can.configure(cfg)
        if self._can.cfg is None:
            self.diagnostics.set("can", OK, "test-bed interface: topics only")
        else:
            self._diag("can", self._can.open(self._p_amb(), time.monotonic()))

    def _p_amb(self) -> float | None:
        return self.plant.params.ambient.p_amb if self.plant is not None else None

    def _can_receive(self) -> None:
        """Apply the command frames that arrived since the last period (under the lock)."""
        new, diag = self._can.receive(self.plant.time, time.monotonic(), self._p_amb())
        self._diag("can", diag)
        if "cmd" in new:
            self._apply_cmd(float(new["cmd"]))
        if "M_req" in new:
            self._apply_brake(float(new["M_req"]))

    def destroy_node(self):
        """Close the CAN bus (CAN modes), then destroy the node."""
        if getattr(self, "_can", None) is not None:  # None: a half-built node
            with self._lock:
                self._can.configure(None)
        return super().destroy_node()

    # ------------------------------------------------------------------ inputs
    def _apply_cmd(self, value: float) -> None:
        """Apply an EM command [V] from a topic or a CAN frame (under the lock; :mod:`lambda_plant_sim.inputs`)."""
        em = self.plant.params.em
        out = self._inputs.command(value, em.cmd_min, em.cmd_max, time.monotonic(), self.plant.time)
        self._diag("inputs", *out.diagnostics)
        if out.value is not None:
            self.plant.set_inputs(cmd_V=out.value)

    def _apply_brake(self, value: float) -> None:
        """Apply a water-brake set-point [N*m] from a topic or a CAN frame (under the lock)."""
        out = self._inputs.accept(BRAKE, value, 0.0, self.plant.params.waterbrake.M_max)
        self._diag("inputs", *out.diagnostics)
        if out.value is not None:
            self.plant.set_inputs(M_brake_set=out.value)

    def _on_cmd(self, msg) -> None:
        with self._lock:
            if self.plant is None or self._p("interface") == "can":
                return
            self._apply_cmd(float(msg.data))

    def _on_brake(self, msg) -> None:
        with self._lock:
            if self.plant is None or self._p("interface") == "can":
                return
            self._apply_brake(float(msg.data))

    def _on_speed(self, msg) -> None:
        with self._lock:
            if self.plant is None:
                return
            out = self._inputs.accept(SPEED, float(msg.data), SPEED_SET_MIN, SPEED_SET_MAX)
            self._diag("inputs", *out.diagnostics)
            if out.value is not None:
                self.plant.set_inputs(N_e_set=out.value)

    def _check_stale(self) -> None:
        # behind the barrier the command's age is simulated time (wall time would depend on load)
        timeout = float(self._p("command_timeout_s"))
        stale = self._inputs.check_stale(timeout, time.monotonic(), self.plant.time, sim_age=self.barrier.enabled)
        if stale is not None:
            self.plant.set_inputs(cmd_V=STALE_FALLBACK_V)
            self._diag("inputs", stale)

    # ------------------------------------------------------------------ stepping
    def _on_timer(self) -> None:
        """Advance the plant on the wall-clock schedule (:class:`lambda_plant_sim.schedule.TickSchedule`).

        Real time: a late tick advances every period due since the last one (counted as missed),
        so the simulated time stays locked to the wall clock.  Accelerated: exactly one period
        per tick (late ticks counted, the achieved rate factor reported).  The jitter is the
        deviation of the tick intervals from the nominal period.
        """
        schedule = self._schedule
        if schedule is None:
            return
        if self._hold_for_subscribers() or self._end_reached():
            return
        now = time.monotonic()
        n = schedule.tick(now)
        if self._period_stats is not None:
            self._period_stats.tick(now)
        self.advance(n)
        if self._timing_diag.due(now):
            self._report_timing(schedule, now)

    def _end_reached(self) -> bool:
        """Return True (and say so once) when ``end_time_s`` is set and the plant has reached it."""
        plant = self.plant
        if plant is None:
            return False
        reached, first = self._run.end_reached(float(self._p("end_time_s")), plant.time)
        if first:
            self.diagnostics.set("timing", OK, f"end of the run: simulated time {plant.time:.3f} s = end_time_s")
            self.get_logger().info(f"end_time_s reached at simulated {plant.time:.3f} s: not advancing any more")
        return reached

    def _subscribers_ok(self) -> bool:
        """``wait_for_subscribers`` joint-state subscriptions matched (or the wait timed out)."""
        need, now = int(self._p("wait_for_subscribers")), time.monotonic()
        have = self._pub["joint_states"].get_subscription_count()
        go, status = self._start_gate.check(have, need, now, self._p("wait_timeout_s"))
        if status is not None and (go or self._timing_diag.due(now)):  # the waiting text once a second
            self._diag("timing", status)
        return go

    def _hold_for_subscribers(self) -> bool:
        """Return True while the start waits for ``wait_for_subscribers`` joint-state subscriptions.

        Nothing is lost at the start of a run: the simulation (and /clock) begins once the
        recorder and the estimator listen. On release the schedule restarts, so real-time mode
        does not catch up the waiting time.
        """
        if self._start_gate.released:
            return False
        if self._subscribers_ok():
            self._start_gate.released = True
            self._make_timer()
        return True

    # ------------------------------------------------------------------ lock-step barrier
    def wait_participants(self, timeout_s: float) -> bool:
        """Wait (wall time) until every lock-step participant is ready (manual lock-step; an event)."""
        return self._ready_event.wait(timeout_s)

    def wait_step(self, timeout_s: float) -> bool:
        """Wait (wall time) until every participant has finished the last period advanced (an event)."""
        return self._step_event.wait(timeout_s)

    def _on_housekeeping(self) -> None:
        """Barrier upkeep (0.05 s steady timer): hellos and the start; then nudges and timeouts."""
        b = self.barrier
        now = time.monotonic()
        if not b.started:
            b.hello()
            ready = b.ready() and self.plant is not None
            if ready:
                self._ready_event.set()
            if self._timing_diag.due(now):
                waiting = ", ".join(b.not_ready()) or "matching"
                self.diagnostics.set("lockstep", OK, f"waiting for the lock-step participants: {waiting}")
            if ready and self._timing_now["accelerated"] and not self._timing_now["lockstep"]:
                if self._subscribers_ok():
                    self._start_gate.released = True
                    self.diagnostics.set("lockstep", OK, f"running: {len(b.book.expect)} participants")
                    self._barrier_step()
            return
        if b.complete():
            return
        waited = b.waited_s()
        # a lost best-effort /clock: say it again (harmless when it was not lost: see the module docstring)
        if waited > self._nudge.period_s and self._nudge.due(now):
            with self._lock:
                if self.plant is not None:
                    self._out.publish_clock(self._ns(self.plant.time))
            b.repeat()
        timeout = float(self._p("lockstep_timeout_s"))
        if waited > timeout and self._timeout_said.due(now, timeout):
            what = "; ".join(b.missing())
            self.diagnostics.set("lockstep", ERROR, f"period waits {waited:.1f} s (wall) for: {what}")
            self.get_logger().error(f"lock-step: period waits {waited:.1f} s for: {what}")

    def _on_barrier_complete(self) -> None:
        """Every participant finished the announced period (called from the completing callback)."""
        self._step_event.set()
        plant = self.plant
        if plant is not None and at_end(float(self._p("end_time_s")), plant.time):
            text = f"run complete: every participant finished t = {plant.time:.3f} s (end_time_s)"
            self.diagnostics.set("lockstep", OK, text, t_sim=f"{plant.time:.3f}")
            self.diagnostics.publish()
            return
        if self._timing_now["accelerated"] and not self._timing_now["lockstep"]:
            self._barrier_step()

    def _on_cap_timer(self) -> None:
        """Rate bound of the barrier mode: a complete period waits for its wall slot."""
        if self.barrier.started and self.barrier.complete():
            self._barrier_step()

    def _barrier_step(self) -> None:
        """Advance one period in the barrier mode if the period is complete and its slot has come."""
        with self._lock:
            if self.plant is None or self._run.halted or self._end_reached():
                return
            if self.barrier.started and not self.barrier.complete():
                return
            now = time.monotonic()
            if not self._pacer.due(now):
                return  # the cap timer comes back
            if self._schedule is not None:
                self._schedule.tick(now)
            if self._period_stats is not None:
                self._period_stats.tick(now)
            self.advance(1)
            if self._schedule is not None and self._timing_diag.due(now):
                self._report_timing(self._schedule, now)

    def _report_timing(self, schedule, now: float) -> None:
        """Set the ``timing`` diagnostic (:func:`lambda_plant_sim.schedule.timing_report`)."""
        unbounded = self.barrier.enabled and not self._pacer.cap_s
        stats = self._period_stats.summary() if self._period_stats is not None else None
        self._diag("timing", timing_report(schedule, now, self._timing_now["rate_factor"], unbounded, stats))

    def advance(self, n_periods: int = 1, publish_clock: bool = True) -> bool:
        """Advance the plant by ``n_periods`` publication periods and publish once.

        Usable from a test in lock-step (``lockstep:=true``) without waiting for wall time.
        In the CAN modes the command frames that arrived are applied first, and the sensor
        frames due at the new time are sent after the step (before the topics and ``/clock``).
        With the barrier, the period is announced to the participants after the outputs.

        Parameters
        ----------
        n_periods : int
            Whole periods of ``1 / publish_rate_hz`` simulated time.
        publish_clock : bool
            Publish ``/clock`` (lock-step/accelerated).  A lock-step owner may pass False, wait
            until the CAN side's consumers have the new frames, then call :meth:`publish_clock`.

        Returns
        -------
        bool
            True if outputs were published (False: no plant, or a non-finite state).
        """
        with self._lock:
            plant = self.plant
            if plant is None or self._run.halted:
                return False
            if self._can.cfg is not None:
                self._can_receive()
            self._check_stale()
            dt = float(n_periods) / float(self._timing_now["publish_rate_hz"])
            applied = (plant.time, plant.cmd_V)  # what this step holds, from when
            try:
                row, meas = plant.step_row(dt)
            except FloatingPointError:
                row = meas = None
            self._run.count(n_periods)
            if row is None or not plant.finite or not self._out.finite(row, meas):
                self._run.halt()
                self.diagnostics.set("plant", ERROR, HALT_TEXT, t_sim=f"{plant.time:.3f}")
                self.get_logger().error("plant state became non-finite; publication stopped")
                return False
            if self.barrier.enabled:
                self.barrier.begin()  # the first period starts the run: what was held goes out first
            self._publish(row, meas, publish_clock, applied)
            in_map = bool(row[K.Y_COMP_OK] > 0.5)
            warn_map, report = self._run.after_publish(in_map, float(self._timing_now["publish_rate_hz"]))
            if warn_map:
                self.diagnostics.set("plant", WARN, "compressor outside its map (flow clamped)", t_sim=plant.time)
            if report:
                missed = self._schedule.missed if self._schedule is not None else 0
                self.diagnostics.set("plant", OK, "running", **running_values(row, plant.time, missed))
                self._diag("can", self._can.status())
            if self.barrier.enabled:
                self._step_event.clear()
                self.barrier.announce(self._ns(plant.time))
            return True

    def publish_clock(self) -> None:
        """Publish ``/clock`` with the plant's time (lock-step/accelerated; see :meth:`advance`)."""
        with self._lock:
            if self.plant is None or not self._sim_time:
                return
            self._out.publish_clock(self._ns(self.plant.time))

    @staticmethod
    def _ns(t_sim: float) -> int:
        """Whole nanoseconds of simulated time (a summed time just below a second keeps that second)."""
        return int(round(t_sim * 1e9))

    def _stamp(self, t_sim: float, ago_s: float = 0.0):
        """Stamp (``builtin_interfaces/Time``) of simulated time ``t_sim`` (see :meth:`_stamp_ns`)."""
        from builtin_interfaces.msg import Time

        sec, nanosec = divmod(self._stamp_ns(t_sim, ago_s), 1_000_000_000)
        return Time(sec=sec, nanosec=nanosec)

    def _stamp_ns(self, t_sim: float, ago_s: float = 0.0) -> int:
        """Stamp [ns] of simulated time ``t_sim``; in real time the node clock now minus ``ago_s`` [s]."""
        if self._sim_time:
            return self._ns(t_sim)
        return self.get_clock().now().nanoseconds - int(round(ago_s * 1e9))

    def _publish(self, row, meas, publish_clock: bool = True, applied: tuple | None = None) -> None:
        t = float(row[K.Y_T])
        stamp = self._stamp_ns(t)
        params = self.plant.params
        if self._can.link is not None:  # before /clock: the gateway may decode while the graph's clock moves
            self._diag("can", self._can.send(t, plant_sensor_values(row, meas, params)))
        if self._sim_time and publish_clock:
            self._out.publish_clock(stamp)
        if applied is not None:
            self._out.publish_applied(self._stamp_ns(applied[0], ago_s=t - applied[0]), applied[1])
        period = int(round(t * float(self._timing_now["publish_rate_hz"])))
        testbed = not (self._can.cfg is not None and self._can.cfg["interface"] == "can")
        self._out.publish(row, meas, stamp, period, params, testbed_topics=testbed)

    # ------------------------------------------------------------------ statistics
    def timing_stats(self) -> dict:
        """Real-time statistics of the timer (the last one's after a switch to lock-step).

        Returns
        -------
        dict
            Jitter, missed periods, late ticks and the achieved rate factor: the keys of
            :func:`lambda_plant_sim.schedule.timing_stats`.
        """
        v = self._timing_now
        nominal = wall_period(v["publish_rate_hz"], v["accelerated"], v["rate_factor"])[0]
        return timing_stats(self._stats_schedule, nominal)


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_plant_sim plant_sim``."""
    return run_node(PlantSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
