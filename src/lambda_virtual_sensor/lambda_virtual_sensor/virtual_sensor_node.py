"""Virtual lambda sensor node (thesis Ch. 2, Sec. 4.5): topics and parameters onto the pure cores.

Subscribes ``JOINT_STATES`` (joints ``engine``: velocity N_e [rad/s], effort T_e [N*m];
``turbocharger``: velocity N_tc [rad/s]), ``INTAKE_PRESSURE`` [Pa] and ``INTAKE_TEMPERATURE``
[degC] and feeds the selected estimator (``estimator``: ``four_input``, ``ntc_only`` or ``fused``,
:data:`lambda_virtual_sensor.node_config.ESTIMATORS`; any other name is rejected, at start-up too:
ERROR diagnostic, nothing published), publishing ``LAMBDA_VIRTUAL``, ``VIRTUAL_ETA_V``,
``VIRTUAL_AIR_FLOW``, ``VIRTUAL_FUEL_FLOW``.

``fused`` (thesis Sec. 8.2, :mod:`lambda_virtual_sensor.fusion`) also subscribes the physical probe
``EXHAUST_LAMBDA`` (Float64, stamped with its receive time on the node clock); each probe sample
received up to an estimate's time is fed before that estimate.  The ``fusion`` diagnostic says
which source dominates (``probe`` in steady state, ``virtual`` in transients and gates), the probe's
health and the learned correction; a lost (stale for ``probe_stale_s``), frozen or out-of-range
probe is a WARN and the estimate falls back to the virtual one.  The order of probe and joint
samples across topics is arrival order: a replay in the recorded order reproduces the estimates.

``calibration_file`` (written by ``calibrate``, :mod:`lambda_virtual_sensor.calibration`): the
calibrated Willans line replaces the parameter file's, and the fusion uses its probe delay and lag.

The ``timing`` diagnostic holds the period statistics of the estimates
(:class:`lambda_common.period_stats.PeriodStats` at ``1 / publish_rate_hz``: achieved rate, missed
periods, worst lateness; WARN/ERROR when estimates go missing).  ``trigger``:

* ``sample`` (default, deterministic): one estimate per ``JOINT_STATES`` sample, at its header
  stamp, computed once the ``INTAKE_PRESSURE`` (and, if it is being received, the
  ``INTAKE_TEMPERATURE``, with ``use_T_im``) sample with the same stamp -- or a newer one -- has
  arrived; the pressure/temperature used is the latest one stamped not after the joint sample.
  The outputs (Float64, no header) are published in the order of the input stamps and depend only
  on the stamped input samples, never on arrival order or timer phase: replaying a recorded run
  into a fresh node reproduces the live trace value for value.  A sample whose pressure or
  temperature does not come (topic missing) is computed with what has arrived once a joint sample
  ``stale_timeout_s`` newer exists or ``max_pending`` samples wait (without T_im: cooler model).

  ``wait_for_pressure: false`` (the bench): a joint sample is computed as soon as it arrives, with
  the latest pressure (temperature) received that is stamped not after it.  Behind the gateway the
  pressure comes in its own, slower frame (IC1, 50 ms in the lab's DBC, 500 ms in J1939's default
  schedule); waiting for it would hold every estimate back by up to one pressure period.  The
  outputs then depend on arrival order across topics (a replay in the recorded order reproduces
  them).

  Several joint samples per cycle (a source that publishes per CAN frame, e.g. the gateway with
  ``joint_state_trigger: any``, closer than ``min_sample_interval_s``) give one estimate per cycle:
  merged into the waiting sample or dropped once it was estimated (:mod:`lambda_virtual_sensor.samples`
  says when, and what that means for determinism), counted in the ``joint_samples`` diagnostic.
* ``timer``: every ``1 / publish_rate_hz`` (node clock) the newest inputs are used (the outputs
  then depend on message arrival against the timer phase).

Fail safe: an input older than ``stale_timeout_s`` (STALE), a message stamped before the
previous one of its topic (by up to ``SOURCE_RESTART_S``), a non-finite value or a rejected
sample (ERROR) publishes nothing; the reason is in the ``estimate`` diagnostic.

Time going backwards (the plant simulator restarted at 0, a bag replayed again or in a loop):

* the node clock (``use_sim_time``: ``/clock``) jumps back by more than ``lambda_common.time_jump.CLOCK_JUMP_BACK_S``
  (rclpy ``Clock.create_jump_callback``), or ROS time is activated/deactivated: every
  time-dependent state -- estimator, inputs, sample histories, pending samples, latched input
  faults -- is reset and the estimation starts afresh on the new stamps, exactly as a freshly
  started node.  Unless the node's newest state is already on the new time base (its source's
  restart was seen in the stamps first, see below): then nothing is reset twice.  A state stamp
  belongs to the old base when it lies more than ``min(SOURCE_RESTART_S, (X - Y) / 2)`` after
  the new time Y (X the time before the jump).  Until the clock passes X again, a sample stamped
  that far ahead of the clock (and not after X) is a leftover of the old run still in a queue:
  it is dropped and counted (``leftovers_dropped``).
* a sample stamped more than ``SOURCE_RESTART_S`` before the previous one of its topic (its
  source restarted, e.g. a simulator whose data arrive before its ``/clock``, or a source on
  another clock) resets the same state and is then accepted; smaller backward steps stay the
  out-of-order ERROR above.

Each reset is a WARN in the ``time`` diagnostic ("simulated time went back from X s to Y s:
estimator reset") for ``TIME_WARN_S`` of node time, then OK with the last event; values
``jumps``, ``resets``, ``leftovers_dropped``.  No estimate is ever computed from samples of both
time bases.

Parameters are validated in a parameter callback (rejected with the reason, the old value
kept); an accepted change rebuilds the estimator.
A missing or invalid parameter file leaves the node up with an ERROR diagnostic.
"""

