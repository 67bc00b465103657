"""The engine's acceleration response to load steps as an uncertain family (Sec. 3.9, 3.10.3).

Each load step of a run gives one data set with input ``Delta M_req = M_req - M_req0``
[N*m] (requested torque minus its value before the step) and output ``dN_e/dt``
[rad/s^2]; one continuous-time transfer function is identified per step
(:func:`~lambda_model.identification.ctfit.tfest`).  A nominal member is chosen and a
multiplicative weight ``W`` covering the relative errors of all members is fitted
(:func:`~lambda_model.identification.cover.uncertainty_cover`), giving Eq. (3.58)
``dN_e/dt = G_nom (1 + W Delta) Delta M_req``.

The thesis picks the nominal by eye (the step response in the middle of the others);
:func:`choose_nominal` makes that choice reproducible as the member whose largest
relative error to the others is smallest on the grid, and ``nominal=`` overrides it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cover import relative_errors, uncertainty_cover
from .ctfit import IdentifiedTF, tfest

__all__ = [
    "AccelerationModel",
    "LoadStep",
    "choose_nominal",
    "identify_acceleration_model",
    "segment_load_steps",
    "uncertain_step_responses",
]


@dataclass(frozen=True)
class LoadStep:
    """One load-step data set of Sec. 3.9.

    Attributes
    ----------
    t : ndarray
        Equally spaced times [s].
    delta_M_req : ndarray
        Requested-torque change ``M_req - M_req0`` [N*m].
    dN_e_dt : ndarray
        Engine acceleration about its pre-step value [rad/s^2].
    step_Nm : float
        Size of the step [N*m].
    """

    t: np.ndarray
    delta_M_req: np.ndarray
    dN_e_dt: np.ndarray
    step_Nm: float

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return float(self.t[1] - self.t[0])


def segment_load_steps(t, M_req, dN_e_dt, *, min_step_Nm: float = 10.0, pre_s: float = 1.0) -> list[LoadStep]:
    """Split a run with several load steps into one data set per step.

    Parameters
    ----------
    t : array_like
        Equally spaced times [s].
    M_req : array_like
        Requested torque (brake set-point) [N*m], piecewise constant.
    dN_e_dt : array_like
        Engine acceleration [rad/s^2].
    min_step_Nm : float, optional
        Smallest jump counted as a step.
    pre_s : float, optional
        Time kept before each step [s] (its samples give ``M_req0`` and the acceleration level).

    Returns
    -------
    list of LoadStep
        One data set per step, each ending just before the next step (or at the end).
    """
    t = np.asarray(t, dtype=float)
    M = np.asarray(M_req, dtype=float)
    a = np.asarray(dN_e_dt, dtype=float)
    jumps = np.nonzero(np.abs(np.diff(M)) >= min_step_Nm)[0] + 1
    # a ramp shows as consecutive jumps: keep the first sample of each group
    if len(jumps):
        jumps = jumps[np.concatenate([[True], np.diff(jumps) > 1])]
    dt = t[1] - t[0]
    n_pre = max(1, int(round(pre_s / dt)))
    steps = []
    for i, j in enumerate(jumps):
        lo = max(0, j - n_pre)
        hi = jumps[i + 1] if i + 1 < len(jumps) else len(t)
        M0 = float(np.mean(M[lo:j]))
        a0 = float(np.mean(a[lo:j]))
        du = M[lo:hi] - M0
        steps.append(LoadStep(t[lo:hi] - t[lo], du, a[lo:hi] - a0, float(M[j] - M0)))
    return steps


@dataclass(frozen=True)
class AccelerationModel:
    """Uncertain acceleration model, Eq. (3.58).

    Attributes
    ----------
    family : list of IdentifiedTF
        One identified model per load step.
    nominal_index : int
        Index of the nominal member.
    weight : control.TransferFunction
        Multiplicative uncertainty weight ``W_Ne``.
    omega : ndarray
        Grid [rad/s] on which ``W`` covers the family.
    rel_errors : ndarray
        ``|G_k/G_nom - 1|`` on ``omega``, one row per member.
    step_Nm : ndarray
        Step sizes of the members [N*m].
    """

    family: list
    nominal_index: int
    weight: object
    omega: np.ndarray
    rel_errors: np.ndarray
    step_Nm: np.ndarray

    @property
    def nominal(self):
        """Nominal transfer function ``G_nom`` (``Delta M_req -> dN_e/dt``)."""
        return self.family[self.nominal_index].tf()


def choose_nominal(family, omega) -> int:
    """Index of the member whose largest relative error to all others is smallest.

    Parameters
    ----------
    family : sequence
        Members (python-control systems or :class:`IdentifiedTF`).
    omega : array_like
        Frequency grid [rad/s].

    Returns
    -------
    int
        Index of the nominal.
    """
    systems = [g.tf() if isinstance(g, IdentifiedTF) else g for g in family]
    worst = [relative_errors(systems, g0, omega).max() for g0 in systems]
    return int(np.argmin(worst))


def identify_acceleration_model(
    steps,
    n_poles: int = 2,
    n_zeros: int = 1,
    *,
    zeros_at_origin: int = 1,
    nominal: int | None = None,
    weight_order: int = 5,
    omega=None,
    **tfest_kwargs,
) -> AccelerationModel:
    """Identify one model per load step, choose the nominal and fit the covering weight.

    Parameters
    ----------
    steps : sequence of LoadStep
        Load-step data sets (e.g. from :func:`segment_load_steps`).
    n_poles, n_zeros : int, optional
        Structure of every member.
    zeros_at_origin : int, optional
        Zeros fixed at ``s = 0`` (1: the acceleration returns to zero after a step).
    nominal : int, optional
        Index of the nominal; default :func:`choose_nominal`.
    weight_order : int, optional
        Order of the weight (the thesis uses 5).
    omega : array_like, optional
        Frequency grid [rad/s]; default 200 points from ``0.01`` to the Nyquist frequency / 10.
    **tfest_kwargs
        Passed to :func:`~lambda_model.identification.ctfit.tfest` (input held by default).

    Returns
    -------
    AccelerationModel
        Family, nominal, weight and the relative errors it covers.
    """
    steps = list(steps)
    if len(steps) < 2:
        raise ValueError("an uncertain family needs at least two load steps")
    family = [
        tfest(
            s.delta_M_req, s.dN_e_dt, s.dt, n_poles, n_zeros, zeros_at_origin=zeros_at_origin, **tfest_kwargs
        )
        for s in steps
    ]
    if omega is None:
        omega = np.logspace(-2, np.log10(np.pi / steps[0].dt / 10), 200)
    omega = np.asarray(omega, dtype=float)
    systems = [g.tf() for g in family]
    k = choose_nominal(systems, omega) if nominal is None else int(nominal)
    weight = uncertainty_cover(systems, systems[k], weight_order, omega)
    return AccelerationModel(
        family=family,
        nominal_index=k,
        weight=weight,
        omega=omega,
        rel_errors=relative_errors(systems, systems[k], omega),
        step_Nm=np.array([s.step_Nm for s in steps]),
    )


def uncertain_step_responses(model: AccelerationModel, t, deltas=(-1.0, -0.5, 0.0, 0.5, 1.0)) -> np.ndarray:
    """Unit-step responses of ``G_nom (1 + W delta)`` for real ``delta`` in [-1, 1] (Fig. 3.12).

    Parameters
    ----------
    model : AccelerationModel
        Uncertain model.
    t : array_like
        Times [s].
    deltas : sequence of float, optional
        Values of the (real, constant) perturbation.

    Returns
    -------
    ndarray
        Responses, one row per ``delta``.
    """
    import control

    t = np.asarray(t, dtype=float)
    g0 = model.nominal
    rows = []
    for d in deltas:
        g = control.minreal(g0 * (1 + d * model.weight), verbose=False)
        rows.append(control.step_response(g, t).outputs.reshape(-1))
    return np.array(rows)
