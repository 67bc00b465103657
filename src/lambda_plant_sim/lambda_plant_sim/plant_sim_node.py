"""Plant simulator of the hybrid test bed (thesis Ch. 2-3) as a ROS 2 node.

The node integrates :class:`lambda_model.plant.HybridPlant` (the physics has no ROS in it) and
maps it onto the topic contract: it subscribes the EM command, the water-brake set-point and
the governor set speed, and publishes the test-bed topics (joint states, intake pressure and
temperature, exhaust lambda/O2/NOx/opacity, brake torque), the ``/sim/...`` truth and diagnostics.
The O2 reading is the wet O2 fraction of a lean C_aH_b exhaust at the probe's lambda.

Modes
-----
real time (default)
    A wall timer at ``publish_rate_hz``; every tick advances the plant by one period (late
    ticks catch up whole periods and are counted as missed).  Messages are stamped with the
    node clock.
accelerated (``accelerated:=true``)
    The wall timer runs ``rate_factor`` times faster and every tick publishes ``/clock`` with
    the simulated time; run the rest of the graph with ``use_sim_time:=true``.  Messages are
    stamped with the simulated time.
lock-step (``lockstep:=true``)
    No timer: the owner calls :meth:`PlantSimNode.advance` (e.g. from a test) to step the plant
    by whole periods without waiting for wall time; ``/clock`` and stamps as in accelerated mode.

Safety: non-finite commands are ignored, out-of-range ones clamped, both with a WARN
diagnostic; a stale EM command (``command_timeout_s``) falls back to 0 V with a WARN; a
non-finite plant state stops test-bed publication with an ERROR diagnostic -- the node never
publishes NaN.  A bad parameter file leaves the node up, publishing nothing but an ERROR
diagnostic, until a valid ``parameter_file`` is set.
"""

from __future__ import annotations

import math
import sys
import threading
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from lambda_common import contract
from lambda_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher
from lambda_common.runtime import run_node

RPM = 2.0 * math.pi / 60.0

_PARAM_DEFAULTS = {
    "parameter_file": "",
    "publish_rate_hz": 100.0,
    "accelerated": False,
    "rate_factor": 10.0,
    "lockstep": False,
    "seed": 0,
    "noise": True,
    "delta_ew": 0.0,
    "delta_pml": 0.0,
    "delta_eta_is_t": 0.0,
    "initial_speed_rpm": 1600.0,
    "initial_torque_nm": 300.0,
    "initial_cmd_v": 0.0,
    "load_law": "setpoint",
    "integration_step_s": 1e-3,
    "command_timeout_s": 0.0,
}

# parameters whose change rebuilds the plant (reset to the initial operating point)
_REBUILD = {
    "parameter_file",
    "seed",
    "noise",
    "delta_ew",
    "delta_pml",
    "delta_eta_is_t",
    "initial_speed_rpm",
    "initial_torque_nm",
    "initial_cmd_v",
    "load_law",
    "integration_step_s",
}
_RETIME = {"publish_rate_hz", "accelerated", "rate_factor", "lockstep"}


def _check_parameter(name: str, value) -> str | None:
    """Return a reason if ``value`` is not acceptable for parameter ``name``, else None."""

    def finite(v):
        return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)

    if name == "publish_rate_hz" and not (finite(value) and 1.0 <= value <= 1000.0):
        return f"publish_rate_hz: value {value!r} outside [1, 1000] Hz"
    if name == "rate_factor" and not (finite(value) and 0.01 <= value <= 1000.0):
        return f"rate_factor: value {value!r} outside [0.01, 1000]"
    if name == "seed" and not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        return f"seed: value {value!r} must be an integer >= 0"
    if name in ("delta_ew", "delta_pml", "delta_eta_is_t") and not (finite(value) and -0.9 <= value <= 0.9):
        return f"{name}: value {value!r} outside [-0.9, 0.9]"
    if name == "initial_speed_rpm" and not (finite(value) and 600.0 <= value <= 2300.0):
        return f"initial_speed_rpm: value {value!r} outside [600, 2300] rpm"
    if name == "initial_torque_nm" and not (finite(value) and 0.0 <= value <= 2500.0):
        return f"initial_torque_nm: value {value!r} outside [0, 2500] N*m"
    if name == "initial_cmd_v" and not (finite(value) and -1.0 <= value <= 1.0):
        return f"initial_cmd_v: value {value!r} outside [-1, 1] V"
    if name == "load_law" and value not in ("setpoint", "propeller"):
        return f"load_law: value {value!r} not in ('setpoint', 'propeller')"
    if name == "integration_step_s" and not (finite(value) and 1e-4 <= value <= 5e-3):
        return f"integration_step_s: value {value!r} outside [1e-4, 5e-3] s"
    if name == "command_timeout_s" and not (finite(value) and 0.0 <= value <= 60.0):
        return f"command_timeout_s: value {value!r} outside [0, 60] s (0: never stale)"
    if name in ("accelerated", "lockstep", "noise") and not isinstance(value, bool):
        return f"{name}: value {value!r} is not a boolean"
    if name == "parameter_file" and not isinstance(value, str):
        return f"parameter_file: value {value!r} is not a string"
    return None