from __future__ import annotations

import dataclasses
import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from lambda_common import contract, lockstep
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.period_stats import PeriodStats
from lambda_common.runtime import run_node
from lambda_common.time_jump import TimeEventReport, watch_backward_jumps
from lambda_virtual_sensor.config import RANGES, EstimatorConfig
from lambda_virtual_sensor.cycle import (
    ProbeBuffer,
    input_problem,
    joint_values,
    jump_action,
    sample_inputs,
    timer_inputs,
    waits_for,
)
from lambda_virtual_sensor.node_config import (
    ESTIMATORS,
    TRIGGERS,
    build_estimator,
    change_problems,
    parameter_problem,
)
from lambda_virtual_sensor.samples import InputStore, SampleQueue

__all__ = ["ESTIMATORS", "TRIGGERS", "SOURCE_RESTART_S", "VirtualSensorNode", "main"]
_KELVIN = 273.15
#: A sample stamped more than this [s] before the previous one of its topic is a restart of its
#: source (reset); a smaller step back is an out-of-order sample (ERROR, rejected).
SOURCE_RESTART_S = 1.0


@explicit_lifetime
class VirtualSensorNode(Node):
    """Virtual lambda sensor (thesis Ch. 2, Sec. 4.5).

    Parameters (ROS)
    ----------------
    estimator : str
        ``four_input`` (N_e, N_tc, p_im, T_e), ``ntc_only`` (N_e, N_tc) or ``fused`` (four inputs
        and the physical probe, Sec. 8.2).
    calibration_file : str
        Calibration written by ``calibrate`` ("" = none).
    probe_stale_s : float
        ``fused``: a probe silent this long is lost (fallback to the virtual estimate), 0.01-60 s.
    trigger : str
        ``sample`` (one estimate per joint-state sample, deterministic) or ``timer``.
    publish_rate_hz : float
        Estimator and publication rate of the ``timer`` trigger; diagnostics rate (1-1000 Hz).
    max_pending : int
        Joint-state samples kept waiting for their pressure sample (``sample`` trigger, 1-10000).
    min_sample_interval_s : float
        ``sample`` trigger: joint samples stamped closer than this to the previous sample's stamp
        belong to its cycle (merged or dropped, see the module docstring), 0-1 s.  Default 2.5 ms:
        a quarter of the 10 ms test-bed/controller period (0.25 / the default ``publish_rate_hz``),
        well above the spread of one CAN burst (an 8-byte J1939 frame takes ~0.5 ms at 250 kbit/s)
        and well below the fastest joint-state rate in the graph (100 Hz).
    wait_for_pressure : bool
        ``sample`` trigger: wait for a pressure (temperature) sample stamped at or after the joint
        sample (deterministic, default) or compute at once with the latest one received.
    stale_timeout_s : float
        Largest accepted input age (0.005-10 s).
    parameter_file : str
        lambda_model parameter YAML ("" = the package default).
    use_T_im : bool
        Use the measured manifold temperature in the air flow (2.8); else the cooler model.
    g_p, omega_f, gamma, P0, P_min, eta_v_min, eta_v_max, eta_v0, tau_derivative, tau_fuel,
    J_w, m_f_min, lambda_max, tau_ntc : float
        :class:`lambda_virtual_sensor.config.EstimatorConfig`.

    Attributes
    ----------
    published : int
        Estimates published.
    received : dict of str to int
        Messages handled per input topic name (joint states, pressure, temperature), counted once
        the callback is done (any estimate it made is published).
    joint_samples : dict of str to int
        ``received`` (accepted joint samples), ``merged`` and ``dropped`` (``sample`` trigger).
    time_base : dict of str to int
        ``jumps`` (backward clock jumps and ROS-time switches seen), ``resets`` (of the
        time-dependent state, clock or stamps) and ``leftovers_dropped`` (see the module docstring).
    """

    def __init__(self, **kwargs):
        super().__init__("virtual_sensor", **kwargs)
        self._lockstep = lockstep.Participant(self, stage=1)  # deterministic SIL (lambda_common.lockstep)
        self.declare_parameter("estimator", "four_input")
        self.declare_parameter("trigger", "sample")
        self.declare_parameter("max_pending", 50)
        self.declare_parameter("min_sample_interval_s", 0.0025)
        self.declare_parameter("wait_for_pressure", True)
        self.declare_parameter("publish_rate_hz", 100.0)
        self.declare_parameter("stale_timeout_s", 0.2)
        self.declare_parameter("parameter_file", "")
        self.declare_parameter("use_T_im", True)
        self.declare_parameter("calibration_file", "")
        self.declare_parameter("probe_stale_s", 0.5)
        defaults = EstimatorConfig()
        for f in dataclasses.fields(EstimatorConfig):
            self.declare_parameter(f.name, float(getattr(defaults, f.name)))
        self.diagnostics = DiagnosticsPublisher(self)
        msg_f64 = contract.msg_class(contract.LAMBDA_VIRTUAL)
        self._pub = {
            t.name: self.create_publisher(msg_f64, t.name, contract.qos_profile(t))
            for t in (
                contract.LAMBDA_VIRTUAL,
                contract.VIRTUAL_ETA_V,
                contract.VIRTUAL_AIR_FLOW,
                contract.VIRTUAL_FUEL_FLOW,
            )
        }
        self._Float64 = msg_f64
        # newest inputs: name -> (value, stamp [s], receive time [s])
        self._in = InputStore(SOURCE_RESTART_S)  # newest inputs, latched input faults, the old time base
        # sample trigger: joint samples waiting for their pressure/temperature, and those histories
        self._queue = SampleQueue(("p_im", "T_im"))
        self._probe = ProbeBuffer()  # physical-probe samples (receive time, value) not yet fed
        self.received = {
            t.name: 0
            for t in (
                contract.JOINT_STATES,
                contract.INTAKE_PRESSURE,
                contract.INTAKE_TEMPERATURE,
                contract.EXHAUST_LAMBDA,
            )
        }
        self._joint_received = 0
        self._period: PeriodStats | None = None
        self.time_base = {"jumps": 0, "resets": 0, "leftovers_dropped": 0}
        self._time_report = TimeEventReport(self, self.diagnostics, self._now)
        self.create_subscription(
            contract.msg_class(contract.JOINT_STATES),
            contract.JOINT_STATES.name,
            self._on_joints,
            contract.qos_profile(contract.JOINT_STATES),
        )
        self.create_subscription(
            contract.msg_class(contract.INTAKE_PRESSURE),
            contract.INTAKE_PRESSURE.name,
            self._on_pressure,
            contract.qos_profile(contract.INTAKE_PRESSURE),
        )
        self.create_subscription(
            contract.msg_class(contract.INTAKE_TEMPERATURE),
            contract.INTAKE_TEMPERATURE.name,
            self._on_temperature,
            contract.qos_profile(contract.INTAKE_TEMPERATURE),
        )
        self.create_subscription(
            contract.msg_class(contract.EXHAUST_LAMBDA),
            contract.EXHAUST_LAMBDA.name,
            self._on_probe,
            contract.qos_profile(contract.EXHAUST_LAMBDA),
        )
        self.params_model = None
        self.estimator = None
        self.published = 0
        self._timer = None
        self._build()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._make_timer(float(self.get_parameter("publish_rate_hz").value))
        self.diagnostics.set("time", OK, "no time jump", **self.time_base)
        self._jump_handle = watch_backward_jumps(self, self._on_time_jump, now=self._now)
        self.get_logger().info(f"virtual_sensor started (estimator {self.get_parameter('estimator').value})")

    @property
    def joint_samples(self) -> dict[str, int]:
        """``received`` (accepted joint samples), ``merged`` and ``dropped`` (``sample`` trigger)."""
        return {"received": self._joint_received, **self._queue.counts}

    # ------------------------------------------------------------------ configuration
    def _config(self, overrides: dict | None = None) -> EstimatorConfig:
        vals = {f.name: self.get_parameter(f.name).value for f in dataclasses.fields(EstimatorConfig)}
        vals.update(overrides or {})
        return EstimatorConfig(**{k: float(v) for k, v in vals.items()})

    def _build(self, overrides: dict | None = None) -> None:
        """(Re)build the estimator from the current parameters; problems go to diagnostics."""
        ov = overrides or {}
        try:
            if self.params_model is None or "parameter_file" in ov:
                from lambda_model.parameters import load_parameters

                path = ov.get("parameter_file", self.get_parameter("parameter_file").value)
                self.params_model = load_parameters(path or None)
            name = ov.get("estimator", self.get_parameter("estimator").value)
            problem = parameter_problem("estimator", name)  # a bad name given at start-up, too
            if problem:
                raise ValueError(problem)
            cfg = self._config({k: v for k, v in ov.items() if k in RANGES})
            cal_file = ov.get("calibration_file", self.get_parameter("calibration_file").value)
            calibration = None
            if cal_file:
                from lambda_virtual_sensor.calibration import load_calibration

                calibration = load_calibration(cal_file)
            from lambda_virtual_sensor.fusion import FusionConfig

            stale = float(ov.get("probe_stale_s", self.get_parameter("probe_stale_s").value))
            self.estimator = build_estimator(name, self.params_model, cfg, calibration, FusionConfig(stale_s=stale))
            self._probe.clear()
            extra = {"calibration_file": cal_file} if cal_file else {}
            self.diagnostics.set(
                "configuration",
                OK,
                f"estimator {name}" + (f", calibration {cal_file}" if cal_file else ""),
                estimator=name,
                **extra,
            )
        except Exception as exc:  # missing/invalid parameter file: stay up, say why
            self.estimator = None
            self.diagnostics.set("configuration", ERROR, f"cannot build the estimator: {exc}")
            self.get_logger().error(f"cannot build the estimator: {exc}")

    def _make_timer(self, rate_hz: float) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = self.create_timer(1.0 / rate_hz, self._on_timer)
        self._period = PeriodStats(1.0 / rate_hz)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        current = {f.name: self.get_parameter(f.name).value for f in dataclasses.fields(EstimatorConfig)}
        reasons = change_problems(changes, current)
        if reasons:
            return SetParametersResult(successful=False, reason="; ".join(reasons))
        if "publish_rate_hz" in changes:
            self._make_timer(float(changes["publish_rate_hz"]))
        if "trigger" in changes:  # samples pending for the old trigger are not estimated
            self._queue.clear_pending()
            if self.estimator is not None:  # timer: node time, sample: stamps -- another time base
                self.estimator.reset()
        if any(k in changes for k in ("estimator", "parameter_file", "calibration_file", "probe_stale_s", *RANGES)):
            self._build(changes)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _store(self, topic: str, values: dict[str, float], stamp) -> float | None:
        """Keep the values of one message, or latch a fault for its topic (until a good one).

        A stamp more than ``SOURCE_RESTART_S`` before the previous one of its topic resets the
        time-dependent state first (the source restarted); a leftover of the run before a
        backward clock jump is dropped.

        Returns the sample's stamp [s] when it was accepted, else None.
        """
        now = self._now()
        t = stamp.sec + stamp.nanosec * 1e-9
        if t == 0.0:
            t = now  # unstamped message: its receive time
        verdict, text = self._in.check(topic, values, t, now)
        if verdict == "leftover":
            self.time_base["leftovers_dropped"] += 1
            return None
        if verdict == "fault":
            return None
        if verdict == "restart":
            self._reset_time_base(text)
            self._in.old_base = None
        self._in.accept(topic, values, t, now)
        for name, value in values.items():
            if self._queue.has_history(name):
                self._queue.add_history(name, t, float(value))
        return t

    # ------------------------------------------------------------------ time base
    def _on_time_jump(self, before: float | None, now: float, text: str) -> None:
        """Clock jump (lambda_common.time_jump): reset unless the state is on the new base already."""
        self.time_base["jumps"] += 1
        action, margin = jump_action(before, now, self._newest_stamp(), SOURCE_RESTART_S)
        if action == "already":  # a source restart was seen first
            self._report_time_event(f"{text}: estimator already reset when the input stamps went back")
            return
        self._reset_time_base(f"{text}: estimator reset")
        if margin is not None:  # a jump (not a ROS-time switch): leftovers of the old run are dropped
            self._in.old_base = (margin, before)

    def _newest_stamp(self) -> float | None:
        """Latest time [s] the time-dependent state refers to (None if there is none)."""
        times = [v for v in (self._in.newest_stamp(), self._queue.newest_stamp()) if v is not None]
        last = getattr(self.estimator, "_t", None)
        if last is not None:
            times.append(last)
        return max(times, default=None)

    def _reset_time_base(self, message: str) -> None:
        """Forget every input, sample and estimator state of the old time base; WARN why."""
        self._in.clear()
        self._queue.clear()
        self._probe.clear()
        if self._period is not None:
            self._period.reset()
        if self.estimator is not None:
            self.estimator.reset()
        self.time_base["resets"] += 1
        self._report_time_event(message)

    def _report_time_event(self, message: str) -> None:
        self._time_report.event(message, **self.time_base)

    def _report_time(self) -> None:
        self._time_report.tick(**self.time_base)

    def _on_joints(self, msg) -> None:
        try:
            self._joints(msg)
        finally:  # counted once handled (estimates included): lock-step tests wait on it
            self.received[contract.JOINT_STATES.name] += 1

    def _joints(self, msg) -> None:
        topic = contract.JOINT_STATES.name
        try:
            found = joint_values(msg.name, msg.velocity, msg.effort, contract.JOINT_ENGINE, contract.JOINT_TURBOCHARGER)
            t = self._store(topic, found, msg.header.stamp)
        except Exception as exc:  # malformed message: never crash
            self._in.faults[topic] = f"malformed {topic}: {exc}"
            return
        if t is None:
            return
        self._joint_received += 1
        if self._sample_mode():
            self._queue.add_joint(t, found, float(self.get_parameter("min_sample_interval_s").value))
            self._process_pending()

    def _on_pressure(self, msg) -> None:
        try:
            self._store(contract.INTAKE_PRESSURE.name, {"p_im": float(msg.fluid_pressure)}, msg.header.stamp)
            if self._sample_mode():
                self._process_pending()
        finally:
            self.received[contract.INTAKE_PRESSURE.name] += 1

    def _on_temperature(self, msg) -> None:
        try:
            T_im = float(msg.temperature) + _KELVIN
            self._store(contract.INTAKE_TEMPERATURE.name, {"T_im": T_im}, msg.header.stamp)
            if self._sample_mode():
                self._process_pending()
        finally:
            self.received[contract.INTAKE_TEMPERATURE.name] += 1

    def _on_probe(self, msg) -> None:
        """Physical probe (``fused``): kept with its receive time until the next estimate."""
        try:
            v = float(msg.data)
            if self.get_parameter("estimator").value == "fused":
                self._probe.add(self._now(), v)
        except Exception:  # malformed message: never crash (the fusion sees a silent probe)
            pass
        finally:
            self.received[contract.EXHAUST_LAMBDA.name] += 1

    # ------------------------------------------------------------------ sample trigger
    def _sample_mode(self) -> bool:
        return self.get_parameter("trigger").value == "sample"

    def _waits_for(self) -> tuple[str, ...]:
        return waits_for(self.get_parameter("estimator").value, bool(self.get_parameter("use_T_im").value))

    def _process_pending(self) -> None:
        """Compute every waiting joint sample whose pressure (temperature) sample is known."""
        waits = self._waits_for() if self.get_parameter("wait_for_pressure").value else ()
        limit = int(self.get_parameter("max_pending").value)
        timeout = float(self.get_parameter("stale_timeout_s").value)
        for t, joint in self._queue.pop_ready(waits, limit, timeout):
            self._estimate_sample(t, joint)

    def _estimate_sample(self, t: float, joint: dict[str, float]) -> None:
        if self.estimator is None:
            self.diagnostics.set("estimate", ERROR, "no estimator (see configuration)")
            return
        if self._in.faults:
            self.diagnostics.set("estimate", ERROR, "; ".join(sorted(self._in.faults.values())))
            return
        inputs = sample_inputs(
            self._queue,
            t,
            joint,
            self.get_parameter("estimator").value,
            bool(self.get_parameter("use_T_im").value),
            float(self.get_parameter("stale_timeout_s").value),
        )
        if not hasattr(inputs, "N_e"):  # (level, message): why not
            self.diagnostics.set("estimate", *inputs)
            return
        self._run_estimator(t, *inputs)

    # ------------------------------------------------------------------ estimator cycle
    def _check_silence(self) -> bool:
        """Report a missing estimator, input faults, missing or stale inputs in diagnostics.

        Returns
        -------
        bool
            True when every required input is present and fresh (nothing is computed here).
        """
        if self.estimator is None:
            self.diagnostics.set("estimate", ERROR, "no estimator (see configuration)")
            return False
        problem = input_problem(
            self._in,
            self.get_parameter("estimator").value,
            self._now(),
            float(self.get_parameter("stale_timeout_s").value),
        )
        if problem is not None:
            self.diagnostics.set("estimate", *problem)
            return False
        return True

    def _report_samples(self) -> None:
        js = self.joint_samples
        self.diagnostics.set(
            "joint_samples",
            OK,
            f"{js['received']} joint samples, {js['merged']} merged into the sample of their cycle, "
            f"{js['dropped']} dropped (their cycle was estimated already)",
            min_sample_interval_s=self.get_parameter("min_sample_interval_s").value,
            **js,
        )

    def _report_timing(self) -> None:
        if self._period is None:
            return
        r = self._period.summary()
        self.diagnostics.set("timing", r.level, f"estimates: {r.message}", **r.values())

    def _on_timer(self) -> None:
        self._report_samples()
        self._report_time()
        self._report_timing()
        if self._sample_mode():
            self._check_silence()  # the sample trigger computes on input; the timer only reports
            return
        if not self._check_silence():
            return
        now = self._now()
        use_T_im = bool(self.get_parameter("use_T_im").value)
        timeout = float(self.get_parameter("stale_timeout_s").value)
        self._run_estimator(now, *timer_inputs(self._in, use_T_im, now, timeout))

    def _run_estimator(self, t: float, N_e: float, N_tc: float, p_im, T_e, T_im) -> None:
        """Feed one sample to the estimator and publish the estimate (or report why not)."""
        last_t = getattr(self.estimator, "_t", None)
        if last_t is not None and t < last_t:  # timer trigger on a clock that stepped back unannounced
            self._reset_time_base(f"node clock went back from {last_t:.3f} s to {t:.3f} s: estimator reset")
        fused = hasattr(self.estimator, "probe_sample")
        if fused:  # the probe samples received up to this estimate's time, in order
            for sample in self._probe.take_until(t):
                self.estimator.probe_sample(*sample)
        est = self.estimator.update(t, N_e, N_tc, p_im, T_e, T_im)
        if self._period is not None and est.valid:
            self._period.tick(t)
        if fused:
            self._report_fusion()
        if not est.valid:
            self.diagnostics.set("estimate", ERROR, f"estimate invalid: {est.reason}")
            return
        for topic, value in (
            (contract.LAMBDA_VIRTUAL, est.lambda_),
            (contract.VIRTUAL_ETA_V, est.eta_v),
            (contract.VIRTUAL_AIR_FLOW, est.m_air),
            (contract.VIRTUAL_FUEL_FLOW, est.m_f),
        ):
            self._pub[topic.name].publish(self._Float64(data=float(value)))
        self.published += 1
        level = OK if not est.reason else WARN
        self.diagnostics.set(
            "estimate",
            level,
            est.reason or "ok",
            **{"lambda": f"{est.lambda_:.3f}", "eta_v": f"{est.eta_v:.3f}", "m_f": f"{est.m_f:.5f}"},
        )

    def _report_fusion(self) -> None:
        warn, text, values = self.estimator.status.diagnostic()
        self.diagnostics.set("fusion", WARN if warn else OK, text, **values)

    def destroy_node(self):
        """Unregister the clock jump callback, then destroy the node."""
        if getattr(self, "_jump_handle", None) is not None:  # None: a half-built node
            self._jump_handle.unregister()
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_virtual_sensor virtual_sensor``."""
    return run_node(VirtualSensorNode, args)


if __name__ == "__main__":
    sys.exit(main())
