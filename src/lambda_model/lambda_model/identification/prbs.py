"""Pseudo-random binary excitation signals (thesis Sec. 3.7.1).

A maximal-length PRBS of register length ``n`` has period ``2**n - 1`` clock
intervals, a crest factor (3.26) of one about its offset and a line spectrum with
lines ``1/(P*T_c)`` apart under a ``sinc**2(f*T_c)`` envelope.  The band it
excites usefully is taken from the first line to the -3 dB point of the envelope,
``0.443/T_c``.

Examples
--------
>>> from lambda_model.identification.prbs import prbs
>>> sig = prbs(register_length=7, clock_period_s=0.1, amplitude=0.02, offset=0.04, dt=0.01)
>>> round(sig.crest_factor, 6)
1.0
>>> round(sig.period_s, 9)
12.7
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import max_len_seq

__all__ = ["PRBSSignal", "crest_factor", "prbs", "prbs_sequence"]

#: Frequency (times 1/T_c) where the sinc**2 envelope of a PRBS spectrum has dropped by 3 dB.
_F3DB = 0.4429


@dataclass(frozen=True)
class PRBSSignal:
    """A sampled PRBS and its design figures.

    Attributes
    ----------
    t : ndarray
        Sample times [s], starting at 0.
    u : ndarray
        Signal samples, ``offset +/- amplitude`` (unit of the actuator, e.g. V).
    register_length : int
        Shift-register length ``n``.
    clock_period_s : float
        Clock period ``T_c`` [s]: the shortest time the signal stays at one level.
    amplitude, offset : float
        Level half-difference and mid level.
    seed : int
        Seed that chose the (non-zero) initial register state.
    period_s : float
        Period ``(2**n - 1) * T_c`` [s].
    crest_factor : float
        Crest factor (3.26) of ``u - offset``; 1 for a binary signal.
    band_hz : tuple of float
        Excited band ``(1/period_s, 0.443/T_c)`` [Hz].
    """

    t: np.ndarray
    u: np.ndarray
    register_length: int
    clock_period_s: float
    amplitude: float
    offset: float
    seed: int
    period_s: float
    crest_factor: float
    band_hz: tuple[float, float]

    @property
    def band_rad_s(self) -> tuple[float, float]:
        """Excited band in rad/s."""
        return (2 * np.pi * self.band_hz[0], 2 * np.pi * self.band_hz[1])


def crest_factor(u) -> float:
    """Crest factor of a signal, Eq. (3.26).

    Parameters
    ----------
    u : array_like
        Signal samples (remove the offset first if it is not part of the excitation).

    Returns
    -------
    float
        ``sqrt(max u**2 / mean u**2)``; at least 1. ``inf`` for an all-zero signal.
    """
    u = np.asarray(u, dtype=float)
    ms = float(np.mean(u**2))
    if ms == 0.0:
        return float("inf")
    return float(np.sqrt(np.max(u**2) / ms))


def prbs_sequence(register_length: int, seed: int = 1) -> np.ndarray:
    """One period of a maximal-length binary sequence with values +/-1.

    Parameters
    ----------
    register_length : int
        Shift-register length ``n`` (2 ... 32); period ``2**n - 1``.
    seed : int, optional
        Seeds the random, non-zero initial register state (reproducible).

    Returns
    -------
    ndarray
        ``2**n - 1`` values in {-1, +1}.
    """
    n = int(register_length)
    if not 2 <= n <= 32:
        raise ValueError(f"register_length must be in 2..32, got {register_length}")
    rng = np.random.default_rng(seed)
    state = rng.integers(0, 2, n)
    if not state.any():
        state[0] = 1
    seq, _ = max_len_seq(n, state=state)
    return 2.0 * seq.astype(float) - 1.0


def prbs(
    register_length: int,
    clock_period_s: float,
    amplitude: float,
    offset: float = 0.0,
    seed: int = 1,
    *,
    dt: float | None = None,
    duration_s: float | None = None,
) -> PRBSSignal:
    """Generate a sampled PRBS for an identification experiment (Sec. 3.7.1).

    Parameters
    ----------
    register_length : int
        Shift-register length ``n``; the period is ``(2**n - 1)`` clock intervals.
    clock_period_s : float
        Clock period ``T_c`` [s]; choose ``0.443/T_c`` above the highest frequency of interest.
    amplitude : float
        Half the distance between the two levels (> 0).
    offset : float, optional
        Mid level (operating point of the actuator).
    seed : int, optional
        Seed of the initial register state.
    dt : float, optional
        Sample period [s]; defaults to ``clock_period_s``. ``clock_period_s / dt`` must be an integer.
    duration_s : float, optional
        Length of the signal [s]; defaults to one period. Longer signals repeat the sequence.

    Returns
    -------
    PRBSSignal
        Samples and design figures (crest factor, period, excited band).
    """
    if not (clock_period_s > 0 and np.isfinite(clock_period_s)):
        raise ValueError(f"clock_period_s must be positive and finite, got {clock_period_s}")
    if not (amplitude > 0 and np.isfinite(amplitude)):
        raise ValueError(f"amplitude must be positive and finite, got {amplitude}")
    dt = float(clock_period_s if dt is None else dt)
    ratio = clock_period_s / dt
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise ValueError(f"clock_period_s/dt must be a positive integer, got {ratio}")
    seq = prbs_sequence(register_length, seed)
    period_s = len(seq) * float(clock_period_s)
    duration_s = period_s if duration_s is None else float(duration_s)
    n_samples = int(round(duration_s / dt))
    if n_samples < 1:
        raise ValueError(f"duration_s must cover at least one sample, got {duration_s}")
    levels = np.repeat(seq, k)
    idx = np.arange(n_samples) % len(levels)
    dev = amplitude * levels[idx]
    return PRBSSignal(
        t=np.arange(n_samples) * dt,
        u=offset + dev,
        register_length=int(register_length),
        clock_period_s=float(clock_period_s),
        amplitude=float(amplitude),
        offset=float(offset),
        seed=int(seed),
        period_s=period_s,
        crest_factor=crest_factor(dev),
        band_hz=(1.0 / period_s, _F3DB / float(clock_period_s)),
    )
