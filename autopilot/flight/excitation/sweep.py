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

from autopilot.flight.excitation.chirp import raised_cosine_window

__all__ = ["LinearSweep"]


class LinearSweep:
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

    def __init__(self, magnitude: float, f_start: float, f_stop: float, record: float,
                 fade_in: float, fade_out: float, const_freq: float | None = None):
        if not (f_start > 0.0 and f_stop > 0.0):
            raise ValueError("sweep frequencies must be positive")
        self.magnitude = float(magnitude)
        self.f_start = float(f_start)
        self.f_stop = float(f_stop)
        self.record = float(record)
        self.fade_in = float(fade_in)
        self.fade_out = float(fade_out)
        self.const_freq = 2.0 / self.f_start if const_freq is None else float(const_freq)

    @property
    def duration(self) -> float:
        return self.record

    def window(self, t: float) -> float:
        return raised_cosine_window(t, self.record, self.fade_in, self.fade_out)

    def sample(self, t: float) -> float:
        """The excitation at signal time ``t`` (s)."""
        if t <= 0.0 or t > self.record:
            return 0.0
        a = self.window(t) * self.magnitude
        if t <= self.const_freq:
            return a * math.sin(2.0 * math.pi * self.f_start * (t - self.const_freq))
        tau = t - self.const_freq
        return a * math.sin(math.pi * (self.f_start + self._f(tau)) * tau)

    def frequency(self, t: float) -> float:
        """Instantaneous frequency (Hz)."""
        if t <= self.const_freq:
            return self.f_start
        if t > self.record:
            return self.f_stop
        return self._f(t - self.const_freq)

    def _f(self, tau: float) -> float:
        return self.f_start + (self.f_stop - self.f_start) * tau / (self.record - self.const_freq)
