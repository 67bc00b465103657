"""Load profiles of the water brake and their evaluation: set-point as a function of time (and speed).

A :class:`Profile` is a sequence of :class:`Segment` objects laid end to end in time:

``step``
    constant torque for a dwell time;
``ramp``
    torque linear from one value to another over a duration;
``propeller``
    the propeller law M = C_p * omega**2 (thesis Sec. 5.9, C_p = 0.01467 N*m/(rad/s)**2 in
    Table 5.3) with omega the measured engine speed;
``trace``
    replay of a recorded torque trace (time, torque) with linear or zero-order-hold interpolation.

Each segment may carry an engine speed set-point (constant, or linear from/to over the segment),
used for validation and, optionally, published for the speed governor.

:func:`evaluate` and :func:`setpoint` are pure: a simulation drives the plant from the same
profile as the node, without ROS.

Examples
--------
>>> from waterbrake_bridge.profile import Profile, Segment, setpoint
>>> p = Profile("demo", (Segment("step", 0.0, 10.0, 300.0, 300.0), Segment("step", 10.0, 5.0, 400.0, 400.0)))
>>> setpoint(p, 9.99), setpoint(p, 10.0), p.duration
(300.0, 400.0, 15.0)
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from waterbrake_bridge.limits import BrakeLimits

__all__ = ["SEGMENT_KINDS", "C_P_THESIS", "Segment", "Profile", "Sample", "evaluate", "setpoint"]

SEGMENT_KINDS = ("step", "ramp", "propeller", "trace")

#: Propeller constant of thesis Table 5.3 [N*m/(rad/s)^2] (193 N*m at 1100 rpm ... 577 N*m at 1900 rpm).
C_P_THESIS = 0.01467


@dataclass(frozen=True)
class Segment:
    """One piece of a load profile.

    Parameters
    ----------
    kind : str
        ``step``, ``ramp``, ``propeller`` or ``trace``.
    t0 : float
        Start time within the profile [s].
    duration : float
        Length [s], > 0.
    torque_from, torque_to : float
        Torque at the start and end [N*m] (equal for ``step``; unused for ``propeller``).
    C_p : float
        Propeller constant [N*m/(rad/s)^2] (``propeller`` only).
    times, torques : tuple of float
        Trace points, time relative to the segment start [s] and torque [N*m] (``trace`` only).
    interpolation : str
        ``linear`` or ``previous`` (zero-order hold) for traces.
    speed_from, speed_to : float
        Engine speed set-point at the start and end [rad/s]; NaN if the profile gives none.
    phase : str
        Label reported with the progress.
    line : int
        Line of the segment in its source file (0 if built in code).
    """

    kind: str
    t0: float
    duration: float
    torque_from: float = math.nan
    torque_to: float = math.nan
    C_p: float = math.nan
    times: tuple = ()
    torques: tuple = ()
    interpolation: str = "linear"
    speed_from: float = math.nan
    speed_to: float = math.nan
    phase: str = ""
    line: int = 0

    def __post_init__(self):
        if self.kind not in SEGMENT_KINDS:
            raise ValueError(f"segment kind {self.kind!r} unknown; known: {SEGMENT_KINDS}")
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise ValueError(f"segment duration must be > 0, got {self.duration!r}")

    @property
    def t1(self) -> float:
        """End time within the profile [s]."""
        return self.t0 + self.duration

    def speed(self, tau: float) -> float:
        """Return the speed set-point [rad/s] at ``tau`` seconds into the segment (NaN if none)."""
        if math.isnan(self.speed_from):
            return math.nan
        x = min(max(tau / self.duration, 0.0), 1.0)
        return self.speed_from + (self.speed_to - self.speed_from) * x

    def torque(self, tau: float, omega: float | None = None) -> float:
        """Return the torque [N*m] at ``tau`` seconds into the segment.

        Parameters
        ----------
        tau : float
            Time since the segment start [s] (clipped to [0, duration]).
        omega : float, optional
            Measured engine speed [rad/s]; required by ``propeller`` segments.
        """
        tau = min(max(tau, 0.0), self.duration)
        if self.kind == "step":
            return self.torque_from
        if self.kind == "ramp":
            return self.torque_from + (self.torque_to - self.torque_from) * tau / self.duration
        if self.kind == "propeller":
            if omega is None or not math.isfinite(omega):
                raise ValueError("propeller segment needs the measured engine speed omega [rad/s]")
            return self.C_p * omega * omega
        if self.interpolation == "previous":
            i = bisect.bisect_right(self.times, tau) - 1
            return float(self.torques[max(i, 0)])
        return float(np.interp(tau, self.times, self.torques))


@dataclass(frozen=True)
class Profile:
    """A load profile: segments end to end, starting at t = 0.

    Parameters
    ----------
    name : str
    segments : tuple of Segment
        Contiguous: each starts where the previous one ends.
    source : str
        File the profile was read from.
    description : str
    """

    name: str
    segments: tuple
    source: str = ""
    description: str = ""
    _starts: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        if not self.segments:
            raise ValueError("a profile needs at least one segment")
        t = 0.0
        for s in self.segments:
            if abs(s.t0 - t) > 1e-9:
                raise ValueError(f"segment at line {s.line} starts at {s.t0} s, expected {t} s")
            t = s.t1
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "_starts", tuple(s.t0 for s in self.segments))

    @property
    def duration(self) -> float:
        """Total length [s]."""
        return self.segments[-1].t1

    @property
    def needs_speed(self) -> bool:
        """True if a segment follows the propeller law (needs the measured engine speed)."""
        return any(s.kind == "propeller" for s in self.segments)

    def segment_at(self, t: float) -> int:
        """Return the index of the segment active at profile time ``t`` [s]."""
        i = bisect.bisect_right(self._starts, t) - 1
        return min(max(i, 0), len(self.segments) - 1)


@dataclass(frozen=True)
class Sample:
    """The profile at one instant.

    Attributes
    ----------
    t : float
        Profile time [s].
    torque : float
        Brake torque set-point [N*m], within the brake's envelope at the measured speed.
    speed : float
        Engine speed set-point [rad/s] (NaN if the profile gives none).
    segment : int
        Index of the active segment.
    phase : str
        Its label.
    progress : float
        Fraction of the profile done, 0..1.
    finished : bool
        True once ``t`` reached the profile's end (the last value is held).
    clamped : bool
        True if the raw profile value was outside the brake's envelope and was clamped.
    """

    t: float
    torque: float
    speed: float
    segment: int
    phase: str
    progress: float
    finished: bool
    clamped: bool = False


def evaluate(
    profile: Profile, t: float, omega: float | None = None, limits: BrakeLimits | None = None
) -> Sample:
    """Evaluate a load profile at profile time ``t``.

    Parameters
    ----------
    profile : Profile
    t : float
        Time since the profile's start [s]; before 0 the first value, after the end the last.
    omega : float, optional
        Measured engine speed [rad/s]; needed inside ``propeller`` segments (ValueError
        otherwise) and used to keep the set-point inside the brake's power limit.
    limits : BrakeLimits, optional
        Brake envelope (1200 kW, 4000 rpm by default).

    Returns
    -------
    Sample
    """
    limits = limits or BrakeLimits()
    t = float(t)
    i = profile.segment_at(t)
    seg = profile.segments[i]
    tau = t - seg.t0
    raw = seg.torque(tau, omega)
    hi = limits.max_torque(omega) if omega is not None and math.isfinite(omega) else limits.M_max
    torque = min(max(raw, 0.0), hi)
    duration = profile.duration
    return Sample(
        t=t,
        torque=torque,
        speed=seg.speed(tau),
        segment=i,
        phase=seg.phase or f"{i + 1}: {seg.kind}",
        progress=min(max(t / duration, 0.0), 1.0),
        finished=t >= duration,
        clamped=torque != raw,
    )


def setpoint(profile: Profile, t: float, omega: float | None = None) -> float:
    """Return the brake torque set-point [N*m] of ``profile`` at time ``t`` [s] (and speed ``omega``).

    The pure function for simulations: ``M_req = setpoint(profile, t, N_e)``; see :func:`evaluate`.
    """
    return evaluate(profile, t, omega).torque
