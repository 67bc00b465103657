"""No rcl node is left to the garbage collector (lambda_common.node_lifetime, lambda_common.rcl_leaks).

The measure is the process' Fast DDS participants (one ``dds.ev.N`` thread each): a participant
goes when the last rcl node of its context is finalised.  Every test runs with the cyclic GC
disabled, so a participant that goes, goes because the code released it, not because a GC pass
happened to run.
"""

import gc

import pytest
import rclpy
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from lambda_common import contract, rcl_leaks
from lambda_common.latest import LatestInput
from lambda_common.node_lifetime import explicit_lifetime, is_released, make, release
from lambda_common.testing import RosHarness

participants = rcl_leaks.dds_participants
pytestmark = pytest.mark.skipif(participants() is None, reason="needs /proc/self/task")


@pytest.fixture(autouse=True)
def no_gc():
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


@explicit_lifetime
class Managed(LifecycleNode):
    def __init__(self, fail: bool = False, **kwargs):
        super().__init__("lifetime_managed", **kwargs)
        self.pub = self.create_publisher(Float64, "/lifetime/out", 1)
        self.cleaned = False
        if fail:
            raise ValueError("lifetime_managed: bad parameter")

    def on_configure(self, state):
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self):
        self.cleaned = True
        return super().destroy_node()


def test_a_destroyed_lifecycle_node_takes_its_participant_with_it(ros_domain_id):
    before = participants()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        node = Managed(context=ctx)
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert participants() - before
        node.destroy_node()  # rclpy's own destroy_node leaves the state machine, which holds the rcl node
        assert node.cleaned and is_released(node)
        assert participants() == before  # gone now, the context still up
    finally:
        ctx.try_shutdown()


def test_a_constructor_that_raises_releases_the_half_built_node(ros_domain_id):
    before = participants()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        with pytest.raises(ValueError, match="bad parameter"):
            Managed(fail=True, context=ctx)
        assert participants() == before
        # rclpy's Node.__init__ itself failing after it made the handle (a mistyped override)
        with pytest.raises(rclpy.exceptions.InvalidParameterTypeException):
            make(Node, "lifetime_plain", context=ctx, parameter_overrides=[Parameter("use_sim_time", value="yes")])
        with pytest.raises(rclpy.exceptions.InvalidParameterTypeException):
            Managed(context=ctx, parameter_overrides=[Parameter("use_sim_time", value="yes")])
        assert participants() == before
    finally:
        ctx.try_shutdown()


def test_the_class_cleanup_runs_on_a_half_built_node(ros_domain_id):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    made = []

    @explicit_lifetime
    class Records(Managed):
        def __init__(self, **kwargs):
            made.append(self)
            super().__init__(fail=True, **kwargs)

    try:
        with pytest.raises(ValueError):
            Records(context=ctx)
        assert made[0].cleaned and is_released(made[0])
    finally:
        ctx.try_shutdown()


def test_a_polled_input_goes_with_its_node(ros_domain_id):
    """LatestInput's bare subscription is in none of the node's lists: release() destroys it."""
    before = participants()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        node = make(Node, "lifetime_polled", context=ctx)
        LatestInput(node, contract.EM_COMMAND, executed=False)
        Node.destroy_node(node)  # what rclpy does: the subscription, so the rcl node, stays
        assert not is_released(node) and participants() - before
        release(node)
        assert is_released(node) and participants() == before
    finally:
        ctx.try_shutdown()


def test_the_harness_releases_and_names_a_node_it_was_not_given(ros_domain_id):
    before = participants()
    h = RosHarness(ros_domain_id)
    stray = Node("lifetime_stray", context=h.context)  # never added to the harness
    h.close()
    assert is_released(stray) and participants() == before
    assert len(h.leaked) == 1
    assert "node never destroyed: Node 'lifetime_stray'" in h.leaked[0] and "test_node_lifetime.py:" in h.leaked[0]


def test_a_node_dropped_without_destroy_keeps_its_rcl_node_until_the_check(ros_domain_id):
    """Freed by its last reference going (here at once; in a cycle, whenever the GC runs): the check
    kept its handle, so the participant goes at the check, not at the drop."""
    before = participants()
    h = RosHarness(ros_domain_id)
    Node("lifetime_dropped", context=h.context)  # no reference kept
    assert participants() - before  # still there: the leak check holds the rcl node
    h.close()
    assert participants() == before
    assert h.leaked == [h.leaked[0]] and h.leaked[0].startswith("node dropped without destroy_node")
    assert "'lifetime_dropped'" in h.leaked[0]


def test_the_leak_check_releases_what_a_test_left_and_says_what_made_it(ros_domain_id):
    since = rcl_leaks.mark()
    before = participants()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    node = Managed(context=ctx)
    problems = rcl_leaks.check_since(since)
    assert len(problems) == 2, problems
    assert problems[0].startswith("node never destroyed: Managed 'lifetime_managed' made at")
    assert "test_node_lifetime.py:" in problems[0]
    assert problems[1].startswith("context never shut down")
    assert is_released(node) and not ctx.ok() and participants() == before


def test_the_leak_check_shuts_down_a_dropped_context(ros_domain_id):
    since = rcl_leaks.mark()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    handle = ctx.handle
    del ctx
    problems = rcl_leaks.check_since(since)
    assert len(problems) == 1 and problems[0].startswith("context dropped without shutdown"), problems
    with handle:
        assert not handle.ok()


def test_the_leak_check_counts_participants_whatever_holds_them(ros_domain_id):
    """An rcl entity nobody knows about keeps the participant: the last line of the check reports it."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    since = rcl_leaks.mark()
    before = participants()
    h = RosHarness(ros_domain_id)
    node = h.node("lifetime_hidden")
    qos = contract.qos_profile(contract.QOS_NEWEST).get_c_qos_profile()
    with node.handle:
        hidden = _rclpy.Subscription(node.handle, Float64, "/lifetime/hidden", qos)
    h.close()
    problems = rcl_leaks.check_since(since)
    assert problems == [
        "1 DDS participant(s) made by this test outlived it (still alive after gc.collect()): an rcl node not destroyed"
    ]
    hidden.destroy_when_not_in_use()
    assert participants() == before
