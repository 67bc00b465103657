"""``swap_controller FILE``: load a controller file into a running μ-controller node as a whole.

``ros2 param load`` sends a file one parameter at a time; while the controller is configured the
node refuses single changes of its design (:mod:`lambda_mu_controller.controller_modes`), so a
controller is never a mix of two designs. This command sends the file's controller -- the design
(``controller_type`` with its matrices or gains, scaling, ``metadata.*``), ``period_s``, the
``command.*`` limits and ``anti_windup`` -- in ONE ``set_parameters_atomically`` call: the node
validates it as a whole and swaps it in bumplessly, or refuses it with the reasons and keeps
the running controller. ``--all`` sends every parameter of the file (feedback, reference,
timeouts too).

Usage::

    swap_controller config/mu_controller_1500rpm.yaml [--node /mu_controller] [--all] [--timeout 10]

Exit status: 0 swapped, 1 refused by the node (the reason is printed) or no such node, 2 the file
cannot be read.
"""

from __future__ import annotations

import argparse
import sys

from lambda_common.loader import LoadError, cli_errors
from lambda_mu_controller.controller_modes import DESIGN_PARAMS
from lambda_mu_controller.controller_params import DEFAULTS, read_params_file

__all__ = ["controller_parameters", "main"]

#: Sent with the design by default: what the design was analysed with.
_WITH_DESIGN = ("period_s", "command.min_v", "command.max_v", "command.rate_limit_v_per_s", "anti_windup")


def controller_parameters(values: dict, everything: bool = False) -> dict:
    """Return the parameters of a controller file that make up its controller (or all of them).

    Parameters
    ----------
    values : dict
        Flat parameters of the file (:func:`~lambda_mu_controller.controller_params.read_params_file`).
    everything : bool
        Keep every parameter.

    Returns
    -------
    dict
    """
    if everything:
        return dict(values)
    return {k: v for k, v in values.items() if k in DESIGN_PARAMS or k.startswith("metadata.") or k in _WITH_DESIGN}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swap_controller", description=__doc__.split("\n\n")[0])
    p.add_argument("file", help="controller parameters file (--params-file layout, e.g. a synth output)")
    p.add_argument("--node", default="/mu_controller", help="fully qualified node name (default /mu_controller)")
    p.add_argument("--all", action="store_true", help="send every parameter of the file, not only the controller")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the node's service")
    return p


@cli_errors("swap_controller")
def main(argv=None) -> int:
    """Entry point of ``ros2 run lambda_mu_controller swap_controller``."""
    args = _parser().parse_args(argv)
    node_name = args.node if args.node.startswith("/") else "/" + args.node
    try:
        values = read_params_file(args.file, node_name=node_name.rsplit("/", 1)[-1])
    except LoadError:
        raise
    except (OSError, ValueError) as exc:
        raise LoadError.at(args.file, 0, "file", str(exc)) from None
    if "controller_type" not in values:
        raise LoadError.at(args.file, 0, "controller_type", "missing: not a controller file")
    unknown = sorted(k for k in values if k not in DEFAULTS and not k.startswith("metadata."))
    if unknown:
        raise LoadError.at(args.file, 0, unknown[0], f"unknown parameter(s) {unknown}")
    send = controller_parameters(values, args.all)

    import rclpy
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from lambda_common.node_lifetime import make

    context = rclpy.Context()
    rclpy.init(context=context)
    node = None
    try:
        node = make(Node, "swap_controller", context=context)
        client = node.create_client(SetParametersAtomically, f"{node_name}/set_parameters_atomically")
        if not client.wait_for_service(timeout_sec=args.timeout):
            print(f"swap_controller: no node {node_name} (service not available)", file=sys.stderr)
            return 1
        request = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in send.items()]
        )
        from rclpy.executors import SingleThreadedExecutor

        future = client.call_async(request)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=args.timeout)
        if not future.done():
            print(f"swap_controller: {node_name} did not answer within {args.timeout:g} s", file=sys.stderr)
            return 1
        result = future.result().result
        if not result.successful:
            print(f"swap_controller: {node_name} refused the controller: {result.reason}", file=sys.stderr)
            return 1
        ctype = values["controller_type"]
        print(f"swap_controller: {node_name} runs {ctype} from {args.file} ({len(send)} parameters)")
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        context.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
