"""Water-brake load-profile bridge: ROS node around :class:`waterbrake_bridge.runner.ProfileRunner`.

Loads a profile (parameter ``profile_file``: a path, or a file name in the package's ``config/``),
publishes the torque set-point at ``publish_rate_hz`` while a profile runs (held when paused or
finished, ramped down after an abort), reads the engine speed from the joint states for the
propeller law, and reports progress on the profile-status topic (JSON) and in diagnostics.
Services ``~/start`` (start or resume), ``~/pause``, ``~/abort`` (std_srvs/Trigger).

Time going backwards (``use_sim_time``: the plant simulator restarted at 0, a bag replayed again
or in a loop): on a backward jump of the node clock by more than
``lambda_common.time_jump.CLOCK_JUMP_BACK_S`` (rclpy ``Clock.create_jump_callback``; also ROS
time switched on/off) the simulated test bed has started over, and the bridge does what a bridge
started with it would do:

* a *running* or *finished* profile starts again: from its beginning at the new time with
  ``autostart`` (the simulated graph: the experiment runs again in step with the simulator; the
  set-points equal those of a bridge started at the jump), else it goes back to *idle* (loaded,
  nothing published) until ``~/start``;
* a *paused* or *aborted* profile (an operator's decision) is kept: paused holds its set-point and
  profile time (``~/start`` resumes there), an abort ramp goes on from the torque it had reached.

The profile's clock is the node clock plus an offset that absorbs the jump, so it never runs
backwards (an abort ramp would otherwise freeze until the clock passed the old time).  The latest
engine speed is forgotten (received on the old time base).  WARN in the ``time`` diagnostic for
``TIME_WARN_S`` ("simulated time went back from X s to Y s: profile ... restarted"), then OK.
"""

from __future__ import annotations

import json
import math
import pathlib
import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_srvs.srv import Trigger

from lambda_common import contract, lockstep
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.runtime import run_node
from lambda_common.time_jump import TimeEventReport, watch_backward_jumps
from waterbrake_bridge.limits import default_torque_curve, load_torque_curve
from waterbrake_bridge.loader import ProfileError, load_profile
from waterbrake_bridge.runner import ABORTED, FINISHED, IDLE, PAUSED, RUNNING, ProfileRunner

PARAMETERS = {
    "profile_file": "",  # path, or a file name in share/waterbrake_bridge/config (exp1_steps.yaml)
    "publish_rate_hz": 50.0,  # set-point publication rate
    "status_rate_hz": 2.0,  # profile-status / diagnostics rate
    "abort_torque": 0.0,  # [N*m] set-point reached after an abort
    "abort_rate": 100.0,  # [N*m/s] slope of the abort ramp
    "speed_timeout": 0.5,  # [s] engine speed older than this is not used by the propeller law
    "publish_speed_setpoint": False,  # also publish the profile's engine speed set-point
    "torque_curve_file": "",  # engine full-load curve YAML; "" = built-in assumed 3176B curve
    "autostart": False,  # start the profile as soon as it is loaded
}


def resolve_profile_path(name: str) -> pathlib.Path:
    """Return the path of a profile given as a path or as a file name in the package's ``config/``.

    Parameters
    ----------
    name : str

    Returns
    -------
    pathlib.Path
    """
    p = pathlib.Path(name).expanduser()
    if p.is_file():
        return p
    candidates = [pathlib.Path(__file__).resolve().parent.parent / "config" / name]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.insert(0, pathlib.Path(get_package_share_directory("waterbrake_bridge")) / "config" / name)
    except Exception:
        pass
    for c in candidates:
        if c.is_file():
            return c
    raise ProfileError([(name, 0, "profile_file", "file not found (neither a path nor in config/)")])


