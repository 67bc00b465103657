"""The topic contract of the lambda-testbed node graph.

This module is the single owner of topic names, message types, units and QoS.
Every node, test and tool imports its topics from here; none spells a topic
name itself.  It imports no ROS module at import time, so pure cores and
offline tools (bag readers, reports) can use it without a ROS installation;
:func:`msg_class` and :func:`qos_profile` import rclpy and the message
packages lazily.

Units are SI (REP-103) except where the message type fixes another unit
(``sensor_msgs/Temperature`` is in degrees Celsius).

Examples
--------
>>> from lambda_common import contract as c
>>> c.EM_COMMAND.name
'/testbed/em/command'
>>> c.EM_COMMAND.unit
'V'
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import MappingProxyType

__all__ = [
    "Topic",
    "TOPICS",
    "JOINT_ENGINE",
    "JOINT_ELECTRIC_MOTOR",
    "JOINT_TURBOCHARGER",
    "JOINT_NAMES",
    "by_name",
    "msg_class",
    "qos_profile",
]

#: QoS classes used by the contract (see :func:`qos_profile`).
QOS_SENSOR = "sensor"  # reliable, keep last 50, volatile: nothing lost for the recorder
QOS_COMMAND = "command"  # reliable, keep last 10, volatile
QOS_LATCHED = "latched"  # reliable, keep last 1, transient local (status, profiles)
QOS_CLOCK = "clock"  # best effort, keep last 1 (what rclpy's TimeSource subscribes with)
QOS_DIAGNOSTICS = "diagnostics"  # reliable, keep last 50
# subscriber side only: newest wins (an input whose latest value is all that matters, taken by its
# owner at its own pace, lambda_common.latest); compatible with QOS_SENSOR and QOS_COMMAND writers
QOS_NEWEST = "newest"  # reliable, keep last 1, volatile


@dataclass(frozen=True)
class Topic:
    """One entry of the topic contract.

    Parameters
    ----------
    name : str
        Fully qualified topic name.
    msg_type : str
        ROS 2 interface name, ``package/msg/Type``.
    unit : str
        Physical unit of the payload (SI unless the message type fixes it).
    qos : str
        QoS class, one of the ``QOS_*`` constants of this module.
    description : str
        What the topic carries, in the thesis' terms.
    """

    name: str
    msg_type: str
    unit: str
    qos: str
    description: str


# Joint names in /testbed/joint_states (velocity rad/s, effort N*m).
JOINT_ENGINE = "engine"
JOINT_ELECTRIC_MOTOR = "electric_motor"
JOINT_TURBOCHARGER = "turbocharger"
JOINT_NAMES = (JOINT_ENGINE, JOINT_ELECTRIC_MOTOR, JOINT_TURBOCHARGER)

_F64 = "std_msgs/msg/Float64"

# --- test bed (measured, or emulated by lambda_plant_sim / bridged by can_gateway)
JOINT_STATES = Topic(
    "/testbed/joint_states",
    "sensor_msgs/msg/JointState",
    "rad/s, N*m",
    QOS_SENSOR,
    "joints engine (N_e, engine torque T_e), electric_motor (EM torque), turbocharger (N_tc)",
)
INTAKE_PRESSURE = Topic(
    "/testbed/intake/pressure",
    "sensor_msgs/msg/FluidPressure",
    "Pa",
    QOS_SENSOR,
    "intake-manifold pressure p_im, absolute",
)
INTAKE_TEMPERATURE = Topic(
    "/testbed/intake/temperature",
    "sensor_msgs/msg/Temperature",
    "degC",
    QOS_SENSOR,
    "intake-manifold temperature T_im (the message's own unit)",
)
EXHAUST_LAMBDA = Topic(
    "/testbed/exhaust/lambda", _F64, "1", QOS_SENSOR, "physical lambda sensor in the exhaust duct"
)
EXHAUST_NOX = Topic("/testbed/exhaust/nox", _F64, "ppm", QOS_SENSOR, "NOx analyser")
EXHAUST_OPACITY = Topic("/testbed/exhaust/opacity", _F64, "%", QOS_SENSOR, "opacity meter")
EXHAUST_O2 = Topic("/testbed/exhaust/o2", _F64, "%", QOS_SENSOR, "exhaust oxygen, vol-% (J1939 SPN 3217)")
WATERBRAKE_TORQUE = Topic("/testbed/waterbrake/torque", _F64, "N*m", QOS_SENSOR, "water-brake actual torque")
WATERBRAKE_TORQUE_SETPOINT = Topic(
    "/testbed/waterbrake/torque_setpoint",
    _F64,
    "N*m",
    QOS_COMMAND,
    "water-brake torque set-point (load profile)",
)
EM_COMMAND = Topic("/testbed/em/command", _F64, "V", QOS_COMMAND, "frequency-inverter command cmd of the EM")
ENGINE_SPEED_SETPOINT = Topic(
    "/testbed/engine/speed_setpoint",
    _F64,
    "rad/s",
    QOS_COMMAND,
    "speed-governor set speed of the engine control unit",
)

WATERBRAKE_PROFILE_STATUS = Topic(
    "/testbed/waterbrake/profile_status",
    "std_msgs/msg/String",
    "",
    QOS_LATCHED,
    "load-profile progress, JSON: state, profile, phase, segment, progress_pct, t, finished",
)

# --- lambda estimation and control
LAMBDA_VIRTUAL = Topic("/lambda/virtual", _F64, "1", QOS_SENSOR, "virtual lambda sensor estimate")
LAMBDA_REFERENCE = Topic("/lambda/reference", _F64, "1", QOS_COMMAND, "lambda set-point lambda_ref")
VIRTUAL_ETA_V = Topic("/lambda/virtual/eta_v", _F64, "1", QOS_SENSOR, "estimated volumetric efficiency eta_v")
VIRTUAL_AIR_FLOW = Topic("/lambda/virtual/air_flow", _F64, "kg/s", QOS_SENSOR, "estimated cylinder air flow")
VIRTUAL_FUEL_FLOW = Topic("/lambda/virtual/fuel_flow", _F64, "kg/s", QOS_SENSOR, "estimated fuel flow m_f")

# --- simulator-only truth
SIM_LAMBDA_CYLINDER = Topic(
    "/sim/lambda_cylinder", _F64, "1", QOS_SENSOR, "in-cylinder lambda (simulator truth)"
)
SIM_FUEL_FLOW = Topic("/sim/fuel_flow", _F64, "kg/s", QOS_SENSOR, "injected fuel flow (truth)")
SIM_AIR_FLOW = Topic("/sim/air_flow", _F64, "kg/s", QOS_SENSOR, "cylinder air flow (truth)")
SIM_EM_COMMAND_APPLIED = Topic(
    "/sim/em/command_applied",
    "sensor_msgs/msg/JointState",
    "V",
    QOS_SENSOR,
    "EM command cmd the plant applied in each step (truth): one joint electric_motor, effort = cmd [V] "
    "(no position/velocity); header.stamp = simulated time at which the step using it began",
)

# --- infrastructure
DIAGNOSTICS = Topic(
    "/diagnostics",
    "diagnostic_msgs/msg/DiagnosticArray",
    "",
    QOS_DIAGNOSTICS,
    "health of every node",
)
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "s", QOS_CLOCK, "simulated time (use_sim_time)")

# --- lock-step SIL (block of the "graph" work, issue 14 item 4; lambda_common.lockstep)
LOCKSTEP = Topic(
    "/lockstep/ack",
    "std_msgs/msg/String",
    "",
    QOS_DIAGNOSTICS,
    "lock-step barrier on simulated time, compact JSON: n (node), s (stage), t (simulated time of the "
    "finished step [ns], -1: hello), c (messages published per topic), r (ready), e (expected participants)",
)

_ALL = [v for v in dict(globals()).values() if isinstance(v, Topic)]

#: Every topic of the contract, keyed by name.
TOPICS: MappingProxyType = MappingProxyType({t.name: t for t in _ALL})


def by_name(name: str) -> Topic:
    """Return the contract entry of a topic.

    Parameters
    ----------
    name : str
        Fully qualified topic name.

    Returns
    -------
    Topic

    Raises
    ------
    KeyError
        If the topic is not part of the contract; the message lists the known names.
    """
    try:
        return TOPICS[name]
    except KeyError:
        raise KeyError(f"topic {name!r} is not in the contract; known: {sorted(TOPICS)}") from None


def msg_class(topic: Topic | str):
    """Import and return the Python message class of a topic or interface name.

    Parameters
    ----------
    topic : Topic or str
        A contract entry, or an interface name such as ``std_msgs/msg/Float64``.

    Returns
    -------
    type
        The generated rosidl message class.
    """
    msg_type = topic.msg_type if isinstance(topic, Topic) else topic
    pkg, kind, cls = msg_type.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def qos_profile(topic: Topic | str):
    """Return the rclpy QoS profile of a topic or of a QoS class name.

    Parameters
    ----------
    topic : Topic or str
        A contract entry or one of the ``QOS_*`` class names.

    Returns
    -------
    rclpy.qos.QoSProfile
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = topic.qos if isinstance(topic, Topic) else topic
    rel, vol, tl = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL
    table = {
        QOS_SENSOR: (rel, 50, vol),
        QOS_COMMAND: (rel, 10, vol),
        QOS_LATCHED: (rel, 1, tl),
        QOS_CLOCK: (ReliabilityPolicy.BEST_EFFORT, 1, vol),
        QOS_DIAGNOSTICS: (rel, 50, vol),
        QOS_NEWEST: (rel, 1, vol),
    }
    try:
        reliability, depth, durability = table[qos]
    except KeyError:
        raise ValueError(f"unknown QoS class {qos!r}; known: {sorted(table)}") from None
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=reliability,
        durability=durability,
    )
