"""CAN gateway to the test bed: ROS node around :class:`can_gateway.gateway.GatewayCore`.

Decoded frames become contract topics (joint states, intake pressure and temperature, exhaust λ,
NOx, O2, opacity, water-brake torque); the EM command and the water-brake set-point topics become
periodic command frames.  Bus faults are handled in the core (reconnect with back-off); this
module maps parameters, topics and diagnostics only.

Joint states: the joint quantities come in three messages (EEC1: N_e, T_e; TC: N_tc; EM_FEEDBACK:
N_em, T_em).  Every decoded joint frame updates a cache; a frame of the ``joint_state_trigger``
message (default ``EEC1``, the engine's 20 ms cycle) publishes ONE JointState, stamped at its
reception (the frame's receive stamp), with the latest value of every joint that is not stale.
``any`` publishes on every joint frame (2-3 JointStates per cycle).  Without the trigger message
no JointState is published (its joint is stale then).

Clock: with ``use_sim_time`` (read at start only) the core's ages, stale timeouts, EM watchdog and
transmit schedule run on the node's ROS clock (:class:`can_gateway.sim_clock.MonotonicClock`:
never decreasing, backward jumps absorbed); the reconnect back-off stays on the wall clock, and
once simulated time has not moved for ``em_watchdog_wall_timeout`` wall seconds (stalled, or
before the first ``/clock``) the EM frames carry the zero command on the wall clock's 10 ms cycle
(the ``clock`` diagnostic says so).  Without ``use_sim_time`` everything runs on
``time.monotonic``.
"""

from __future__ import annotations

import math
import sys
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time

from can_gateway import dbc as _dbc
from can_gateway.gateway import GatewayConfig, GatewayCore, bus_config, parse_filters
from can_gateway.quantities import (
    DEFAULT_BAROMETRIC_PRESSURE,
    DEFAULT_REFERENCE_TORQUE,
    DEFAULT_SOURCE_ADDRESS,
    QUANTITIES,
)
from can_gateway.sim_clock import MonotonicClock
from lambda_common import contract, safety
from lambda_common.diagnostics import ERROR, OK, STALE, WARN, DiagnosticsPublisher
from lambda_common.latest import LatestInput
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.runtime import run_node

PARAMETERS = {
    "interface": "virtual",  # python-can interface: virtual (tests, SIL) or socketcan (bench)
    "channel": "lambda_testbed",
    "bitrate": 250000,  # [bit/s] J1939
    "receive_filters": "dbc",  # "dbc", "" (none) or "ID:MASK[:ext],..."
    "dbc_file": "",  # "" = the package's config/testbed.dbc (read at start only)
    "reference_torque": DEFAULT_REFERENCE_TORQUE,  # [N*m] J1939 SPN 544 of the ECU
    "barometric_pressure": DEFAULT_BAROMETRIC_PRESSURE,  # [Pa] until an AMB frame arrives
    "stale_factor": 5.0,  # stale after this many cycle times without a valid value
    "stale_timeout_min": 0.1,  # [s] floor of every stale timeout
    "em_watchdog_timeout": safety.EM_WATCHDOG_TIMEOUT_S.default,  # [s] command age (from publication) -> zero
    "em_watchdog_wall_timeout": safety.EM_WATCHDOG_WALL_TIMEOUT_S.default,  # [s] wall, sim time stalled -> zero
    "rx_max_age": safety.RX_MAX_AGE_S.default,  # [s] received frames older than this are dropped (rx_aged)
    "joint_state_trigger": "EEC1",  # DBC message whose frames publish the JointState; "any": every joint frame
    "source_address": DEFAULT_SOURCE_ADDRESS,  # J1939 source address of the gateway's frames
    "reconnect_backoff_initial": 0.1,  # [s]
    "reconnect_backoff_max": 5.0,  # [s]
    "max_send_failures": 3,  # consecutive send failures that trigger a reconnect
    "diagnostics_period": 1.0,  # [s]
}
_BUS_PARAMS = ("interface", "channel", "bitrate", "receive_filters")

