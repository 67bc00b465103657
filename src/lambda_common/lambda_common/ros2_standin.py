"""The introspection part of the minimal ``ros2`` stand-in (``scripts/bin/ros2``), on rclpy.

Where no ROS 2 installation provides ros2cli (this project's pip set-up), ``. env.sh`` puts a
stand-in ``ros2`` on ``PATH``. Besides ``run`` and ``pkg`` it offers the few commands a test-bed
engineer needs to drive a running graph, with ros2cli's syntax and output:

- ``ros2 node list``, ``ros2 topic list``;
- ``ros2 lifecycle get NODE``, ``ros2 lifecycle set NODE TRANSITION``
  (configure, activate, deactivate, cleanup, shutdown);
- ``ros2 service call SERVICE std_srvs/srv/Trigger`` (e.g. ``/waterbrake_bridge/start``);
- ``ros2 param get NODE NAME``, ``ros2 param set NODE NAME VALUE`` (VALUE in YAML, as ros2cli),
  ``ros2 param load NODE FILE`` (one SetParameters call per parameter, exactly as ros2cli's
  ``param load`` does).

Every command waits up to ``--timeout`` seconds (default 5) for discovery and the answer.
Exit status 0 on success, 1 when the node/service is not found or the request was refused.
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["main"]

TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")


def _node(context):
    from rclpy.node import Node

    from lambda_common.node_lifetime import make

    name = f"_ros2_standin_{int(time.time() * 1e3) % 100000}"
    return make(Node, name, context=context, start_parameter_services=False)


def _call(node, srv_type, name: str, request, timeout: float):
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        raise LookupError(f"service {name} not available (is the node running, on this ROS_DOMAIN_ID?)")
    future = client.call_async(request)
    node.executor.spin_until_future_complete(future, timeout_sec=timeout)
    if not future.done():
        raise TimeoutError(f"no answer from {name} within {timeout:g} s")
    return future.result()


def _full(node_name: str) -> str:
    return node_name if node_name.startswith("/") else "/" + node_name


def _discover(node, timeout: float, what):
    """Poll a graph query until its answer is non-trivial and unchanged for 0.5 s (or timeout)."""
    deadline = time.monotonic() + timeout
    found, since = what(), time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(0.1)
        now = what()
        if now != found:
            found, since = now, time.monotonic()
        elif len(found) > 1 and time.monotonic() - since >= 0.5:
            break
    return found


def _node_list(node, args) -> int:
    names = _discover(node, args.timeout, node.get_node_names_and_namespaces)
    own = node.get_name()
    for n, ns in sorted(names, key=lambda x: (x[1], x[0])):
        if n != own:
            print(f"{ns.rstrip('/')}/{n}")
    return 0


def _topic_list(node, args) -> int:
    topics = _discover(node, args.timeout, node.get_topic_names_and_types)
    for name, types in sorted(topics):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _lifecycle(node, args) -> int:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    target = _full(args.node)
    if args.verb == "get":
        res = _call(node, GetState, f"{target}/get_state", GetState.Request(), args.timeout)
        print(f"{res.current_state.label} [{res.current_state.id}]")
        return 0
    ids = {
        "configure": Transition.TRANSITION_CONFIGURE,
        "activate": Transition.TRANSITION_ACTIVATE,
        "deactivate": Transition.TRANSITION_DEACTIVATE,
        "cleanup": Transition.TRANSITION_CLEANUP,
        "shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
    }
    req = ChangeState.Request()
    req.transition.id = ids[args.transition]
    req.transition.label = args.transition
    res = _call(node, ChangeState, f"{target}/change_state", req, args.timeout)
    print("Transitioning successful" if res.success else "Transitioning failed")
    return 0 if res.success else 1


def _service(node, args) -> int:
    if args.type != "std_srvs/srv/Trigger":
        print("ros2 stand-in: only std_srvs/srv/Trigger services can be called", file=sys.stderr)
        return 2
    from std_srvs.srv import Trigger

    print("requester: making request: std_srvs.srv.Trigger_Request()\n")
    res = _call(node, Trigger, args.service, Trigger.Request(), args.timeout)
    print(f"response:\n{res!r}\n")
    return 0 if res.success else 1


def _value(msg):
    """Python value of an rcl_interfaces ParameterValue."""
    from rcl_interfaces.msg import ParameterType as T

    return {
        T.PARAMETER_BOOL: lambda: msg.bool_value,
        T.PARAMETER_INTEGER: lambda: msg.integer_value,
        T.PARAMETER_DOUBLE: lambda: msg.double_value,
        T.PARAMETER_STRING: lambda: msg.string_value,
        T.PARAMETER_BYTE_ARRAY: lambda: list(msg.byte_array_value),
        T.PARAMETER_BOOL_ARRAY: lambda: list(msg.bool_array_value),
        T.PARAMETER_INTEGER_ARRAY: lambda: list(msg.integer_array_value),
        T.PARAMETER_DOUBLE_ARRAY: lambda: list(msg.double_array_value),
        T.PARAMETER_STRING_ARRAY: lambda: list(msg.string_array_value),
    }.get(msg.type, lambda: None)()


def _set_one(node, target: str, param, timeout: float) -> tuple[bool, str]:
    from rcl_interfaces.srv import SetParameters

    req = SetParameters.Request(parameters=[param])
    (result,) = _call(node, SetParameters, f"{target}/set_parameters", req, timeout).results
    return result.successful, result.reason


def _param(node, args) -> int:
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import get_parameter_value, parameter_dict_from_yaml_file

    target = _full(args.node)
    if args.verb == "get":
        res = _call(
            node, GetParameters, f"{target}/get_parameters", GetParameters.Request(names=[args.name]), args.timeout
        )
        if not res.values or res.values[0].type == 0:
            print("Parameter not set.")
            return 1
        print(f"Parameter value is: {_value(res.values[0])}")
        return 0
    if args.verb == "set":
        param = ParameterMsg(name=args.name, value=get_parameter_value(string_value=args.value))
        ok, reason = _set_one(node, target, param, args.timeout)
        print("Set parameter successful" if ok else f"Setting parameter failed: {reason}")
        return 0 if ok else 1
    # load: one call per parameter, in file order (ros2cli's behaviour; a node must stay consistent)
    params = parameter_dict_from_yaml_file(args.file, use_wildcard=True, target_nodes=[target])
    failed = 0
    for name, param_msg in params.items():  # rcl_interfaces/Parameter messages
        ok, reason = _set_one(node, target, param_msg, args.timeout)
        if ok:
            print(f"Set parameter {name} successful")
        else:
            failed += 1
            print(f"Set parameter {name} failed" + (f": {reason}" if reason else ""))
    return 0 if not failed else 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2", description="minimal lambda-testbed stand-in for ros2cli")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--timeout", type=float, default=5.0, help="discovery/answer timeout [s]")
    sub = p.add_subparsers(dest="command", required=True)
    node = sub.add_parser("node").add_subparsers(dest="verb", required=True)
    node.add_parser("list", parents=[common])
    topic = sub.add_parser("topic").add_subparsers(dest="verb", required=True)
    tl = topic.add_parser("list", parents=[common])
    tl.add_argument("-t", "--show-types", action="store_true")
    lc = sub.add_parser("lifecycle").add_subparsers(dest="verb", required=True)
    lc.add_parser("get", parents=[common]).add_argument("node")
    ls = lc.add_parser("set", parents=[common])
    ls.add_argument("node")
    ls.add_argument("transition", choices=TRANSITIONS)
    svc = sub.add_parser("service").add_subparsers(dest="verb", required=True)
    sc = svc.add_parser("call", parents=[common])
    sc.add_argument("service")
    sc.add_argument("type")
    par = sub.add_parser("param").add_subparsers(dest="verb", required=True)
    pg = par.add_parser("get", parents=[common])
    pg.add_argument("node")
    pg.add_argument("name")
    ps = par.add_parser("set", parents=[common])
    ps.add_argument("node")
    ps.add_argument("name")
    ps.add_argument("value")
    pl = par.add_parser("load", parents=[common])
    pl.add_argument("node")
    pl.add_argument("file")
    return p


_HANDLERS = {"node": _node_list, "topic": _topic_list, "lifecycle": _lifecycle, "service": _service, "param": _param}


def main(argv: list[str] | None = None) -> int:
    """Run one stand-in command (see the module docstring); return the exit status."""
    args = _parser().parse_args(argv)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = _node(context)
        executor = SingleThreadedExecutor(context=context)  # kept: the node holds it only weakly
        executor.add_node(node)
        return _HANDLERS[args.command](node, args)
    except (LookupError, TimeoutError) as exc:
        print(f"ros2: {exc}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        context.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
