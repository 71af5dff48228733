"""Excitation segments of a log: from SIDS/SIDD/mode records, or from the signal's shape.

Order of evidence: an explicit time range from the user wins; then the ArduPilot
system-identification records (each run of ``SIDD`` samples, with the band from the
``SIDS`` setup before it); then SYSTEMID mode intervals (mode 25); and with none of those,
the input's shape — windows whose short-time RMS stands clearly above the record's quiet
level (a burst), or a sweep filling the record (its zero-crossing rate changes). Steady
activity, such as a control loop working against turbulence in a hover with no
excitation, gives no segment (and so a "no excitation" diagnosis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcs.ident.errors import NoExcitationError, RecordTooShortError

__all__ = ["Segment", "SYSTEMID_MODE", "segments_from_events", "segments_from_signal", "find_segments",
           "parse_range", "parse_ranges"]

SYSTEMID_MODE = 25  # ArduPilot copter/heli SYSTEMID
_SIDD_GAP = 0.5  # s without SIDD samples ends a run


@dataclass(frozen=True)
class Segment:
    """A span of the log holding one excitation.

    Attributes
    ----------
    t0, t1 : float
        s on the log clock.
    source : str
        ``"user"``, ``"sidd"``, ``"mode"`` or ``"signal"``.
    band : tuple of float or None
        Excited band (rad/s) when the log says (SIDS start/stop frequencies).
    axis : int or None
        SID_AXIS of a SIDS setup.
    """

    t0: float
    t1: float
    source: str
    band: tuple | None = None
    axis: int | None = None

    @property
    def duration(self) -> float:
        """Length (s)."""
        return self.t1 - self.t0


def parse_range(text: str, what: str = "segment") -> tuple:
    """``"T0:T1"`` → (T0, T1) floats, T1 > T0.

    Raises
    ------
    ValueError
        with a one-line message naming ``what``.
    """
    try:
        a, b = (float(x) for x in str(text).split(":"))
    except ValueError:
        raise ValueError(f"{what} must look like START:STOP (two numbers), got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and b > a):
        raise ValueError(f"{what} {text!r}: STOP must be greater than START")
    return a, b


def segments_from_events(table) -> list:
    """Segments from SIDD runs (band from SIDS), else SYSTEMID mode intervals."""
    out = []
    sids = [e for e in table.events if e.kind == "sids"]
    sidd_name = next((n for n in ("SIDD.Targ", "SIDD.Time", "SIDD.F") if n in table), None)
    if sidd_name is not None:
        t = table[sidd_name].time
        if t.size >= 2:
            breaks = np.flatnonzero(np.diff(t) > _SIDD_GAP)
            starts = np.r_[0, breaks + 1]
            ends = np.r_[breaks, t.size - 1]
            for i0, i1 in zip(starts, ends):
                t0, t1 = float(t[i0]), float(t[i1])
                setup = [e for e in sids if e.time <= t0 + 1e-6]
                band = axis = None
                if setup:
                    d = setup[-1].data
                    if d.get("FSt") and d.get("FSp"):
                        band = (2 * math.pi * float(d["FSt"]), 2 * math.pi * float(d["FSp"]))
                    axis = int(d["Ax"]) if d.get("Ax") is not None else None
                if t1 > t0:
                    out.append(Segment(t0, t1, "sidd", band, axis))
    if out:
        return out
    modes = [e for e in table.events if e.kind == "mode"]
    end = max(float(s.time[-1]) for s in table.series.values()) if table.series else 0.0
    for k, e in enumerate(modes):
        if e.data.get("mode") == SYSTEMID_MODE:
            t1 = modes[k + 1].time if k + 1 < len(modes) else end
            if t1 > e.time:
                out.append(Segment(float(e.time), float(t1), "mode"))
    return out


def segments_from_signal(time, values, *, window: float = 2.0, threshold: float = 4.0,
                         min_duration: float = 3.0, sweep_ratio: float = 2.0) -> list:
    """Bursts of input activity found from the signal alone.

    The short-time RMS (``window`` s, after removing a running mean, i.e. the trim) is
    compared with the record's quiet level (its 20th percentile); runs above
    ``threshold`` × quiet for at least ``min_duration`` s are segments. When no burst
    stands out, the record is one segment only if it is a sweep filling the record: its
    zero-crossing rate changes by ``sweep_ratio`` or more between the first and the last
    third, and its RMS stands ``threshold`` × above the sample-to-sample noise
    ``std(Δ²x)/√6``. Steady activity — a control loop working against turbulence — is
    not an excitation.

    Returns
    -------
    list of Segment
    """
    t = np.asarray(time, float)
    x = np.asarray(values, float)
    if t.size < 16:
        raise RecordTooShortError(f"{t.size} samples are too few to look for excitation")
    dt = float(np.median(np.diff(t)))
    n = max(3, int(round(window / dt)))
    kernel = np.ones(n) / n
    base = np.convolve(x, kernel, mode="same")
    rms = np.sqrt(np.convolve((x - base) ** 2, kernel, mode="same"))
    floor = 1e-9 * max(1.0, float(np.max(np.abs(x))))
    level = max(threshold * float(np.percentile(rms, 20)), floor)
    active = rms > level
    if active.any():
        edges = np.diff(np.r_[0, active.astype(int), 0])
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        found = [Segment(float(t[a]), float(t[b]), "signal") for a, b in zip(starts, stops)
                 if t[b] - t[a] >= min_duration]
        if found:
            return found
    # No burst: a sweep that fills the record, or nothing.
    noise = float(np.std(np.diff(x, 2))) / np.sqrt(6.0)
    if t[-1] - t[0] < min_duration or float(np.median(rms)) <= max(threshold * noise, floor):
        return []
    detrended = x - base
    crossings = np.flatnonzero(np.diff(np.signbit(detrended).astype(int)) != 0)
    third = t.size // 3
    first = np.count_nonzero(crossings < third)
    last = np.count_nonzero(crossings >= t.size - third)
    lo, hi = min(first, last), max(first, last)
    if lo > 0 and hi >= sweep_ratio * lo:
        return [Segment(float(t[0]), float(t[-1]), "signal")]
    return []


def parse_ranges(text: str, what: str = "segment") -> tuple:
    """``"T0:T1[,T2:T3...]"`` → ((T0, T1), (T2, T3), ...), each as `parse_range`.

    Raises
    ------
    ValueError
        with a one-line message naming ``what``.
    """
    parts = [p for p in str(text).split(",") if p.strip()]
    if not parts:
        raise ValueError(f"{what} must look like START:STOP[,START:STOP...], got {text!r}")
    return tuple(parse_range(p, what) for p in parts)


def _user_segments(table, ranges) -> list:
    """One `Segment` per user range; a range that holds one SIDD run inherits its band and axis."""
    if len(ranges) == 2 and all(isinstance(v, (int, float, np.floating)) for v in ranges):
        ranges = (ranges,)
    events = segments_from_events(table)
    out = []
    for t0, t1 in ranges:
        t0, t1 = float(t0), float(t1)
        inside = [s for s in events if s.source == "sidd" and s.t0 >= t0 - 1e-6 and s.t1 <= t1 + 1e-6]
        band = inside[0].band if len(inside) == 1 else None
        axis = inside[0].axis if len(inside) == 1 else None
        out.append(Segment(t0, t1, "user", band, axis))
    return out


def find_segments(table, input_name: str, *, user_range=None) -> list:
    """Excitation segments for ``input_name`` (see the module docstring for the order).

    ``user_range`` is one ``(t0, t1)`` pair or a sequence of them; a range that holds
    exactly one SIDD run takes that run's band (SIDS) and axis.

    Raises
    ------
    NoExcitationError
        if no segment is found (and none was given).
    """
    if user_range is not None:
        return _user_segments(table, user_range)
    found = segments_from_events(table)
    if found:
        return found
    s = table[input_name]
    found = segments_from_signal(s.time, s.values)
    if not found:
        raise NoExcitationError(f"no excitation found in {input_name!r}: no SIDD/SIDS or SYSTEMID records and "
                                "no burst of input activity; give --segment T0:T1")
    return found