@explicit_lifetime
class WaterbrakeBridgeNode(Node):
    """Water-brake load-profile bridge."""

    def __init__(self, **kwargs):
        super().__init__("waterbrake_bridge", **kwargs)
        self._lockstep = lockstep.Participant(self, stage=1)  # deterministic SIL (lambda_common.lockstep)
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.diagnostics = DiagnosticsPublisher(self)
        self.runner: ProfileRunner | None = None
        self._omega: tuple[float, float] | None = None  # (rad/s, profile clock s)
        self._last_state = None
        self._clock_offset = 0.0  # [s] profile clock = node clock + offset (absorbs backward jumps)
        self._before_jump: float | None = None  # profile clock just before a jump [s]
        self._time_report = TimeEventReport(self, self.diagnostics, self._now)  # on the profile clock
        self.time_jumps = 0
        f64 = contract.msg_class(contract.WATERBRAKE_TORQUE_SETPOINT)
        self._f64 = f64
        self._pub_sp = self.create_publisher(
            f64,
            contract.WATERBRAKE_TORQUE_SETPOINT.name,
            contract.qos_profile(contract.WATERBRAKE_TORQUE_SETPOINT),
        )
        self._pub_speed = self.create_publisher(
            f64, contract.ENGINE_SPEED_SETPOINT.name, contract.qos_profile(contract.ENGINE_SPEED_SETPOINT)
        )
        status = contract.WATERBRAKE_PROFILE_STATUS
        self._pub_status = self.create_publisher(contract.msg_class(status), status.name, contract.qos_profile(status))
        self.create_subscription(
            contract.msg_class(contract.JOINT_STATES),
            contract.JOINT_STATES.name,
            self._on_joints,
            contract.qos_profile(contract.JOINT_STATES),
        )
        self.create_service(Trigger, "~/start", self._srv(self._start))
        self.create_service(Trigger, "~/pause", self._srv(lambda now: self.runner.pause(now)))
        self.create_service(Trigger, "~/abort", self._srv(lambda now: self.runner.abort(now)))
        self._curve = default_torque_curve()
        problems = []
        for name in PARAMETERS:
            reason = self._validate(name, self._p(name))
            if reason:
                problems.append(reason)
        if not problems and self._p("torque_curve_file"):
            try:
                self._curve = load_torque_curve(self._p("torque_curve_file"))
            except (OSError, ValueError) as exc:
                problems.append(f"torque_curve_file: {exc}")
        if problems:
            self.diagnostics.set("configuration", ERROR, "; ".join(problems))
        elif self._p("profile_file"):
            try:
                self._load(self._p("profile_file"))
            except ProfileError as exc:
                self.diagnostics.set("profile", ERROR, f"profile rejected: {exc}")
                self.get_logger().error(f"profile rejected: {exc}")
        else:
            self.diagnostics.set("profile", WARN, "no profile_file configured: waiting")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._timer = self.create_timer(1.0 / float(self._p("publish_rate_hz")), self._tick)
        self._status_timer = self.create_timer(1.0 / float(self._p("status_rate_hz")), self._report)
        self.diagnostics.set("time", OK, "no time jump", jumps=0)
        self._jump_handle = watch_backward_jumps(self, self._on_time_jump, pre_callback=self._on_pre_jump)
        if self.runner is not None and self._p("autostart"):
            self.runner.start(self._now())
        self.get_logger().info(
            "waterbrake_bridge started"
            + (f": profile {self.runner.profile.name}" if self.runner else " (no profile loaded)")
        )

    # ----------------------------------------------------------------- helpers
    def _p(self, name):
        return self.get_parameter(name).value

    def _node_now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _now(self) -> float:
        """Profile clock [s]: the node clock, continued across backward jumps."""
        return self._node_now() + self._clock_offset

    # ----------------------------------------------------------------- time jumps
    def _on_pre_jump(self) -> None:
        try:
            self._before_jump = self._now()
        except Exception:  # never raise into rclpy's clock
            self._before_jump = None

    def _on_time_jump(self, _before, node_now: float, text: str) -> None:
        """Clock jump (lambda_common.time_jump): simulated time went back, or ROS time switched on/off."""
        if self._before_jump is not None:  # keep the profile clock continuous
            self._clock_offset = self._before_jump - node_now
        self._before_jump = None
        self._restart_time_base(text)

    def _restart_time_base(self, text: str) -> None:
        """Do with the profile what a bridge started at the new time would do (module docstring)."""
        self.time_jumps += 1
        self._omega = None  # received on the old time base
        now = self._now()
        runner = self.runner
        if runner is None:
            what = "no profile loaded"
        elif runner.state in (RUNNING, FINISHED):
            was = f"{runner.state} at t = {runner.profile_time(now):.2f} s"
            self.runner = ProfileRunner(runner.profile, runner.abort_torque, runner.abort_rate, runner.limits)
            self._last_state = None
            if self._p("autostart"):
                self.runner.start(now)
                what = f"profile {runner.profile.name} restarted from its beginning (was {was})"
            else:
                what = f"profile {runner.profile.name} back to idle, start it with ~/start (was {was})"
        elif runner.state == PAUSED:
            what = f"profile {runner.profile.name} stays paused at t = {runner.profile_time(now):.2f} s"
        elif runner.state == ABORTED:
            what = f"profile {runner.profile.name} aborted: the ramp to {runner.abort_torque:g} N*m goes on"
        else:
            what = f"profile {runner.profile.name} idle"
        self._time_report.event(f"{text}: {what}", jumps=self.time_jumps)
        self._report()

    def _report_time(self) -> None:
        self._time_report.tick(jumps=self.time_jumps)

    def _load(self, name: str) -> None:
        profile = load_profile(resolve_profile_path(name), curve=self._curve)
        self.runner = ProfileRunner(profile, float(self._p("abort_torque")), float(self._p("abort_rate")))
        self._last_state = None
        self.diagnostics.set(
            "profile",
            OK,
            f"loaded {profile.name}: {len(profile.segments)} segments, {profile.duration:.1f} s (idle)",
            source=profile.source,
        )
        self.get_logger().info(f"loaded profile {profile.name} from {profile.source}")

    @staticmethod
    def _validate(name, value) -> str | None:
        default = PARAMETERS.get(name)
        if default is None:
            return None
        if isinstance(default, bool):
            return None if isinstance(value, bool) else f"{name} must be a bool"
        if isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                return f"{name} must be a finite number"
        if isinstance(default, str) and not isinstance(value, str):
            return f"{name} must be a string"
        if name in ("publish_rate_hz", "status_rate_hz") and not 0.1 <= value <= 1000.0:
            return f"{name} must be within 0.1 .. 1000 Hz"
        if name in ("abort_rate", "speed_timeout") and value <= 0:
            return f"{name} must be > 0"
        if name == "abort_torque" and value < 0:
            return "abort_torque must be >= 0 (a water brake only absorbs)"
        return None

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            reason = self._validate(p.name, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == "torque_curve_file":
                try:
                    self._curve = load_torque_curve(p.value) if p.value else default_torque_curve()
                except (OSError, ValueError) as exc:
                    return SetParametersResult(successful=False, reason=f"torque_curve_file: {exc}")
            if p.name == "profile_file":
                if self.runner is not None and self.runner.state in (RUNNING, PAUSED):
                    return SetParametersResult(successful=False, reason="a profile is running: abort it first")
                if p.value:
                    try:
                        self._load(p.value)
                    except ProfileError as exc:
                        return SetParametersResult(successful=False, reason=f"profile rejected: {exc}")
            if p.name == "publish_rate_hz":
                self._timer.cancel()
                self.destroy_timer(self._timer)
                self._timer = self.create_timer(1.0 / float(p.value), self._tick)
            if p.name in ("abort_torque", "abort_rate") and self.runner is not None:
                setattr(self.runner, p.name, float(p.value))
        return SetParametersResult(successful=True)

    def _srv(self, action):
        def handler(request, response):
            if self.runner is None:
                response.success, response.message = False, "no profile loaded (parameter profile_file)"
                return response
            response.success, response.message = action(self._now())
            self.get_logger().info(f"{response.message}")
            self._report()
            return response

        return handler

    def _start(self, now):
        return self.runner.start(now)

    # ----------------------------------------------------------------- topics
    def _on_joints(self, msg) -> None:
        for name, i in zip(msg.name, range(len(msg.velocity)), strict=False):
            if name == contract.JOINT_ENGINE and math.isfinite(msg.velocity[i]):
                self._omega = (float(msg.velocity[i]), self._now())

    def _engine_speed(self) -> float | None:
        if self._omega is None:
            return None
        omega, t = self._omega
        return omega if self._now() - t <= float(self._p("speed_timeout")) else None

    def _tick(self) -> None:
        runner = self.runner
        if runner is None:
            return
        out = runner.step(self._now(), self._engine_speed())
        if out.torque is not None and math.isfinite(out.torque):
            self._pub_sp.publish(self._f64(data=float(out.torque)))
        if self._p("publish_speed_setpoint") and math.isfinite(out.speed):
            self._pub_speed.publish(self._f64(data=float(out.speed)))
        if out.state != self._last_state:
            self._last_state = out.state
            self._report()

    def _report(self) -> None:
        self._report_time()
        runner = self.runner
        if runner is None:
            return
        out = runner.step(self._now(), self._engine_speed())
        d = out.as_dict(runner.profile.name)
        msg = contract.msg_class(contract.WATERBRAKE_PROFILE_STATUS)()
        msg.data = json.dumps(d)
        self._pub_status.publish(msg)
        text = f"{out.state}: {d['phase']} ({d['progress_pct']:.1f} %)"
        if out.error:
            self.diagnostics.set("profile", ERROR, f"{text}; holding set-point: {out.error}", **d)
        elif out.state == FINISHED:
            self.diagnostics.set("profile", OK, f"profile {runner.profile.name} finished", **d)
        elif out.state == ABORTED:
            self.diagnostics.set("profile", WARN, text, **d)
        elif out.state == IDLE:
            self.diagnostics.set("profile", OK, f"{runner.profile.name} loaded, idle", **d)
        else:
            self.diagnostics.set("profile", OK, text, **d)

    def destroy_node(self):
        """Unregister the clock jump callback, then destroy the node."""
        if getattr(self, "_jump_handle", None) is not None:  # None: a half-built node
            self._jump_handle.unregister()
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run waterbrake_bridge waterbrake_bridge``."""
    return run_node(WaterbrakeBridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())