# quantity -> (contract topic); joint quantities are gathered into JOINT_STATES
_FLOAT_TOPICS = {
    "lambda": contract.EXHAUST_LAMBDA,
    "NOx": contract.EXHAUST_NOX,
    "O2": contract.EXHAUST_O2,
    "opacity": contract.EXHAUST_OPACITY,
    "M_wb": contract.WATERBRAKE_TORQUE,
}
_JOINTS = (
    (contract.JOINT_ENGINE, "N_e", "T_e"),
    (contract.JOINT_ELECTRIC_MOTOR, "N_em", "T_em"),
    (contract.JOINT_TURBOCHARGER, "N_tc", None),  # no torque measurement: effort 0
)
_JOINT_KEYS = {"N_e", "T_e", "N_em", "T_em", "N_tc"}
JOINT_STATE_ANY = "any"
#: Safety ranges (lambda_common.safety), enforced in the parameter callback.
_RANGES = {
    "em_watchdog_timeout": safety.EM_WATCHDOG_TIMEOUT_S,
    "em_watchdog_wall_timeout": safety.EM_WATCHDOG_WALL_TIMEOUT_S,
    "rx_max_age": safety.RX_MAX_AGE_S,
}
_POSITIVE = (
    "reference_torque",
    "barometric_pressure",
    "diagnostics_period",
    "reconnect_backoff_initial",
    "reconnect_backoff_max",
)


def joint_messages(db=None) -> dict[str, tuple[str, ...]]:
    """Return the DBC messages that carry a joint quantity, with those quantities.

    Parameters
    ----------
    db : cantools Database, optional
        The loaded DBC (the package's by default); messages missing from it are left out.

    Returns
    -------
    dict of str to tuple of str
        ``{message name: (quantity keys)}``, e.g. ``{"EEC1": ("N_e", "T_e"), ...}``.
    """
    db = db if db is not None else _dbc.load_database()
    names = {m.name for m in db.messages}
    out: dict[str, tuple[str, ...]] = {}
    for q in QUANTITIES:
        if q.key in _JOINT_KEYS and q.message in names:
            out[q.message] = (*out.get(q.message, ()), q.key)
    return out


def validate(name: str, value, known_interfaces=None, db=None) -> str | None:
    """Return why a parameter value is invalid, or None.

    Parameters
    ----------
    name : str
        Parameter name (a key of :data:`PARAMETERS`).
    value
        Proposed value.
    known_interfaces : iterable of str, optional
        Accepted python-can interfaces (``can.VALID_INTERFACES`` by default).
    db : cantools Database, optional
        The loaded DBC, against which ``joint_state_trigger`` is checked (the package's by default).

    Returns
    -------
    str or None
    """
    default = PARAMETERS.get(name)
    if default is None:
        return None
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"{name} must be a finite number"
    elif isinstance(default, int) and (isinstance(value, bool) or not isinstance(value, int)):
        return f"{name} must be an integer"
    elif isinstance(default, str) and not isinstance(value, str):
        return f"{name} must be a string"
    if name == "interface":
        import can

        known = set(known_interfaces or can.VALID_INTERFACES)
        if value not in known:
            return f"interface {value!r} unknown; python-can knows {sorted(known)}"
    if name == "channel" and not value.strip():
        return "channel must not be empty"
    if name == "bitrate" and not 10000 <= value <= 1000000:
        return "bitrate must be 10 kbit/s .. 1 Mbit/s"
    if name == "receive_filters":
        try:
            parse_filters(value, index=_dbc.MessageIndex(_dbc.load_database()) if value.strip() == "dbc" else None)
        except ValueError as exc:
            return str(exc)
    if name == "joint_state_trigger" and value != JOINT_STATE_ANY:
        carriers = joint_messages(db)
        known = db if db is not None else _dbc.load_database()
        if value not in {m.name for m in known.messages}:
            return (
                f"joint_state_trigger: no message {value!r} in the DBC; use one of {sorted(carriers)}"
                f" or {JOINT_STATE_ANY!r}"
            )
        if value not in carriers:
            return (
                f"joint_state_trigger: message {value!r} carries no joint quantity ({sorted(_JOINT_KEYS)});"
                f" use one of {sorted(carriers)} or {JOINT_STATE_ANY!r}"
            )
    if name in _RANGES:
        return _RANGES[name].check(name, value)
    if name in _POSITIVE and value <= 0:
        return f"{name} must be > 0"
    if name == "stale_factor" and value < 1.0:
        return "stale_factor must be >= 1 (cycle times)"
    if name == "stale_timeout_min" and value < 0:
        return "stale_timeout_min must be >= 0"
    if name == "source_address" and not 0 <= value <= 253:
        return "source_address must be a J1939 address 0..253"
    if name == "max_send_failures" and value < 1:
        return "max_send_failures must be >= 1"
    return None


