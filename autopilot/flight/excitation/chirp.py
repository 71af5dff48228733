"""ArduPilot's exponential chirp (``libraries/AP_Math/chirp.cpp``), formula for formula.

With ω_min = 2π f_start, ω_max = 2π f_stop and B = ln(ω_max/ω_min), the signal of
record length T_rec with a constant-frequency dwell T_c (ArduPilot uses two cycles
at the start frequency, T_c = 2/f_start) is

* t ≤ 0 or t > T_rec: 0;
* 0 < t ≤ T_c: A·w(t)·sin(ω_min t − ω_min T_c);
* T_c < t ≤ T_rec: A·w(t)·sin[(ω_min (T_rec − T_c)/B)(e^{B (t − T_c)/(T_rec − T_c)} − 1)]
  (a plain sine A·w·sin(ω_min t) when f_start = f_stop),

where the raised-cosine window w rises over T_fade_in from 0 and falls over the
last T_fade_out of the record to 0. The instantaneous frequency of the sweep is
ω_min·e^{B (t − T_c)/(T_rec − T_c)}. ArduPilot evaluates in single precision; this
evaluates the same expressions in double precision.
"""

from __future__ import annotations

import math

__all__ = ["SweptSine", "Chirp", "raised_cosine_window"]


def raised_cosine_window(t: float, record: float, fade_in: float, fade_out: float) -> float:
    """ArduPilot's chirp window: 0 → 1 over ``fade_in``, 1 → 0 over the last ``fade_out``."""
    if t <= 0.0:
        return 0.0
    if t <= fade_in:
        return 0.5 - 0.5 * math.cos(math.pi * t / fade_in)
    if t <= record - fade_out:
        return 1.0
    if t <= record:
        return 0.5 - 0.5 * math.cos(math.pi * (t - (record - fade_out)) / fade_out + math.pi)
    return 0.0


class SweptSine:
    """A sine swept from ``f_start`` to ``f_stop`` after a dwell, inside raised-cosine fades.

    The part every sweep shares: parameters, the fade window, the dwell of ``const_freq``
    seconds at ``f_start`` phased to end at a zero crossing, and silence outside the
    record. Subclasses give the phase and frequency of the swept part, as functions of
    τ = t − T_c.
    """

    kind = "sweep"

    def __init__(self, magnitude: float, f_start: float, f_stop: float, record: float,
                 fade_in: float, fade_out: float, const_freq: float | None = None):
        if not (f_start > 0.0 and f_stop > 0.0):
            raise ValueError(f"{self.kind} frequencies must be positive")
        self.magnitude = float(magnitude)
        self.f_start = float(f_start)
        self.f_stop = float(f_stop)
        self.record = float(record)
        self.fade_in = float(fade_in)
        self.fade_out = float(fade_out)
        self.const_freq = 2.0 / self.f_start if const_freq is None else float(const_freq)

    @property
    def duration(self) -> float:
        """Length of the signal (s): the record."""
        return self.record

    def window(self, t: float) -> float:
        """The fade window w(t)."""
        return raised_cosine_window(t, self.record, self.fade_in, self.fade_out)

    def sample(self, t: float) -> float:
        """The excitation at signal time ``t`` (s)."""
        if t <= 0.0 or t > self.record:
            return 0.0
        a = self.window(t) * self.magnitude
        if t <= self.const_freq:
            return a * math.sin(2.0 * math.pi * self.f_start * (t - self.const_freq))
        return a * math.sin(self._swept_phase(t - self.const_freq))

    def frequency(self, t: float) -> float:
        """Instantaneous frequency (Hz) at ``t``."""
        if t <= self.const_freq:
            return self.f_start
        if t > self.record:
            return self.f_stop
        return self._swept_frequency(t - self.const_freq)

    def _swept_phase(self, tau: float) -> float:
        raise NotImplementedError

    def _swept_frequency(self, tau: float) -> float:
        raise NotImplementedError


class Chirp(SweptSine):
    """Exponential frequency sweep with dwell and fades, as ``Chirp::update``.

    Parameters
    ----------
    magnitude : float
        Amplitude A, in the unit of the excited axis.
    f_start, f_stop : float
        Start and stop frequency (Hz), both positive.
    record : float
        Record length T_rec (s), dwell included.
    fade_in, fade_out : float
        Raised-cosine fade times (s).
    const_freq : float, optional
        Dwell T_c at ``f_start`` (s); default two cycles, ``2 / f_start``.

    Examples
    --------
    >>> c = Chirp(1.0, 0.5, 5.0, 30.0, 2.0, 1.0)
    >>> c.sample(0.0), round(c.const_freq, 6)
    (0.0, 4.0)
    """

    kind = "chirp"

    def __init__(self, magnitude: float, f_start: float, f_stop: float, record: float,
                 fade_in: float, fade_out: float, const_freq: float | None = None):
        super().__init__(magnitude, f_start, f_stop, record, fade_in, fade_out, const_freq)
        self.w_min = 2.0 * math.pi * self.f_start
        self.w_max = 2.0 * math.pi * self.f_stop
        self.B = math.log(self.w_max / self.w_min)

    def _swept_phase(self, tau: float) -> float:
        if self.w_min == self.w_max:
            return self.w_min * (tau + self.const_freq)
        span = self.record - self.const_freq
        return (self.w_min * span / self.B) * (math.exp(self.B * tau / span) - 1.0)

    def _swept_frequency(self, tau: float) -> float:
        """As ``get_frequency_rads() / 2π``."""
        if self.w_min == self.w_max:
            return self.f_start
        return self.f_start * math.exp(self.B * tau / (self.record - self.const_freq))
