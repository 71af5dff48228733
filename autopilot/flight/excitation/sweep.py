"""The thesis's linear frequency sweep: u(t) = a·sin(π(f0 + f(t))·t), f rising linearly.

With f(τ) = f0 + (f1 − f0)·τ/D the phase π(f0 + f(τ))τ = 2π f0 τ + π (f1 − f0) τ²/D
has the instantaneous frequency f(τ): a linear chirp from f0 to f1 over D seconds.
As in the thesis, the sweep begins with long periods: a dwell of two cycles at f0
(T_c = 2/f0, as ArduPilot's chirp), phased to end at a zero crossing, then the
linear sweep over D = T_rec − T_c. The same raised-cosine fades as the chirp keep
the start and end smooth.
"""

from __future__ import annotations

import math

from autopilot.flight.excitation.chirp import SweptSine

__all__ = ["LinearSweep"]


class LinearSweep(SweptSine):
    """Linear sine sweep with dwell and fades.

    Parameters
    ----------
    magnitude : float
        Amplitude a (axis units).
    f_start, f_stop : float
        f0 and f1 (Hz), positive.
    record : float
        Record length T_rec (s), dwell included.
    fade_in, fade_out : float
        Raised-cosine fade times (s).
    const_freq : float, optional
        Dwell at f0 (s); default two cycles, ``2 / f_start``.

    Examples
    --------
    >>> s = LinearSweep(1.0, 0.2, 2.0, 60.0, 5.0, 2.0)
    >>> round(s.frequency(s.const_freq + 0.5 * (60.0 - s.const_freq)), 6)
    1.1
    """

    def _swept_phase(self, tau: float) -> float:
        return math.pi * (self.f_start + self._swept_frequency(tau)) * tau

    def _swept_frequency(self, tau: float) -> float:
        return self.f_start + (self.f_stop - self.f_start) * tau / (self.record - self.const_freq)