@explicit_lifetime
class CanGatewayNode(Node):
    """CAN gateway between the test bed's bus and the topic contract.

    Parameters
    ----------
    bus_factory : callable, optional
        ``bus_factory(config) -> can.BusABC`` (tests inject fault-injecting buses).
    **kwargs
        Passed to ``rclpy.node.Node`` (``context=...``, ``parameter_overrides=...``).
    """

    def __init__(self, bus_factory=None, **kwargs):
        super().__init__("can_gateway", **kwargs)
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.diagnostics = DiagnosticsPublisher(self, period_s=float(self._p("diagnostics_period")))
        self.core: GatewayCore | None = None
        self._closing = False
        self._joint_cache: dict[str, float] = {}
        self._js_trigger = str(self._p("joint_state_trigger"))
        self.joint_states_published = 0
        self._sim_time = bool(self._p("use_sim_time"))
        self._pubs = {}
        self._last_levels: dict[str, int] = {}
        try:
            db, db_problem = _dbc.load_database(self._p("dbc_file") or None), None
        except Exception as exc:
            db, db_problem = None, f"cannot load DBC {self._p('dbc_file')!r}: {exc}"
        self._db = db
        checked = [n for n in PARAMETERS if db is not None or n != "joint_state_trigger"]  # that one needs the DBC
        problems = [r for n in checked if (r := validate(n, self._p(n), db=db)) is not None]
        if db_problem:
            problems.append(db_problem)
        if problems:
            self.diagnostics.set("configuration", ERROR, "; ".join(problems))
            self.get_logger().error(f"can_gateway not started: {'; '.join(problems)}")
        else:
            self.diagnostics.set("configuration", OK, "parameters valid")
            self._make_core(db, bus_factory)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # checked on the wall clock: a stalled simulated time must still be reported
        self._check_timer = self.create_timer(0.1, self._check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        where = f"{self._p('interface')} {self._p('channel')}"
        if self.core is None:
            self.get_logger().info(f"can_gateway started: {where} (waiting for a valid configuration)")
        elif self.core.supervisor.state == "connected":
            self.get_logger().info(f"can_gateway started: {where} (bus open)")
        else:
            self.get_logger().warning(
                f"can_gateway started: {where} (bus not open: {self.core.supervisor.last_error}; retrying,"
                " zero EM command until then)"
            )

    # ----------------------------------------------------------------- set-up
    def _p(self, name):
        return self.get_parameter(name).value

    def _bus_config(self, db, overrides=None) -> dict:
        p = dict((n, self._p(n)) for n in _BUS_PARAMS)
        p.update(overrides or {})
        filters = parse_filters(p["receive_filters"], _dbc.MessageIndex(db))
        return bus_config(p["interface"], p["channel"], p["bitrate"], filters)

    def _make_core(self, db, bus_factory):
        cfg = GatewayConfig(
            bus=self._bus_config(db),
            reference_torque=float(self._p("reference_torque")),
            barometric_pressure=float(self._p("barometric_pressure")),
            stale_factor=float(self._p("stale_factor")),
            stale_min_s=float(self._p("stale_timeout_min")),
            em_watchdog_timeout=float(self._p("em_watchdog_timeout")),
            em_watchdog_wall_timeout=float(self._p("em_watchdog_wall_timeout")),
            source_address=int(self._p("source_address")),
            backoff_initial=float(self._p("reconnect_backoff_initial")),
            backoff_max=float(self._p("reconnect_backoff_max")),
            max_send_failures=int(self._p("max_send_failures")),
            rx_max_age=float(self._p("rx_max_age")),
        )
        for topic in (
            contract.JOINT_STATES,
            contract.INTAKE_PRESSURE,
            contract.INTAKE_TEMPERATURE,
            *_FLOAT_TOPICS.values(),
        ):
            self._pubs[topic.name] = self.create_publisher(
                contract.msg_class(topic), topic.name, contract.qos_profile(topic)
            )
        # newest wins, taken by the core's thread before each cycle's frames (never by the executor)
        self._commands = {
            "cmd": LatestInput(self, contract.EM_COMMAND),
            "M_req": LatestInput(self, contract.WATERBRAKE_TORQUE_SETPOINT),
        }
        if self._sim_time:  # simulated time for ages, watchdog, schedule; wall clock for the bus and backstop
            ros_clock = self.get_clock()
            clock, wall = MonotonicClock(lambda: ros_clock.now().nanoseconds * 1e-9), time.monotonic
        else:
            clock, wall = time.monotonic, None
        self.core = GatewayCore(
            cfg,
            on_values=self._on_values,
            bus_factory=bus_factory,
            db=db,
            clock=clock,
            log=self._log,
            wall_clock=wall,
            poll=self._take_commands,
        )
        self.core.start()

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy refuses to change the severity of a call site
        logger = self.get_logger()
        if level == "error":
            logger.error(text)
        elif level == "warn":
            logger.warning(text)
        else:
            logger.info(text)

    # ----------------------------------------------------------------- parameters
    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "dbc_file" and p.value != self._p("dbc_file"):
                return SetParametersResult(successful=False, reason="dbc_file is read at start only")
            if p.name == "use_sim_time" and p.value != self._sim_time:
                return SetParametersResult(
                    successful=False, reason="use_sim_time is read at start only (it selects the gateway's clock)"
                )
            if p.name == "joint_state_trigger" and self._db is None:
                return SetParametersResult(successful=False, reason="joint_state_trigger: no DBC loaded")
            reason = validate(p.name, p.value, db=self._db)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        new = {p.name: p.value for p in params}
        if "joint_state_trigger" in new:
            self._js_trigger = str(new["joint_state_trigger"])
        core = self.core
        if core is None:
            return SetParametersResult(successful=True)
        if any(n in new for n in _BUS_PARAMS):
            core.supervisor.reconfigure(self._bus_config(core.db, new))
        if "reference_torque" in new:
            core.set_reference_torque(new["reference_torque"])
        if "barometric_pressure" in new:
            core.set_barometric_pressure(new["barometric_pressure"])
        if "stale_factor" in new or "stale_timeout_min" in new:
            core.set_stale(
                new.get("stale_factor", self._p("stale_factor")),
                new.get("stale_timeout_min", self._p("stale_timeout_min")),
            )
        if "em_watchdog_timeout" in new:
            core.config.em_watchdog_timeout = float(new["em_watchdog_timeout"])
        if "em_watchdog_wall_timeout" in new:
            core.config.em_watchdog_wall_timeout = float(new["em_watchdog_wall_timeout"])
        if "rx_max_age" in new:
            core.config.rx_max_age = float(new["rx_max_age"])
        if "source_address" in new:
            core.config.source_address = int(new["source_address"])
        if "max_send_failures" in new:
            core.supervisor.max_send_failures = int(new["max_send_failures"])
        if "reconnect_backoff_initial" in new:
            core.supervisor.backoff_initial = float(new["reconnect_backoff_initial"])
        if "reconnect_backoff_max" in new:
            core.supervisor.backoff_max = float(new["reconnect_backoff_max"])
        return SetParametersResult(successful=True)

    # ----------------------------------------------------------------- topics
    def _take_commands(self) -> None:
        """Take the newest EM command and brake set-point (core thread, each cycle); age from publication."""
        core = self.core
        if core is None:
            return
        for key, inp in self._commands.items():
            sample = inp.take()
            if sample is not None:
                # simulated time: wall seconds since publication are no simulated seconds
                reason = core.set_command(key, sample.msg.data, age_s=0.0 if self._sim_time else sample.age_s())
                if reason:
                    self.get_logger().warning(reason, throttle_duration_sec=1.0)

    def _on_values(self, values: dict, name: str, age_s: float = 0.0) -> None:
        """Publish the quantities of one decoded frame (core thread), stamped at its reception."""
        core = self.core
        if core is None:
            return
        now = self.get_clock().now()
        stamp = Time(nanoseconds=max(now.nanoseconds - int(age_s * 1e9), 0), clock_type=now.clock_type).to_msg()
        for key, topic in _FLOAT_TOPICS.items():
            if key in values:
                msg = self._pubs[topic.name].msg_type()
                msg.data = float(values[key])
                self._pubs[topic.name].publish(msg)
        if "p_im" in values:
            pub = self._pubs[contract.INTAKE_PRESSURE.name]
            msg = pub.msg_type()
            msg.header.stamp = stamp
            msg.fluid_pressure = float(values["p_im"])
            pub.publish(msg)
        if "T_im" in values:
            pub = self._pubs[contract.INTAKE_TEMPERATURE.name]
            msg = pub.msg_type()
            msg.header.stamp = stamp
            msg.temperature = float(values["T_im"]) - 273.15  # sensor_msgs/Temperature is in degC
            pub.publish(msg)
        if _JOINT_KEYS.intersection(values):
            # one JointState per trigger frame with the latest fresh value of every joint ("any": per frame)
            self._joint_cache.update({k: v for k, v in values.items() if k in _JOINT_KEYS})
            trigger = self._js_trigger
            if trigger != JOINT_STATE_ANY and name != trigger:
                return
            stale = core.stale()
            pub = self._pubs[contract.JOINT_STATES.name]
            msg = pub.msg_type()
            msg.header.stamp = stamp
            for joint, vel, eff in _JOINTS:
                if (
                    vel in self._joint_cache
                    and vel not in stale
                    and (eff is None or (eff in self._joint_cache and eff not in stale))
                ):
                    msg.name.append(joint)
                    msg.velocity.append(float(self._joint_cache[vel]))
                    msg.effort.append(float(self._joint_cache[eff]) if eff else 0.0)
            if msg.name:
                pub.publish(msg)
                self.joint_states_published += 1

    # ----------------------------------------------------------------- diagnostics
    def _set(self, component, level, message, **values):
        self.diagnostics.set(component, level, message, **values)
        if self._last_levels.get(component) != level:
            if self._last_levels.get(component) is not None:
                if level == OK:
                    self.get_logger().info(f"{component}: {message}")
                else:
                    self.get_logger().warning(f"{component}: {message}")
            self._last_levels[component] = level

    def _check(self) -> None:
        try:
            self._check_once()
        except Exception as exc:  # a timer callback racing destroy_node must not raise into the executor
            if not self._closing:
                self.get_logger().error(f"diagnostics check failed: {exc}")

    def _check_once(self) -> None:
        core = self.core
        if core is None:
            return
        counters = core.counters()
        status = core.status()
        if status["state"] == "connected":
            level, text = (
                OK,
                f"connected ({status['config'].get('interface')} {status['config'].get('channel')})",
            )
        else:
            level, text = ERROR, f"{status['state']}: {status['last_error'] or 'not connected'}"
        self._set("bus", level, text, last_error=status["last_error"], **counters)
        timeouts = core.stale_timeouts()
        for key, age in core.ages().items():
            if math.isinf(age):
                self._set(f"signal {key}", STALE, f"{key}: never received", timeout_s=timeouts[key])
            elif age > timeouts[key]:
                self._set(f"signal {key}", STALE, f"{key}: no valid value for {age:.2f} s", timeout_s=timeouts[key])
            else:
                self._set(f"signal {key}", OK, f"{key}: fresh", age_s=f"{age:.3f}", timeout_s=timeouts[key])
        stall = core.clock_stall()
        stalled = self._sim_time and stall > core.config.em_watchdog_wall_timeout
        if self._sim_time:
            if stalled:
                self._set(
                    "clock",
                    WARN,
                    f"simulated time has not moved for {stall:.1f} s (wall)"
                    + ("" if self.get_clock().now().nanoseconds else ", no /clock yet")
                    + ": zero EM command on the wall clock",
                    stall_s=f"{stall:.3f}",
                )
            else:
                self._set("clock", OK, "simulated time (use_sim_time)", stall_s=f"{stall:.3f}")
        self._set(
            "joint_states",
            OK,
            f"one JointState per {self._js_trigger} frame"
            if self._js_trigger != JOINT_STATE_ANY
            else "one JointState per joint frame",
            published=self.joint_states_published,
        )
        age = core.command_age("cmd")
        if core.em_watchdog_active():
            self._set(
                "em_command",
                WARN,
                (
                    "watchdog: zero command sent (simulated time stalled)"
                    if stalled
                    else "watchdog: zero command sent (no fresh EM command)"
                    + ("" if math.isinf(age) else f" for {age:.2f} s")
                ),
                tx_zero=core.tx_zero,
            )
        else:
            self._set("em_command", OK, "forwarding EM command", age_s=f"{age:.3f}")
        if math.isinf(core.command_age("M_req")):
            self._set("waterbrake_setpoint", WARN, "no set-point received: none sent")
        else:
            self._set(
                "waterbrake_setpoint",
                OK,
                "sending the last set-point",
                age_s=f"{core.command_age('M_req'):.2f}",
            )

    def destroy_node(self):
        """Send a last zero EM command, close the bus, then destroy the node."""
        self._closing = True
        if getattr(self, "core", None) is not None:  # None: also a half-built node
            self.core.stop(send_zero=True)
            self.core = None
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run can_gateway can_gateway``."""
    return run_node(CanGatewayNode, args)


if __name__ == "__main__":
    sys.exit(main())
