"""The plant simulator's publications of one period, with reused messages (node-side helper).

:class:`OutputPublisher` maps a :meth:`lambda_model.plant.HybridPlant.step_row` result onto the
contract topics: the test-bed sensors, the ``/sim/...`` truth, the applied EM command and
``/clock``.  It builds every message once and only refills it each period (no dict of 45 outputs,
no new message objects), and can thin out the slow signals by parameter:

``truth_rate_hz``
    Rate of ``/sim/lambda_cylinder``, ``/sim/fuel_flow`` and ``/sim/air_flow`` (0: every period).
``analyser_rate_hz``
    Rate of the exhaust analysers, ``/testbed/exhaust/nox``, ``/testbed/exhaust/opacity`` and
    ``/testbed/exhaust/o2`` (0: every period).  The lab's analysers settle in about a second
    (their first-order lags in the parameter file are 0.3-1 s), so 20 Hz loses nothing of them.

Without an in-process bus (separate processes) every message goes out as CDR packed in one call
(:mod:`lambda_common.cdr`): rclpy's field-by-field conversion of a typed message was a third of
the node's time.

A thinned topic is published on the periods whose simulated time is a multiple of its period, so
the samples are the same whatever the machine (they are counted in simulated time).
"""

from __future__ import annotations

import numpy as np

from lambda_common import contract, intra
from lambda_common.cdr import FixedEncoder
from lambda_model import kernel as K  # noqa: N812
from lambda_model.fuel import o2_volume_fraction
from lambda_model.plant import MEASURED_KEYS

__all__ = ["OutputPublisher", "decimation"]

_M = {name: i for i, name in enumerate(MEASURED_KEYS)}


def decimation(rate_hz: float, publish_rate_hz: float) -> int:
    """Periods between two samples of a topic thinned to ``rate_hz`` (1: every period).

    Examples
    --------
    >>> decimation(20.0, 100.0), decimation(0.0, 100.0), decimation(300.0, 100.0)
    (5, 1, 1)
    """
    if rate_hz <= 0.0 or rate_hz >= publish_rate_hz:
        return 1
    return max(int(round(publish_rate_hz / rate_hz)), 1)


class _Channel:
    """One topic: its publisher and reused message, sent typed or as packed CDR.

    ``raw``: :meth:`send` packs the values with a :class:`lambda_common.cdr.FixedEncoder` and
    publishes the bytes (rclpy skips its field-by-field conversion); otherwise, or if the encoder
    cannot reproduce the template's bytes, it sets the fields on the reused message and publishes
    that (what the in-process bus of a composed graph copies).
    """

    __slots__ = ("pub", "msg", "_set", "_pack")

    def __init__(self, pub, template, variable: tuple[str, ...], raw: bool):
        self.pub, self.msg = pub, template
        self._pack = None
        if raw:
            try:
                self._pack = FixedEncoder(template, variable).pack
            except ValueError:
                pass  # typed, below
        self._set = []  # (object, attribute) per variable field, for typed sending
        if self._pack is None:
            for path in variable:
                *parents, attr = path.split(".")
                obj = template
                for name in parents:
                    obj = getattr(obj, name)
                self._set.append((obj, attr))

    @property
    def raw(self) -> bool:
        """True if :meth:`send` publishes packed CDR."""
        return self._pack is not None

    def send(self, *values) -> None:
        """Publish the message with ``values`` in the channel's variable fields (in their order)."""
        if self._pack is not None:
            self.pub.publish(self._pack(*values))
            return
        for (obj, attr), v in zip(self._set, values, strict=True):
            setattr(obj, attr, v)
        self.pub.publish(self.msg)


_STAMP = ("header.stamp.sec", "header.stamp.nanosec")


