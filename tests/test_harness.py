"""The in-process harness: isolated context on the session domain, two nodes talk, clean teardown."""

import os

from std_msgs.msg import Float64

from lambda_common import contract


def test_discovery_is_localhost_and_domain_is_coordinated(ros, ros_domain_id):
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 1 <= ros_domain_id <= 100
    assert ros.context.get_domain_id() == ros_domain_id


def test_two_nodes_exchange_a_message(ros):
    topic = contract.EM_COMMAND
    talker = ros.node("talker")
    listener = ros.node("listener")
    received = []
    listener.create_subscription(
        contract.msg_class(topic),
        topic.name,
        lambda m: received.append(m.data),
        contract.qos_profile(topic),
    )
    pub = talker.create_publisher(contract.msg_class(topic), topic.name, contract.qos_profile(topic))
    assert ros.wait_for(lambda: pub.get_subscription_count() == 1, 10.0), "no discovery on localhost"
    for v in (0.01, 0.02, 0.03):
        pub.publish(Float64(data=v))
    assert ros.wait_for(lambda: len(received) == 3, 5.0)
    assert received == [0.01, 0.02, 0.03]


def test_harness_teardown_leaves_nothing(ros_domain_id):
    import threading

    from lambda_common.testing import RosHarness

    before = {t.ident for t in threading.enumerate()}
    h = RosHarness(ros_domain_id)
    h.node("short_lived")
    h.close()
    assert not h.context.ok()
    after = [t for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    assert after == []
