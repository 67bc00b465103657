"""μ-controller lifecycle node driving the EM inverter command (thin ROS shell of the cores).

States (rclpy lifecycle): *unconfigured* (start) → ``configure`` validates every parameter
(:func:`~lambda_mu_controller.controller_params.load_params`), reads the reference map and builds
the controller and its inputs → *inactive* → ``activate`` starts the period timer (``period_s``,
wall or ``use_sim_time``) that steps :class:`~lambda_mu_controller.controller_core.ControllerCore`
and publishes ``EM_COMMAND`` → *active*. Deactivate, cleanup, shutdown, errors, a failing period
and the process' SIGINT/SIGTERM publish the safe command 0 V. A transition the state machine does
not offer (``cleanup`` while active, an unknown id) is refused with a reason (log, ``lifecycle``
diagnostic); what parameter calls may change, and the provenance of the running controller, are
those of :mod:`lambda_mu_controller.controller_modes` (the design swaps only as a whole).

Topics (:mod:`lambda_common.contract`): feedback λ from ``LAMBDA_VIRTUAL`` (``feedback_topic:
virtual``) or ``EXHAUST_LAMBDA`` (``physical``); λ_ref from ``LAMBDA_REFERENCE`` (``reference.source:
topic``), a constant, or the map λ_ref(T_ice, N_e) of Sec. 6.3 addressed by N_e (``engine`` joint
of ``JOINT_STATES``, rad/s) and, with ``reference.torque_input: demand`` (default), the torque
demand T_ice^opt = the water-brake set-point ``WATERBRAKE_TORQUE_SETPOINT`` [N·m], or with
``engine`` the measured engine torque. The λ_ref in use is published on ``LAMBDA_REFERENCE``
(unless it comes from there). Output ``EM_COMMAND`` [V]; ``DIAGNOSTICS``: ``controller``,
``period`` (achieved rate, missed periods, worst lateness), ``parameters``, ``lifecycle``,
``time``, ``runtime``.

Inputs are newest-wins (:class:`lambda_common.latest.LatestInput`): each period takes the latest
sample of every input, so a flood costs one take per period and cannot starve the timer. A
sample's age counts from its publication (DDS source stamp, wall clock; under ``use_sim_time``
from the period that took it); samples from before an activation are discarded.

Time going backwards (``use_sim_time``: simulator restarted, bag looped; rclpy's jump callback,
a ROS-time switch, or a period whose clock reads ``CLOCK_JUMP_BACK_S`` before the previous one)
restarts the controller as an activation does (0 V at once, state zero, inputs forgotten, the
recovery hold afresh); the ``time`` diagnostic is WARN for ``TIME_WARN_S``.
"""

from __future__ import annotations

import math
import sys
import threading
import time

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from lambda_common import contract, lockstep
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.loader import LoadError
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.period_stats import PeriodStats
from lambda_common.runtime import run_node
from lambda_common.time_jump import CLOCK_JUMP_BACK_S, TimeEventReport, watch_backward_jumps
from lambda_mu_controller import controller_modes as modes
from lambda_mu_controller.controller_core import ControllerCore
from lambda_mu_controller.controller_inputs import ControllerInputs
from lambda_mu_controller.controller_params import DEFAULTS, DESCRIPTIONS, ControllerParams, load_params
from lambda_mu_controller.reference_map import ReferenceSelector

__all__ = ["MuControllerNode", "main"]

NODE_NAME = "mu_controller"


@explicit_lifetime
class MuControllerNode(LifecycleNode):
    """Lifecycle node running the λ controller on the EM inverter command.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``, ``parameter_overrides``,
        ...). The node name is ``mu_controller``.
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._lockstep = lockstep.Participant(self, stage=2, ready=lambda: self._active)  # lambda_common.lockstep
        self._lock = threading.RLock()
        self._internal = False  # the node sets its own parameters (metadata cleared at configure)
        given = getattr(self, "_parameter_overrides", {})
        for name, default in DEFAULTS.items():
            desc = DESCRIPTIONS.get(name, "design metadata written by synth" if name.startswith("metadata.") else "")
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, dynamic_typing=True))
        for name, override in given.items():
            if name.startswith("metadata.") and not self.has_parameter(name):
                desc = ParameterDescriptor(description="design metadata", dynamic_typing=True)
                self.declare_parameter(name, override.value, desc)
        self._staging = modes.DesignStaging(given)
        self.diagnostics = DiagnosticsPublisher(self)
        self._cmd_pub = self.create_publisher(
            contract.msg_class(contract.EM_COMMAND), contract.EM_COMMAND.name, contract.qos_profile(contract.EM_COMMAND)
        )
        ref_t = contract.LAMBDA_REFERENCE
        self._ref_pub = self.create_publisher(contract.msg_class(ref_t), ref_t.name, contract.qos_profile(ref_t))
        self._core: ControllerCore | None = None
        self._reference: ReferenceSelector | None = None
        self._maps: dict = {}  # path -> ReferenceMap read at configure / while inactive
        self._io: ControllerInputs | None = None
        self._timer = None
        self._active = False
        self._stats = PeriodStats(0.01)
        self._last_tick_ns: int | None = None
        self._last_diag: tuple | None = None
        self._last_diag_t = -math.inf
        self.fingerprint = ""
        self.last_rejection: str = ""
        self.time_jumps = 0  # backward clock jumps and ROS-time switches handled
        self._time_report = TimeEventReport(self, self.diagnostics, self._now_s)
        self.add_pre_set_parameters_callback(self._on_pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._guard_change_state()
        self.diagnostics.set("controller", OK, "unconfigured: waiting for configure")
        self.diagnostics.set("time", OK, "no time jump", jumps=0)
        self._jump_handle = watch_backward_jumps(self, self._on_time_jump, now=self._now_s)
        self._time_timer = self.create_timer(1.0, self._report_time)
        self.get_logger().info("mu_controller started (unconfigured)")
        if self.get_parameter("autostart").value is True:
            if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
                self.trigger_activate()

    # ------------------------------------------------------------------ lifecycle guard
    def _state(self) -> str:
        return self._state_machine.current_state[1]

    def _guard_change_state(self) -> None:
        srv = getattr(self, "_service_change_state", None)
        if srv is None:
            return
        inner = srv.callback

        def guarded(request, response):
            state = self._state()
            reason = modes.transition_refusal(
                state, request.transition.id, request.transition.label, self._state_machine.available_transitions
            )
            if reason is None:
                try:
                    return inner(request, response)
                except Exception as exc:  # never out of the executor: refuse, fail safe
                    reason = f"transition failed in state {state}: {exc}"
                    self.publish_safe_command()
            self.get_logger().warning(reason)
            self.diagnostics.set("lifecycle", WARN, reason)
            response.success = False
            return response

        srv.callback = guarded

    # ------------------------------------------------------------------ parameters
    def _values(self) -> dict:
        return {
            name: p.value
            for name, p in self.get_parameters_by_prefix("").items()
            if name in DEFAULTS or name.startswith("metadata.")
        }

    def _on_pre_set_parameters(self, parameters):
        """Add the metadata a complete design swapped while configured does not give (cleared)."""
        try:
            with self._lock:
                review = modes.review_change(
                    self._state(), {p.name: p.value for p in parameters}, self._values(), self._maps.__contains__
                )
        except Exception:  # judged again (and refused with the reason) by the set callback
            return parameters
        return [*parameters, *(Parameter(n, value="") for n in review.clear_metadata)]

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        try:
            with self._lock:
                return self._set_parameters(parameters)
        except Exception as exc:  # never out of the parameter service
            return self._reject([f"cannot apply: {type(exc).__name__}: {exc}"])

    def _set_parameters(self, parameters) -> SetParametersResult:
        if self._internal:
            return SetParametersResult(successful=True)
        changes = {p.name: p.value for p in parameters}
        state = self._state()
        review = modes.review_change(state, changes, self._values(), self._maps.__contains__)
        if review.reasons:
            return self._reject(review.reasons)
        if self._core is None:  # unconfigured: the full check runs at configure
            self._staging.record(changes)
            return SetParametersResult(successful=True)
        candidate = {**self._values(), **changes}
        params, reasons = load_params(candidate)
        if params is None:
            return self._reject(reasons)
        self._apply(params)
        self.fingerprint = modes.design_fingerprint(candidate)
        what = "swapped the controller" if review.swap else "accepted parameter change"
        self.diagnostics.set("parameters", OK, what, changed=sorted(changes)[:20], controller_sha256=self.fingerprint)
        if review.swap:
            self.get_logger().info(f"controller swapped: {params.controller_type}, sha256 {self.fingerprint[:12]}")
        return SetParametersResult(successful=True)

    def _reject(self, reasons: list[str]) -> SetParametersResult:
        reason = "; ".join(reasons)
        self.last_rejection = reason
        self.get_logger().warning(f"parameter change rejected: {reason}", throttle_duration_sec=1.0)
        self.diagnostics.set("parameters", WARN, f"rejected: {reason}")
        return SetParametersResult(successful=False, reason=reason)

    def _apply(self, params: ControllerParams) -> None:
        """Swap in validated parameters while configured (bumpless), rebuilding inputs as needed."""
        old = self._core.params
        io_changed = (
            params.feedback_topic != old.feedback_topic
            or params.reference_source != old.reference_source
            or params.reference_map_file != old.reference_map_file
            or params.reference_torque_input != old.reference_torque_input
        )
        reference = self._make_reference(params) if io_changed else self._reference
        reference.value = params.reference_value
        self._core.swap(params)
        if io_changed:
            self._reference = reference
            self._make_inputs(params)
        if params.period_s != old.period_s:
            self._stats = PeriodStats(params.period_s)
            if self._timer is not None:
                self._start_timer(params.period_s)

    # ------------------------------------------------------------------ inputs
    def _make_reference(self, params: ControllerParams) -> ReferenceSelector:
        ref_map = None
        if params.reference_source == "map":
            ref_map = self._maps.get(params.reference_map_file)
            if ref_map is None:  # never while active (controller_modes refuses the change)
                ref_map = modes.read_reference_map(params.reference_map_file)
                self._maps = {params.reference_map_file: ref_map}
        return ReferenceSelector(params.reference_source, params.reference_value, ref_map)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _make_inputs(self, params: ControllerParams) -> None:
        if self._io is not None:
            self._io.destroy()
        self._io = ControllerInputs(self, params)
        self._forget_inputs()

    def _forget_inputs(self) -> None:
        """Drop every sample taken or waiting (activation, a new time base)."""
        if self._io is not None:
            self._io.forget()
        ref = self._reference
        if ref is not None:
            self._reference = ReferenceSelector(ref.source, ref.value, ref.ref_map)

    def _start_timer(self, period_s: float) -> None:
        self._stop_timer()
        self._last_tick_ns = None
        self._timer = self.create_timer(period_s, self._tick)

    def _stop_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None

    def publish_command(self, cmd: float) -> None:
        """Publish an inverter command [V] on ``EM_COMMAND``."""
        self._cmd_pub.publish(contract.msg_class(contract.EM_COMMAND)(data=float(cmd)))

    def publish_safe_command(self) -> None:
        """Publish the safe command 0 V (and reset the core so it needs fresh data to resume)."""
        with self._lock:
            if self._core is not None:
                self._core.safe_stop()
            self.publish_command(0.0)

    # ------------------------------------------------------------------ control period
    def _tick(self) -> None:
        with self._lock:
            core, ref = self._core, self._reference
            if core is None or not self._active:
                return
            try:
                self._control_period(core, ref)
            except Exception as exc:  # never leave a command standing: 0 V, fault, keep running
                self.publish_safe_command()
                message = f"control period failed: {type(exc).__name__}: {exc}; safe command 0 V"
                self.diagnostics.set("controller", ERROR, message)
                self.get_logger().error(message, throttle_duration_sec=5.0)

    def _control_period(self, core: ControllerCore, ref: ReferenceSelector) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if self._last_tick_ns is not None and now_ns < self._last_tick_ns - CLOCK_JUMP_BACK_S * 1e9:
            # the clock stepped back without a jump callback (e.g. system time set back)
            self._restart_time_base(
                f"node clock went back from {self._last_tick_ns * 1e-9:.3f} s to {now_ns * 1e-9:.3f} s"
            )
            ref = self._reference
        self._last_tick_ns = now_ns
        t = now_ns * 1e-9
        self._stats.tick(t)
        self._io.take(t, ref, self.get_clock().ros_time_is_active)
        lam, t_meas = self._io.feedback
        lam_ref, t_ref = ref.current(t, lam)  # lam: the assist-only policy on load reductions
        cmd = core.step(lam, lam_ref, t, t_meas, t_ref)
        self.publish_command(cmd)
        if core.params.reference_source != "topic" and lam_ref is not None and math.isfinite(lam_ref):
            self._ref_pub.publish(contract.msg_class(contract.LAMBDA_REFERENCE)(data=float(lam_ref)))
        self._report(core, t, lam, lam_ref, cmd)

    # ------------------------------------------------------------------ time base
    def _on_time_jump(self, _before, _now, text: str) -> None:
        """Clock jump (lambda_common.time_jump): a backward jump or ROS time on/off restarts the controller."""
        with self._lock:
            self._restart_time_base(text)

    def _restart_time_base(self, what: str) -> None:
        """Restart everything that depends on the node clock, as an activation does; WARN why."""
        self.time_jumps += 1
        core = self._core
        if core is None:
            message = f"{what}: nothing to reset (unconfigured)"
        else:
            core.safe_stop()  # 0 V, state zero, fresh data and the recovery hold needed to resume
            self._forget_inputs()  # their stamps are on the old time base
            self._last_tick_ns = None
            self._stats.reset()
            self._last_diag, self._last_diag_t = None, -math.inf
            if self._active:
                self.publish_command(0.0)
                message = (
                    f"{what}: controller reset, command 0 V; control resumes after "
                    f"{core.params.recovery_hold_s:g} s of valid feedback and reference on the new time base"
                )
            else:
                message = f"{what}: controller reset (inactive)"
        self._time_report.event(message, jumps=self.time_jumps)

    def _report_time(self) -> None:
        self._time_report.tick(jumps=self.time_jumps)
        if self._active:
            s = self._stats.summary()
            self.diagnostics.set("period", s.level, s.message, **s.values())

    def _report(self, core: ControllerCore, t: float, lam, lam_ref, cmd: float) -> None:
        st = core.status
        # the reason without its changing figures (ages, hold progress) decides "changed"
        key = (st.level, st.mode, st.message.split(" (")[0].split(":")[0], st.saturated)
        changed = key != self._last_diag
        if not changed and t - self._last_diag_t < 0.5:
            return
        self._last_diag, self._last_diag_t = key, t
        if changed and st.level == ERROR:
            self.get_logger().error(st.message, throttle_duration_sec=5.0)
        s = self._stats.summary()
        self.diagnostics.set(
            "controller",
            st.level,
            st.message,
            mode=st.mode,
            controller_type=core.params.controller_type,
            controller_sha256=self.fingerprint,
            command_v=f"{cmd:.6f}",
            lambda_meas=lam,
            lambda_ref=lam_ref,
            saturated=st.saturated,
            rate_limited=st.rate_limited,
            ticks=s.total_ticks,
            missed_periods=s.total_missed,
        )

    # ------------------------------------------------------------------ lifecycle
    def _clear_stale_metadata(self) -> None:
        stale = self._staging.stale_metadata(self._values())
        if stale:
            self._internal = True
            try:
                self.set_parameters([Parameter(n, value="") for n in stale])
            finally:
                self._internal = False
            self.get_logger().info(f"cleared {stale}: not given with the controller changed since the last configure")

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Validate all parameters, read the reference map and build controller and inputs."""
        with self._lock:
            self._clear_stale_metadata()
            values = self._values()
            params, reasons = load_params(values)
            if params is None:
                return self._configure_failed("; ".join(reasons))
            try:
                self._maps = {}
                reference = self._make_reference(params)
            except (OSError, ValueError, LoadError) as exc:
                return self._configure_failed(f"reference.map_file {params.reference_map_file!r}: {exc}")
            self._staging.reset()
            self._core = ControllerCore(params)
            self._reference = reference
            self._stats = PeriodStats(params.period_s)
            self._make_inputs(params)
            self.fingerprint = modes.design_fingerprint(values)
            self.diagnostics.set(
                "controller",
                OK,
                f"inactive: {params.controller_type} controller loaded",
                nx=params.nx,
                period_s=params.period_s,
                controller_sha256=self.fingerprint,
                **{f"metadata.{k}": v for k, v in params.metadata.items() if v},
            )
            self.get_logger().info(f"configured: {params.controller_type}, period {params.period_s} s")
            return TransitionCallbackReturn.SUCCESS

    def _configure_failed(self, reason: str) -> TransitionCallbackReturn:
        self.last_rejection = reason
        self.get_logger().error(f"configure rejected: {reason}")
        self.diagnostics.set("controller", ERROR, f"configure rejected: {reason}")
        return TransitionCallbackReturn.FAILURE

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start commanding (from 0 V, after fresh valid data for the recovery hold time)."""
        with self._lock:
            self._core.safe_stop()
            self._forget_inputs()
            self._stats.reset()
            self._active = True
            self._start_timer(self._core.params.period_s)
            self.diagnostics.set("controller", WARN, "active: waiting for valid feedback and reference")
            self.get_logger().info("active")
            return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop commanding and publish the safe command 0 V."""
        with self._lock:
            self._active = False
            self._stop_timer()
            self.publish_safe_command()
            self.diagnostics.set("controller", OK, "inactive: safe command 0 V published")
            return TransitionCallbackReturn.SUCCESS

    def _teardown(self, level: int, message: str) -> TransitionCallbackReturn:
        with self._lock:
            self._active = False
            self._stop_timer()
            self.publish_safe_command()
            if self._io is not None:
                self._io.destroy()
            self._io, self._core, self._reference = None, None, None
            self.diagnostics.set("controller", level, message)
            return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish 0 V and drop the controller (back to unconfigured)."""
        return self._teardown(OK, "unconfigured: safe command 0 V published")

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish 0 V and drop the controller (finalized)."""
        return self._teardown(OK, "finalized: safe command 0 V published")

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish 0 V after a failing transition and return to unconfigured."""
        return self._teardown(ERROR, "transition error: safe command 0 V published")

    # ------------------------------------------------------------------ introspection
    @property
    def core(self) -> ControllerCore | None:
        """The running controller core (None while unconfigured)."""
        return self._core

    @property
    def missed_periods(self) -> int:
        """Periods missed since activation (PeriodStats on the node clock)."""
        return self._stats.total_missed

    def latest_input(self, name: str) -> float | None:
        """Newest value of input ``feedback``, ``reference`` or ``demand`` (taken or still waiting)."""
        with self._lock:
            return None if self._io is None else self._io.latest(name)

    @property
    def period_summary(self):
        """:class:`lambda_common.period_stats.PeriodSummary` of the control period."""
        return self._stats.summary()

    def destroy_node(self):
        """Unregister the clock jump callback, then destroy the node."""
        if getattr(self, "_jump_handle", None) is not None:  # None: a half-built node
            self._jump_handle.unregister()
        return super().destroy_node()


def _on_process_shutdown(node: MuControllerNode) -> None:
    """SIGINT/SIGTERM (or repeated failures): publish the safe command 0 V before the node is destroyed."""
    node.publish_safe_command()
    node.get_logger().info("stopped: safe command 0 V published")
    time.sleep(0.05)  # let the reliable 0 V leave before the context shuts down


def _on_error(node: MuControllerNode, exc: BaseException) -> None:
    node.publish_safe_command()


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_mu_controller mu_controller``."""
    return run_node(MuControllerNode, args, on_shutdown=_on_process_shutdown, on_error=_on_error)


if __name__ == "__main__":
    sys.exit(main())