class PlantSimNode(Node):
    """Plant simulator of the hybrid test bed (thesis Ch. 2-3).

    Parameters
    ----------
    **kwargs
        Passed to ``rclpy.node.Node`` (e.g. ``context=``, ``parameter_overrides=``).

    Notes
    -----
    ROS parameters: ``parameter_file`` (YAML of :mod:`lambda_model.parameters`, '' = default
    CAT 3176B file), ``publish_rate_hz``, ``accelerated``, ``rate_factor``, ``lockstep``,
    ``seed``, ``noise``, ``delta_ew``, ``delta_pml``, ``delta_eta_is_t`` (Table 5.1),
    ``initial_speed_rpm``, ``initial_torque_nm``, ``initial_cmd_v``, ``load_law``
    (``setpoint``/``propeller``), ``integration_step_s``, ``command_timeout_s``.
    In-process use: :meth:`advance` steps whole periods in lock-step; :attr:`plant` is the
    :class:`lambda_model.plant.HybridPlant`; :meth:`timing_stats` gives the real-time jitter.
    """

    def __init__(self, **kwargs):
        super().__init__("plant_sim", **kwargs)
        for name, default in _PARAM_DEFAULTS.items():
            self.declare_parameter(name, default)
        self._lock = threading.RLock()
        self.diagnostics = DiagnosticsPublisher(self)
        self.plant = None
        self._config_error: str | None = None
        self._period_count = 0
        self._timer = None
        self._last_tick: float | None = None
        self._periods: list[float] = []
        self._missed = 0
        self._last_cmd_wall: float | None = None
        self._stale = False
        self._halted = False
        self._out_of_map = False
        self._make_publishers()
        self._make_subscriptions()
        self._build_plant()
        self._make_timer()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.diagnostics.set("inputs", OK, "no command received yet")
        self.get_logger().info(
            f"plant_sim started ({self._mode()} mode, {self._p('publish_rate_hz'):.0f} Hz)"
            + (f"; configuration error: {self._config_error}" if self._config_error else "")
        )

    # ------------------------------------------------------------------ set-up
    def _p(self, name: str):
        return self.get_parameter(name).value

    def _mode(self) -> str:
        if self._p("lockstep"):
            return "lock-step"
        return "accelerated" if self._p("accelerated") else "real-time"

    def _make_publishers(self) -> None:
        def pub(topic):
            return self.create_publisher(contract.msg_class(topic), topic.name, contract.qos_profile(topic))

        c = contract
        self._pub = {
            "joint_states": pub(c.JOINT_STATES),
            "p_im": pub(c.INTAKE_PRESSURE),
            "T_im": pub(c.INTAKE_TEMPERATURE),
            "lambda": pub(c.EXHAUST_LAMBDA),
            "nox": pub(c.EXHAUST_NOX),
            "opacity": pub(c.EXHAUST_OPACITY),
            "o2": pub(c.EXHAUST_O2),
            "brake": pub(c.WATERBRAKE_TORQUE),
            "sim_lambda": pub(c.SIM_LAMBDA_CYLINDER),
            "sim_fuel": pub(c.SIM_FUEL_FLOW),
            "sim_air": pub(c.SIM_AIR_FLOW),
            "clock": pub(c.CLOCK),
        }

    def _make_subscriptions(self) -> None:
        c = contract
        f64 = contract.msg_class(c.EM_COMMAND)
        self.create_subscription(f64, c.EM_COMMAND.name, self._on_cmd, contract.qos_profile(c.EM_COMMAND))
        self.create_subscription(
            f64,
            c.WATERBRAKE_TORQUE_SETPOINT.name,
            self._on_brake,
            contract.qos_profile(c.WATERBRAKE_TORQUE_SETPOINT),
        )
        self.create_subscription(
            f64, c.ENGINE_SPEED_SETPOINT.name, self._on_speed, contract.qos_profile(c.ENGINE_SPEED_SETPOINT)
        )

    def _build_plant(self, overrides: dict | None = None) -> bool:
        """(Re)build the plant from the parameters; on failure keep the node up with an ERROR."""
        from lambda_model.parameters import ParameterError, load_parameters
        from lambda_model.plant import HybridPlant, SteadyStateError, Uncertainty

        v = {n: self._p(n) for n in _PARAM_DEFAULTS}
        if overrides:
            v.update(overrides)
        try:
            params = load_parameters(v["parameter_file"] or None)
            unc = Uncertainty(float(v["delta_ew"]), float(v["delta_pml"]), float(v["delta_eta_is_t"]))
            plant = HybridPlant(
                params,
                uncertainty=unc,
                noise=bool(v["noise"]),
                seed=int(v["seed"]),
                dt=float(v["integration_step_s"]),
                load_law=str(v["load_law"]),
            )
            plant.steady_state(float(v["initial_speed_rpm"]), float(v["initial_torque_nm"]), float(v["initial_cmd_v"]))
        except (ParameterError, SteadyStateError, FileNotFoundError, ValueError, OSError) as exc:
            with self._lock:
                self.plant = None
                self._config_error = str(exc)
            self.diagnostics.set("config", ERROR, f"plant not configured: {exc}")
            self.diagnostics.set("plant", ERROR, "no plant: nothing is published")
            return False
        with self._lock:
            self.plant = plant
            self._config_error = None
            self._halted = False
            self._period_count = 0
        self.diagnostics.set("config", OK, f"parameters from {params.source}", uncertainty=str(unc))
        self.diagnostics.set("plant", OK, "running", t_sim=0.0)
        return True

    def _timing(self, overrides: dict | None = None) -> dict:
        v = {n: self._p(n) for n in _RETIME}
        v.update({k: val for k, val in (overrides or {}).items() if k in _RETIME})
        return v

    def _make_timer(self, overrides: dict | None = None) -> None:
        """(Re)create the wall timer; ``overrides`` are parameter values not yet set."""
        v = self._timing(overrides)
        self._timing_now = v
        if self._timer is not None:
            # cancel, not destroy: this may run outside the executor's thread (parameter
            # callback) while the executor waits on the timer; the node destroys it at the end
            self._timer.cancel()
            self._timer = None
        self._last_tick = None
        self._periods = []
        self._missed = 0
        if v["lockstep"]:
            return
        period = 1.0 / float(v["publish_rate_hz"])
        if v["accelerated"]:
            period /= float(v["rate_factor"])
        # wall-clock timer in every mode: the simulator is the source of /clock
        from rclpy.clock import Clock, ClockType

        self._timer = self.create_timer(period, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_set_parameters(self, params) -> SetParametersResult:
        for prm in params:
            if prm.name not in _PARAM_DEFAULTS:
                continue
            reason = _check_parameter(prm.name, prm.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        names = {p.name for p in params}
        if names & _REBUILD:
            overrides = {p.name: p.value for p in params}
            if "parameter_file" in overrides:
                from lambda_model.parameters import ParameterError, load_parameters

                try:
                    load_parameters(overrides["parameter_file"] or None)
                except (ParameterError, FileNotFoundError, OSError) as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            if not self._build_plant(overrides):
                return SetParametersResult(successful=False, reason=self._config_error or "plant not built")
        if names & _RETIME:
            self._make_timer({p.name: p.value for p in params})
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _accept(self, name: str, value: float, lo: float, hi: float) -> float | None:
        if not math.isfinite(value):
            self.diagnostics.set("inputs", WARN, f"{name}: non-finite value {value!r} ignored")
            return None
        if value < lo or value > hi:
            clamped = min(max(value, lo), hi)
            self.diagnostics.set("inputs", WARN, f"{name}: value {value!r} clamped to {clamped!r} ([{lo}, {hi}])")
            return clamped
        if not self._stale:
            self.diagnostics.set("inputs", OK, "inputs in range")
        return value

    def _on_cmd(self, msg) -> None:
        with self._lock:
            if self.plant is None:
                return
            em = self.plant.params.em
            v = self._accept("EM command [V]", float(msg.data), em.cmd_min, em.cmd_max)
            self._last_cmd_wall = time.monotonic()
            if self._stale:
                self._stale = False
                self.diagnostics.set("inputs", OK, "EM command fresh again")
            if v is not None:
                self.plant.set_inputs(cmd_V=v)

    def _on_brake(self, msg) -> None:
        with self._lock:
            if self.plant is None:
                return
            v = self._accept("brake set-point [N*m]", float(msg.data), 0.0, self.plant.params.waterbrake.M_max)
            if v is not None:
                self.plant.set_inputs(M_brake_set=v)

    def _on_speed(self, msg) -> None:
        with self._lock:
            if self.plant is None:
                return
            v = self._accept("speed set-point [rad/s]", float(msg.data), 600.0 * RPM, 2300.0 * RPM)
            if v is not None:
                self.plant.set_inputs(N_e_set=v)

    def _check_stale(self) -> None:
        timeout = float(self._p("command_timeout_s"))
        if timeout <= 0.0 or self._last_cmd_wall is None or self._stale:
            return
        if time.monotonic() - self._last_cmd_wall > timeout:
            self._stale = True
            self.plant.set_inputs(cmd_V=0.0)
            self.diagnostics.set("inputs", WARN, f"EM command stale (> {timeout} s): 0 V applied")

    # ------------------------------------------------------------------ stepping
    def _on_timer(self) -> None:
        """Advance the plant on the wall-clock schedule ``t0 + k * period``.

        A late tick advances every period due since the last one (counted as missed), so the
        simulated time stays locked to the wall clock; the jitter is the deviation of the tick
        intervals from the nominal period.
        """
        now = time.monotonic()
        v = self._timing_now
        period = 1.0 / float(v["publish_rate_hz"])
        if v["accelerated"]:
            period /= float(v["rate_factor"])
        if self._last_tick is None:  # first tick defines the schedule
            self._t0 = now - period
            self._k_done = 0
        else:
            self._periods.append(now - self._last_tick)
            if len(self._periods) > 200000:
                del self._periods[:100000]
        self._last_tick = now
        k_now = int(math.floor((now - self._t0) / period + 0.5))
        n = max(k_now - self._k_done, 1)
        self._missed += n - 1
        self._k_done += n
        self._t0 = min(self._t0, now - self._k_done * period)  # follow the earliest ticks
        self.advance(n)

    def advance(self, n_periods: int = 1) -> bool:
        """Advance the plant by ``n_periods`` publication periods and publish once.

        Usable from a test in lock-step (``lockstep:=true``) without waiting for wall time.

        Parameters
        ----------
        n_periods : int
            Whole periods of ``1 / publish_rate_hz`` simulated time.

        Returns
        -------
        bool
            True if outputs were published (False: no plant, or a non-finite state).
        """
        with self._lock:
            plant = self.plant
            if plant is None or self._halted:
                return False
            self._check_stale()
            dt = float(n_periods) / float(self._timing_now["publish_rate_hz"])
            try:
                y = plant.step(dt)
            except FloatingPointError:
                y = None
            self._period_count += int(n_periods)
            if y is None or not plant.finite or not all(math.isfinite(v) for v in y.values()):
                self._halted = True
                self.diagnostics.set(
                    "plant",
                    ERROR,
                    "plant state became non-finite: test-bed publication stopped",
                    t_sim=f"{plant.time:.3f}",
                )
                self.get_logger().error("plant state became non-finite; publication stopped")
                return False
            self._publish(y)
            in_map = bool(y["compressor_in_map"])
            if not in_map and not self._out_of_map:
                self.diagnostics.set("plant", WARN, "compressor outside its map (flow clamped)", t_sim=plant.time)
            self._out_of_map = not in_map
            if in_map and self._period_count % max(int(self._timing_now["publish_rate_hz"]), 1) == 0:
                self.diagnostics.set(
                    "plant",
                    OK,
                    "running",
                    t_sim=f"{plant.time:.3f}",
                    N_e_rpm=f"{y['N_e'] / RPM:.1f}",
                    lambda_cyl=f"{y['lambda_cyl']:.3f}",
                    compressor_in_map=str(bool(y["compressor_in_map"])),
                    missed_periods=self._missed,
                )
            return True

    def _stamp(self, t_sim: float):
        if self._timing_now["accelerated"] or self._timing_now["lockstep"]:
            from builtin_interfaces.msg import Time

            sec = int(math.floor(t_sim))
            return Time(sec=sec, nanosec=int(round((t_sim - sec) * 1e9)) % 1000000000)
        return self.get_clock().now().to_msg()

    def _publish(self, y: dict) -> None:
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import FluidPressure, JointState, Temperature
        from std_msgs.msg import Float64

        stamp = self._stamp(y["t"])
        if self._timing_now["accelerated"] or self._timing_now["lockstep"]:
            self._pub["clock"].publish(Clock(clock=stamp))
        s = self.plant.params.sensors
        js = JointState()
        js.header.stamp = stamp
        js.name = list(contract.JOINT_NAMES)
        js.position = [0.0, 0.0, 0.0]
        js.velocity = [y["N_e_meas"], y["N_e_meas"], y["N_tc_meas"]]
        js.effort = [y["T_e_meas"], y["M_em_meas"], 0.0]
        self._pub["joint_states"].publish(js)
        fp = FluidPressure()
        fp.header.stamp = stamp
        fp.fluid_pressure = y["p_im_meas"]
        fp.variance = s.sigma_p_im**2
        self._pub["p_im"].publish(fp)
        tm = Temperature()
        tm.header.stamp = stamp
        tm.temperature = y["T_im_meas"] - 273.15
        tm.variance = s.sigma_T_im**2
        self._pub["T_im"].publish(tm)
        from lambda_model.fuel import o2_volume_fraction

        f = self.plant.params.fuel
        o2 = 100.0 * o2_volume_fraction(y["lambda_sensor_meas"], f.carbon_pct, f.hydrogen_pct, f.M_C, f.M_H)
        self._pub["o2"].publish(Float64(data=float(o2)))
        for key, name in (
            ("lambda", "lambda_sensor_meas"),
            ("nox", "NOx_meas"),
            ("opacity", "opacity_meas"),
            ("brake", "M_brake_meas"),
            ("sim_lambda", "lambda_cyl"),
            ("sim_fuel", "m_f"),
            ("sim_air", "m_air"),
        ):
            self._pub[key].publish(Float64(data=float(y[name])))

    # ------------------------------------------------------------------ statistics
    def timing_stats(self) -> dict:
        """Real-time statistics of the timer.

        Returns
        -------
        dict
            ``periods`` (ticks), ``nominal_s`` (period), ``jitter_p50_s``, ``jitter_p99_s``,
            ``jitter_max_s`` (absolute deviation of the tick intervals from the period) and
            ``missed_periods`` (periods advanced without a tick of their own).
        """
        import numpy as np

        per = np.asarray(self._periods, dtype=float)
        v = self._timing_now
        nominal = 1.0 / float(v["publish_rate_hz"])
        if v["accelerated"]:
            nominal /= float(v["rate_factor"])
        jit = np.abs(per - nominal) if per.size else np.zeros(1)
        return {
            "periods": int(per.size),
            "nominal_s": nominal,
            "jitter_p50_s": float(np.percentile(jit, 50)),
            "jitter_p99_s": float(np.percentile(jit, 99)),
            "jitter_max_s": float(jit.max()),
            "missed_periods": int(self._missed),
        }


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_plant_sim plant_sim``."""
    return run_node(PlantSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
