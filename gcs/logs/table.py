"""The one time-series table every log reader produces.

A `LogTable` maps a signal name to a `Series` — its own time stamps (s, on the log's
clock), values and unit. Names are ``MESSAGE.Field`` (``RATE.R``, ``SIDD.Targ``,
``ATTITUDE.roll``), with ``MESSAGE[i].Field`` for instance i > 0 of a multi-instance
message (a second IMU). Units are SI after reading: readers convert degrees, centi-units
and milli-units they recognise (`to_si`) and keep anything else as logged (PWM ``us``,
``degE7``). Signals sampled at different rates keep their own time stamps;
`LogTable.resample` puts a chosen set on one uniform grid (linear interpolation over the
span all of them cover) and refuses spans that hold time jumps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gcs.ident.errors import BadSamplesError, MissingFieldError, RecordTooShortError

__all__ = ["Series", "LogEvent", "LogTable", "UniformRecord", "to_si"]

# Logged unit → (SI unit, factor). Everything else is kept as logged.
_SI = {
    "deg": ("rad", math.pi / 180), "degrees": ("rad", math.pi / 180), "cdeg": ("rad", math.pi / 18000),
    "deg/s": ("rad/s", math.pi / 180), "degheading": ("rad", math.pi / 180), "cdeg/s": ("rad/s", math.pi / 18000),
    "deg/s/s": ("rad/s^2", math.pi / 180), "cm": ("m", 0.01), "mm": ("m", 0.001), "cm/s": ("m/s", 0.01),
    "mm/s": ("m/s", 0.001), "cm/s/s": ("m/s^2", 0.01), "ms": ("s", 0.001), "mG": ("G", 0.001), "mV": ("V", 0.001),
    "cV": ("V", 0.01), "mA": ("A", 0.001), "cA": ("A", 0.01), "hPa": ("Pa", 100.0), "mbar": ("Pa", 100.0),
    "kPa": ("Pa", 1000.0), "mrad/s": ("rad/s", 0.001), "mrad": ("rad", 0.001), "cm^2": ("m^2", 1e-4),
    "mG/s": ("G/s", 0.001), "degC": ("degC", 1.0), "cdegC": ("degC", 0.01),
}


def to_si(values, unit: str):
    """Convert ``values`` logged in ``unit`` to SI where the unit is recognised.

    Returns
    -------
    values : ndarray
    unit : str
    """
    key = (unit or "").strip()
    if key in _SI:
        si, factor = _SI[key]
        return np.asarray(values, dtype=float) * factor, si
    return np.asarray(values, dtype=float), key


@dataclass(frozen=True)
class Series:
    """One signal.

    Attributes
    ----------
    time : ndarray
        Time stamps (s), non-decreasing.
    values : ndarray
        Samples (float).
    unit : str
    """

    time: np.ndarray
    values: np.ndarray
    unit: str = ""

    def __post_init__(self):
        if np.shape(self.time) != np.shape(self.values):
            raise ValueError(f"time and values differ in shape: {np.shape(self.time)} vs {np.shape(self.values)}")


@dataclass(frozen=True)
class LogEvent:
    """A discrete record: a mode change, an excitation setup (SIDS), a message.

    Attributes
    ----------
    time : float
        s on the log clock.
    kind : str
        ``"mode"``, ``"sids"``, ``"text"``...
    data : dict
        Its fields (e.g. ``{"mode": 25}`` or the SIDS fields in SI units).
    """

    time: float
    kind: str
    data: dict


@dataclass(frozen=True)
class UniformRecord:
    """Signals on one uniform time grid.

    Attributes
    ----------
    time : ndarray (n,)
    values : ndarray (n, k)
    names : tuple of str
    units : tuple of str
    dt : float
    """

    time: np.ndarray
    values: np.ndarray
    names: tuple
    units: tuple
    dt: float

    def column(self, name: str) -> np.ndarray:
        """One column by name."""
        return self.values[:, self.names.index(name)]


@dataclass
class LogTable:
    """Signals of one log, each on its own clock samples.

    Attributes
    ----------
    series : dict
        name → `Series`.
    events : list of LogEvent
    source : str
        File the table was read from.
    format : str
        ``"dataflash"``, ``"tlog"``, ``"ulog"``, ``"csv"``.
    """

    series: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    source: str = ""
    format: str = ""

    def names(self) -> list:
        """Signal names, sorted."""
        return sorted(self.series)

    def __contains__(self, name) -> bool:
        return name in self.series

    def __getitem__(self, name) -> Series:
        try:
            return self.series[name]
        except KeyError:
            raise MissingFieldError(name, self.series.keys()) from None

    def unit(self, name: str) -> str:
        """Unit of a signal."""
        return self[name].unit

    def span(self, names=None) -> tuple:
        """``(t0, t1)`` covered by every named signal (all signals if None)."""
        names = list(self.series) if names is None else list(names)
        if not names:
            raise MissingFieldError("(any signal)", ())
        t0 = max(float(self[n].time[0]) for n in names)
        t1 = min(float(self[n].time[-1]) for n in names)
        return t0, t1

    def shift(self, offset: float, names=None) -> "LogTable":
        """A copy with ``offset`` seconds added to the named signals' clocks (clock alignment)."""
        names = set(self.series) if names is None else set(names)
        out = {n: Series(s.time + offset, s.values, s.unit) if n in names else s for n, s in self.series.items()}
        return LogTable(out, list(self.events), self.source, self.format)

    def resample(self, names, rate_hz: float | None = None, t0: float | None = None, t1: float | None = None,
                 max_gap_factor: float = 3.0) -> UniformRecord:
        """The named signals on one uniform grid.

        Parameters
        ----------
        names : sequence of str
        rate_hz : float, optional
            Grid rate; default the fastest signal's median rate.
        t0, t1 : float, optional
            Span (s); default the span every signal covers.
        max_gap_factor : float
            A step in a signal longer than this many of its median intervals inside the span
            is a time jump (dropped samples, a reset clock).

        Returns
        -------
        UniformRecord

        Raises
        ------
        MissingFieldError
            for an unknown name.
        BadSamplesError
            for NaNs, backward time or a time jump inside the span.
        RecordTooShortError
            for an empty span.
        """
        names = list(names)
        series = [self[n] for n in names]
        lo, hi = self.span(names)
        lo = lo if t0 is None else max(lo, float(t0))
        hi = hi if t1 is None else min(hi, float(t1))
        if not hi > lo:
            raise RecordTooShortError(f"signals {', '.join(names)} share no time span in the requested range")
        dts = []
        for n, s in zip(names, series):
            inside = (s.time >= lo) & (s.time <= hi)
            t, v = s.time[inside], s.values[inside]
            if t.size < 4:
                raise RecordTooShortError(f"{n} has only {t.size} samples in {lo:.3f}…{hi:.3f} s")
            steps = np.diff(t)
            if np.any(steps < 0):
                raise BadSamplesError(f"{n}: time goes backwards at t = {t[np.argmax(steps < 0)]:.3f} s")
            med = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
            big = steps > max_gap_factor * med
            if big.any():
                k = int(np.argmax(big))
                raise BadSamplesError(f"{n}: time jump of {steps[k]:.3f} s at t = {t[k]:.3f} s "
                                      f"(median interval {med:.4f} s); choose a segment without it")
            bad = ~np.isfinite(v)
            if bad.any():
                raise BadSamplesError(f"{n}: {int(bad.sum())} NaN samples, the first at t = {t[np.argmax(bad)]:.3f} s")
            dts.append(med)
        dt = 1.0 / rate_hz if rate_hz else min(d for d in dts if d > 0)
        grid = lo + np.arange(int(math.floor((hi - lo) / dt + 1e-9)) + 1) * dt
        values = np.column_stack([np.interp(grid, s.time, s.values) for s in series])
        return UniformRecord(grid, values, tuple(names), tuple(s.unit for s in series), float(dt))