class OutputPublisher:
    """Publishers and reusable messages of the plant simulator's outputs.

    Parameters
    ----------
    node : rclpy.node.Node
        The simulator node (publishers are created on it).  Without an in-process bus on its
        context (:mod:`lambda_common.intra`: the separate-process graph, the bench) every topic
        goes out as packed CDR; on a bus the typed messages go in-process (``/clock``, which always
        takes DDS, packed).
    """

    def __init__(self, node):
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import FluidPressure, JointState, Temperature
        from std_msgs.msg import Float64

        c = contract
        on_bus = intra.bus_for(node.context) is not None

        def channel(topic, template, variable):
            pub = node.create_publisher(contract.msg_class(topic), topic.name, contract.qos_profile(topic))
            return _Channel(pub, template, variable, raw=not on_bus or topic.name in intra.DDS_ONLY)

        js = JointState(name=list(contract.JOINT_NAMES), position=[0.0, 0.0, 0.0], velocity=[0.0] * 3, effort=[0.0] * 3)
        applied = JointState(name=[contract.JOINT_ELECTRIC_MOTOR], effort=[0.0])
        self.ch = {
            "joint_states": channel(c.JOINT_STATES, js, (*_STAMP, "velocity", "effort")),
            "p_im": channel(c.INTAKE_PRESSURE, FluidPressure(), (*_STAMP, "fluid_pressure", "variance")),
            "T_im": channel(c.INTAKE_TEMPERATURE, Temperature(), (*_STAMP, "temperature", "variance")),
            "em_applied": channel(c.SIM_EM_COMMAND_APPLIED, applied, (*_STAMP, "effort")),
            "clock": channel(c.CLOCK, Clock(), ("clock.sec", "clock.nanosec")),
        }
        for key, topic in (
            ("lambda", c.EXHAUST_LAMBDA),
            ("nox", c.EXHAUST_NOX),
            ("opacity", c.EXHAUST_OPACITY),
            ("o2", c.EXHAUST_O2),
            ("brake", c.WATERBRAKE_TORQUE),
            ("sim_lambda", c.SIM_LAMBDA_CYLINDER),
            ("sim_fuel", c.SIM_FUEL_FLOW),
            ("sim_air", c.SIM_AIR_FLOW),
        ):
            self.ch[key] = channel(topic, Float64(), ("data",))
        self.pub = {key: ch.pub for key, ch in self.ch.items()}
        self.truth_every = 1
        self.analyser_every = 1

    def set_rates(self, truth_rate_hz: float, analyser_rate_hz: float, publish_rate_hz: float) -> None:
        """Thin the truth and analyser topics (see the module docstring)."""
        self.truth_every = decimation(truth_rate_hz, publish_rate_hz)
        self.analyser_every = decimation(analyser_rate_hz, publish_rate_hz)

    def publish_clock(self, t_ns: int) -> None:
        """Publish ``/clock`` = ``t_ns``."""
        self.ch["clock"].send(*divmod(int(t_ns), 1_000_000_000))

    def publish_applied(self, stamp_ns: int, cmd_V: float) -> None:
        """Publish the EM command held over the step that began at ``stamp_ns``."""
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        self.ch["em_applied"].send(sec, nsec, (float(cmd_V),))

    def publish(self, row, meas, stamp_ns: int, period_index: int, params, testbed_topics: bool = True) -> None:
        """Publish the truth and (``testbed_topics``) the sensors of one period.

        Parameters
        ----------
        row, meas : ndarray
            :meth:`~lambda_model.plant.HybridPlant.step_row` output (truth row, measured values).
        stamp_ns : int
            Header stamp [ns].
        period_index : int
            Number of the period (simulated time / period): thinned topics go out when it is a
            multiple of their decimation.
        params : lambda_model.parameters.Parameters
            The plant's parameter set (sensor variances, fuel composition).
        testbed_topics : bool
            False in the CAN-only interface (the test-bed signals went out as frames).
        """
        ch = self.ch
        if period_index % self.truth_every == 0:
            for key, col in (("sim_lambda", K.Y_LAM_CYL), ("sim_fuel", K.Y_M_F), ("sim_air", K.Y_M_AIR)):
                ch[key].send(float(row[col]))
        if not testbed_topics:
            return
        s = params.sensors
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        n_e = float(meas[_M["N_e"]])
        velocity = (n_e, n_e, float(meas[_M["N_tc"]]))
        ch["joint_states"].send(sec, nsec, velocity, (float(meas[_M["T_e"]]), float(meas[_M["M_em"]]), 0.0))
        ch["p_im"].send(sec, nsec, float(meas[_M["p_im"]]), s.sigma_p_im**2)
        ch["T_im"].send(sec, nsec, float(meas[_M["T_im"]]) - 273.15, s.sigma_T_im**2)
        lam = float(meas[_M["lambda_sensor"]])
        ch["lambda"].send(lam)
        ch["brake"].send(float(meas[_M["M_brake"]]))
        if period_index % self.analyser_every == 0:
            fuel = params.fuel
            o2 = 100.0 * o2_volume_fraction(lam, fuel.carbon_pct, fuel.hydrogen_pct, fuel.M_C, fuel.M_H)
            ch["o2"].send(float(o2))
            ch["nox"].send(float(meas[_M["NOx"]]))
            ch["opacity"].send(float(meas[_M["opacity"]]))

    @staticmethod
    def finite(row, meas) -> bool:
        """Return True if every published value is finite (the node never publishes NaN)."""
        return bool(np.isfinite(row).all() and np.isfinite(meas).all())
