"""Run a load profile in time: start, pause, resume, abort (pure state machine, no ROS).

States: ``idle`` (no set-point), ``running``, ``paused`` (profile time frozen, set-point held),
``finished`` (last value held), ``aborted`` (set-point ramps to ``abort_torque`` at
``abort_rate`` and stays there).  Times are whatever clock the caller uses (wall or simulation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from waterbrake_bridge.limits import BrakeLimits
from waterbrake_bridge.profile import Profile, evaluate

__all__ = ["IDLE", "RUNNING", "PAUSED", "FINISHED", "ABORTED", "RunnerOutput", "ProfileRunner"]

IDLE, RUNNING, PAUSED, FINISHED, ABORTED = "idle", "running", "paused", "finished", "aborted"


@dataclass(frozen=True)
class RunnerOutput:
    """What the bridge publishes at one instant (torque None: publish nothing)."""

    state: str
    torque: float | None
    speed: float
    t: float
    segment: int
    phase: str
    progress: float
    clamped: bool = False
    error: str = ""

    def as_dict(self, profile_name: str = "") -> dict:
        """Return a JSON-ready dict (progress in percent)."""
        return {
            "state": self.state,
            "profile": profile_name,
            "phase": self.phase,
            "segment": self.segment,
            "progress_pct": round(100.0 * self.progress, 2),
            "t": round(self.t, 3),
            "torque_setpoint": None if self.torque is None else round(self.torque, 3),
            "finished": self.state == FINISHED,
            "clamped": self.clamped,
            "error": self.error,
        }


class ProfileRunner:
    """Play a :class:`~waterbrake_bridge.profile.Profile` against a clock.

    Parameters
    ----------
    profile : Profile
    abort_torque : float
        Set-point reached after an abort [N*m].
    abort_rate : float
        Slope of the abort ramp [N*m/s] (> 0).
    limits : BrakeLimits, optional
    """

    def __init__(
        self,
        profile: Profile,
        abort_torque: float = 0.0,
        abort_rate: float = 100.0,
        limits: BrakeLimits | None = None,
    ):
        if not abort_rate > 0:
            raise ValueError("abort_rate must be > 0")
        self.profile = profile
        self.abort_torque = float(abort_torque)
        self.abort_rate = float(abort_rate)
        self.limits = limits or BrakeLimits()
        self.state = IDLE
        self._t_start = 0.0  # clock time at which profile time was 0 (pauses shift it)
        self._t_paused = 0.0
        self._last = None  # last RunnerOutput with a torque
        self._abort_from = (0.0, 0.0)  # (clock time, torque)

    def profile_time(self, now: float) -> float:
        """Return the profile time [s] at clock time ``now``."""
        if self.state == IDLE:
            return 0.0
        if self.state in (PAUSED, ABORTED):
            return self._t_paused - self._t_start
        return now - self._t_start

    def start(self, now: float) -> tuple[bool, str]:
        """Start from the beginning (idle, finished, aborted) or resume (paused).

        Returns
        -------
        (bool, str)
            Success and a message for the Trigger response.
        """
        if self.state == RUNNING:
            return False, "already running"
        if self.state == PAUSED:
            self._t_start += now - self._t_paused
            self.state = RUNNING
            return True, f"resumed at t = {self.profile_time(now):.2f} s"
        self._t_start = now
        self.state = RUNNING
        return True, f"started {self.profile.name} ({self.profile.duration:.1f} s)"

    def pause(self, now: float) -> tuple[bool, str]:
        """Freeze profile time and hold the set-point."""
        if self.state != RUNNING:
            return False, f"cannot pause while {self.state}"
        self._t_paused = now
        self.state = PAUSED
        return True, f"paused at t = {self.profile_time(now):.2f} s"

    def abort(self, now: float) -> tuple[bool, str]:
        """Leave the profile; ramp the set-point to ``abort_torque``."""
        if self.state not in (RUNNING, PAUSED):
            return False, f"nothing to abort while {self.state}"
        if self.state == RUNNING:
            self._t_paused = now
        last = (
            self._last.torque
            if self._last is not None and self._last.torque is not None
            else self.abort_torque
        )
        self._abort_from = (now, last)
        self.state = ABORTED
        return True, f"aborted at t = {self.profile_time(now):.2f} s; ramping to {self.abort_torque:g} N*m"

    def step(self, now: float, omega: float | None = None) -> RunnerOutput:
        """Return the set-point at clock time ``now`` (measured engine speed ``omega`` [rad/s]).

        In a propeller segment without a finite ``omega`` the last set-point is held and
        ``error`` says why.
        """
        t = self.profile_time(now)
        if self.state == IDLE:
            return RunnerOutput(IDLE, None, math.nan, 0.0, 0, "", 0.0)
        if self.state == ABORTED:
            t0, m0 = self._abort_from
            d = self.abort_torque - m0
            step = min(abs(d), self.abort_rate * max(now - t0, 0.0))
            torque = m0 + math.copysign(step, d)
            last = self._last
            return RunnerOutput(
                ABORTED,
                torque,
                math.nan,
                t,
                last.segment if last else 0,
                "aborted",
                last.progress if last else 0.0,
            )
        if self.state == RUNNING and t >= self.profile.duration:
            self.state = FINISHED
        if self.state == FINISHED:
            t = self.profile.duration
        try:
            s = evaluate(self.profile, t, omega, self.limits)
        except ValueError as exc:  # propeller law without a measured speed: hold
            last = self._last
            return RunnerOutput(
                self.state,
                last.torque if last else None,
                last.speed if last else math.nan,
                t,
                self.profile.segment_at(t),
                last.phase if last else "",
                min(max(t / self.profile.duration, 0.0), 1.0),
                error=str(exc),
            )
        out = RunnerOutput(self.state, s.torque, s.speed, t, s.segment, s.phase, s.progress, s.clamped)
        self._last = out
        return out
