"""Repository-wide pytest set-up: DDS confined to this host, one coordinated domain per session.

Fixtures
--------
ros_domain_id
    The session's ROS domain id, reserved through ``domain_coordinator``.
ros
    A :class:`lambda_common.testing.RosHarness`: isolated rclpy Context on that domain,
    nodes spun in-process on a MultiThreadedExecutor; teardown leaves no context or
    harness thread behind (checked).
ros_single, ros_events
    The same on rclpy's SingleThreadedExecutor / C++ EventsExecutor.

Every test (autouse ``_rcl_released``): no rclpy node, context or DDS participant the test made
outlives it -- a node left to the garbage collector is finalised at an arbitrary moment and can
deadlock Fast DDS (:mod:`lambda_common.rcl_leaks`).  What is left is released at the end of the
test and the test fails naming what made it.
"""

import os
import sys
import threading

# Before anything can import rclpy: discovery never leaves this machine.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
# Numerics (issues 14, 21): BLAS on one thread in the tests and the processes they start (a BLAS
# library loaded later reads this; pytest_configure limits those already loaded).  The design
# commands pin it themselves (lambda_model.blas), whatever the user has.  OPENBLAS_CORETYPE and
# OPENBLAS_L2_SIZE are never touched: some machines set them to avoid OpenBLAS bugs.
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import pytest

_domain_cm = None


def pytest_configure(config):
    """Reserve a domain id for the whole session and export it for subprocesses."""
    global _domain_cm
    from domain_coordinator import domain_id

    _domain_cm = domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(_domain_cm.__enter__())
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    from lambda_common import rcl_leaks

    rcl_leaks.track()


def pytest_unconfigure(config):
    """Release the session's domain id."""
    global _domain_cm
    if "lambda_common.rcl_leaks" in sys.modules:  # module-scoped nodes left: released now, not at exit
        sys.modules["lambda_common.rcl_leaks"].release_all()
    if _domain_cm is not None:
        _domain_cm.__exit__(None, None, None)
        _domain_cm = None


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    """The coordinated ROS domain id of this test session."""
    return int(os.environ["ROS_DOMAIN_ID"])


@pytest.fixture(autouse=True)
def _rcl_released():
    """Fail a test that leaves an rclpy node, context or DDS participant behind (released here)."""
    from lambda_common import rcl_leaks

    since = rcl_leaks.mark()
    yield
    problems = rcl_leaks.check_since(since)
    if problems:
        pytest.fail("\n".join(problems), pytrace=False)


def _harness(domain_id, **kwargs):
    from lambda_common.testing import RosHarness

    before = set(threading.enumerate())
    harness = RosHarness(domain_id, **kwargs)
    try:
        yield harness
    finally:
        harness.close()
    assert not harness.context.ok(), "harness context still running after teardown"
    assert not harness.leaked, "nodes made in the harness context, never added nor destroyed: " + "; ".join(
        harness.leaked
    )
    leftover = [t for t in threading.enumerate() if t not in before and t.is_alive() and t.name == "ros-harness-spin"]
    assert not leftover, f"threads left behind: {leftover}"


@pytest.fixture
def ros(ros_domain_id):
    """An in-process ROS harness; torn down (and checked) after the test."""
    yield from _harness(ros_domain_id)


@pytest.fixture
def ros_events(ros_domain_id):
    """A harness on rclpy's C++ EventsExecutor (the cheapest per message; lock-step graphs)."""
    yield from _harness(ros_domain_id, executor="events")


@pytest.fixture
def ros_single(ros_domain_id):
    """A harness on rclpy's single-threaded executor (lock-step runs with many callbacks).

    rclpy's multi-threaded executor is about 10x slower there.
    """
    yield from _harness(ros_domain_id, executor="single")
