"""The topic contract: one owner of names, types, units and QoS, used by every node."""

import pathlib
import re

import pytest

from lambda_common import contract

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_every_topic_resolves_to_a_message_class_and_qos():
    assert len(contract.TOPICS) >= 20
    for topic in contract.TOPICS.values():
        cls = contract.msg_class(topic)
        assert cls.__name__ == topic.msg_type.split("/")[-1]
        assert contract.qos_profile(topic).depth >= 1
        assert topic.name.startswith("/")


def test_design_table_topics_and_units():
    c = contract
    assert c.JOINT_STATES.msg_type == "sensor_msgs/msg/JointState"
    assert c.INTAKE_PRESSURE.unit == "Pa"
    assert c.INTAKE_TEMPERATURE.unit == "degC"  # sensor_msgs/Temperature fixes Celsius
    assert c.EM_COMMAND.unit == "V"
    assert c.WATERBRAKE_TORQUE_SETPOINT.unit == "N*m"
    assert c.CLOCK.msg_type == "rosgraph_msgs/msg/Clock"
    assert c.JOINT_NAMES == ("engine", "electric_motor", "turbocharger")


def test_unknown_topic_names_the_known_ones():
    with pytest.raises(KeyError, match="/testbed/em/command"):
        contract.by_name("/testbed/em/comand")


def test_no_node_module_spells_a_contract_topic_name():
    """Topic names live in lambda_common.contract only."""
    names = [t.name for t in contract.TOPICS.values()]
    pattern = re.compile("|".join(re.escape(f'"{n}"') + "|" + re.escape(f"'{n}'") for n in names))
    offenders = []
    for path in (ROOT / "src").rglob("*.py"):
        if path.name == "contract.py" or "/test/" in str(path):
            continue
        if pattern.search(path.read_text()):
            offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []
