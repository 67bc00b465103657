"""PRBS command source for identification experiments (thesis Sec. 3.7.1): ROS node.

Publishes the EM command (contract ``EM_COMMAND``, V) of an open-loop identification run: first
``settle_s`` at ``offset_V`` (the equilibrium of Eqs. 3.29-3.30), then ``duration_s`` of the
maximal-length PRBS of :func:`lambda_model.identification.prbs.prbs` (``offset_V +/- amplitude_V``,
a level change possible every ``clock_period_s``), then 0 V until the node stops (and 0 V on
shutdown).  Time is the node clock: run it with ``use_sim_time:=true`` next to an accelerated
plant simulator; the sequence starts at the first tick with a valid (non-zero) time.

Parameters
----------
register_length : int
    Shift-register length n (2 ... 16); period ``(2**n - 1) * clock_period_s``.
clock_period_s : float
    PRBS clock period T_c [s] (0.01 ... 60).
amplitude_V : float
    Half the level difference [V] (0 < a <= 1).
offset_V : float
    Mid level [V] (|offset| <= 1).
seed : int
    Seed of the initial register state (>= 0).
settle_s : float
    Time at ``offset_V`` before the PRBS [s] (>= 0).
duration_s : float
    Length of the PRBS part [s] (0: one period).
publish_rate_hz : float
    Command publication rate [Hz] (1 ... 1000); the level is evaluated at each tick.
wait_for_subscribers : int
    Hold ``offset_V`` (phase ``waiting for subscribers``) until the command publisher has this
    many matched subscriptions (e.g. 2: plant and recorder), then start the sequence (0: at once).

Changing any parameter restarts the sequence.  Diagnostics component ``prbs``: phase
(``waiting for time``, ``settling``, ``prbs``, ``finished``), ``progress_pct``, ``t_s`` (time
since the start), ``finished``, the period, crest factor (3.26) and excited band.
"""

from __future__ import annotations

import math
import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from lambda_common import contract, lockstep
from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.runtime import run_node
from lambda_model.identification.prbs import prbs

__all__ = ["PARAMETERS", "PrbsSourceNode", "check_parameter", "main"]

PARAMETERS = {
    "register_length": 8,
    "clock_period_s": 0.2,
    "amplitude_V": 0.02,
    "offset_V": 0.04,
    "seed": 1,
    "settle_s": 10.0,
    "duration_s": 0.0,
    "publish_rate_hz": 100.0,
    "wait_for_subscribers": 0,
}


def check_parameter(name: str, value) -> str | None:
    """Return why ``value`` is not acceptable for parameter ``name``, or None.

    Parameters
    ----------
    name : str
        Parameter name (one of :data:`PARAMETERS`).
    value : object
        Proposed value.

    Returns
    -------
    str or None
        The reason for a rejection.
    """

    def num(v):
        return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)

    def integer(v):
        return isinstance(v, int) and not isinstance(v, bool)

    if name == "register_length" and not (integer(value) and 2 <= value <= 16):
        return f"register_length: value {value!r} must be an integer in [2, 16]"
    if name == "clock_period_s" and not (num(value) and 0.01 <= value <= 60.0):
        return f"clock_period_s: value {value!r} outside [0.01, 60] s"
    if name == "amplitude_V" and not (num(value) and 0.0 < value <= 1.0):
        return f"amplitude_V: value {value!r} outside (0, 1] V"
    if name == "offset_V" and not (num(value) and abs(value) <= 1.0):
        return f"offset_V: value {value!r} outside [-1, 1] V"
    if name == "seed" and not (integer(value) and value >= 0):
        return f"seed: value {value!r} must be an integer >= 0"
    if name == "settle_s" and not (num(value) and 0.0 <= value <= 3600.0):
        return f"settle_s: value {value!r} outside [0, 3600] s"
    if name == "duration_s" and not (num(value) and 0.0 <= value <= 86400.0):
        return f"duration_s: value {value!r} outside [0, 86400] s (0: one period)"
    if name == "publish_rate_hz" and not (num(value) and 1.0 <= value <= 1000.0):
        return f"publish_rate_hz: value {value!r} outside [1, 1000] Hz"
    if name == "wait_for_subscribers" and not (integer(value) and 0 <= value <= 100):
        return f"wait_for_subscribers: value {value!r} must be an integer in [0, 100]"
    return None


@explicit_lifetime
class PrbsSourceNode(Node):
    """Publish a PRBS EM command after a settling interval, then 0 V (see the module docstring).

    Parameters
    ----------
    **kwargs
        Passed to ``rclpy.node.Node`` (e.g. ``context=``, ``parameter_overrides=``).
    """

    def __init__(self, **kwargs):
        super().__init__("prbs_source", **kwargs)
        self._lockstep = lockstep.Participant(self, stage=1)  # deterministic SIL (lambda_common.lockstep)
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.diagnostics = DiagnosticsPublisher(self)
        t = contract.EM_COMMAND
        self._pub = self.create_publisher(contract.msg_class(t), t.name, contract.qos_profile(t))
        self._timer = None
        self._configure({n: self.get_parameter(n).value for n in PARAMETERS})
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"prbs_source started: n = {self._v['register_length']}, T_c = {self._v['clock_period_s']} s, "
            f"{self._v['offset_V']} +/- {self._v['amplitude_V']} V, settle {self._v['settle_s']} s, "
            f"PRBS {self._duration:.1f} s (period {self._sig.period_s:.1f} s)"
        )

    # ------------------------------------------------------------------ configuration
    def _configure(self, v: dict) -> None:
        bad = [r for n, val in v.items() if (r := check_parameter(n, val)) is not None]
        if bad:  # declared defaults are valid; overrides from the command line may not be
            self.get_logger().warning("; ".join(bad) + " -- using the defaults for those")
            v = {n: (PARAMETERS[n] if check_parameter(n, val) else val) for n, val in v.items()}
        self._v = dict(v)
        self._sig = prbs(
            int(v["register_length"]),
            float(v["clock_period_s"]),
            float(v["amplitude_V"]),
            float(v["offset_V"]),
            int(v["seed"]),
        )
        self._levels = self._sig.u  # one sample per clock period: one PRBS period
        self._duration = float(v["duration_s"]) or self._sig.period_s
        self._t0: float | None = None
        self._finished = False
        self._phase = "waiting for time"
        if self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
        self._timer = self.create_timer(1.0 / float(v["publish_rate_hz"]), self._on_timer)
        self._status(0.0)

    def _on_set_parameters(self, params) -> SetParametersResult:
        new = dict(self._v)
        for prm in params:
            if prm.name not in PARAMETERS:
                continue
            reason = check_parameter(prm.name, prm.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            new[prm.name] = prm.value
        if new != self._v:
            self._configure(new)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ signal
    def command_at(self, tau: float) -> float:
        """EM command [V] at ``tau`` seconds after the start of the sequence.

        Parameters
        ----------
        tau : float
            Time since the start [s].

        Returns
        -------
        float
            ``offset_V`` while settling, the PRBS level during the sequence, 0 V after it.
        """
        settle = float(self._v["settle_s"])
        if tau < settle:
            return float(self._v["offset_V"])
        s = tau - settle
        if s >= self._duration - 1e-9:
            return 0.0
        k = int(math.floor(s / float(self._v["clock_period_s"]) + 1e-9))
        return float(self._levels[k % len(self._levels)])

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if now <= 0.0:  # sim time not started yet (no /clock): publish nothing
            return
        msg = contract.msg_class(contract.EM_COMMAND)()
        if self._t0 is None:
            n_sub = self._pub.get_subscription_count()
            if n_sub < int(self._v["wait_for_subscribers"]):
                msg.data = float(self._v["offset_V"])  # hold the operating point until the graph is up
                self._pub.publish(msg)
                if self._phase != "waiting for subscribers":
                    self._phase = "waiting for subscribers"
                    self._status(0.0)
                return
            self._t0 = now
        tau = now - self._t0
        msg.data = self.command_at(tau)
        self._pub.publish(msg)
        settle = float(self._v["settle_s"])
        phase = "settling" if tau < settle else ("prbs" if tau < settle + self._duration - 1e-9 else "finished")
        if phase != self._phase:
            self._phase = phase
            self._finished = phase == "finished"
            self._status(tau)
            self.diagnostics.publish()  # phase changes are announced at once, not at the next period
            if self._finished:
                self.get_logger().info(f"PRBS sequence finished after {tau:.2f} s; commanding 0 V")
        elif int(tau * 2.0) != int((tau - 1.0 / float(self._v["publish_rate_hz"])) * 2.0):
            self._status(tau)

    def _status(self, tau: float) -> None:
        total = float(self._v["settle_s"]) + self._duration
        pct = 100.0 * min(max(tau / total, 0.0), 1.0) if total > 0 else 100.0
        s = self._sig
        self.diagnostics.set(
            "prbs",
            OK,
            f"{self._phase} ({pct:.1f} %)" if not self._finished else "sequence finished; commanding 0 V",
            phase=self._phase,
            progress_pct=f"{pct:.2f}",
            t_s=f"{tau:.3f}",
            finished="true" if self._finished else "false",
            period_s=f"{s.period_s:.6g}",
            duration_s=f"{self._duration:.6g}",
            crest_factor=f"{s.crest_factor:.4g}",
            band_hz=f"{s.band_hz[0]:.4g}..{s.band_hz[1]:.4g}",
        )

    def publish_zero(self) -> None:
        """Publish 0 V once (shutdown hook)."""
        msg = contract.msg_class(contract.EM_COMMAND)()
        msg.data = 0.0
        self._pub.publish(msg)


def _on_shutdown(node: PrbsSourceNode) -> None:
    node.publish_zero()
    node.get_logger().info("prbs_source stopped (0 V commanded)")


def main(args=None) -> int:
    """Console entry point ``prbs_source``."""
    return run_node(PrbsSourceNode, args, on_shutdown=_on_shutdown)


if __name__ == "__main__":
    sys.exit(main())
