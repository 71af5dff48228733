"""Preprocessing of identification records: trim removal, detrending, filtering, decimation.

Rules (helicopter practice, thesis §4.1.3): the trim values are biases, removed from every
channel; slow pilot-trim drift is removed by a linear detrend; inputs and outputs pass
through the *same* zero-phase low-pass filter, so no relative delay is added; decimation
follows the filter. Every function is pure and works on a 2-D array (samples × channels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from gcs.ident.errors import BadSamplesError, RecordTooShortError

__all__ = [
    "PreprocessOptions",
    "check_samples",
    "remove_trim",
    "detrend",
    "lowpass_zero_phase",
    "decimate",
    "preprocess",
]


@dataclass(frozen=True)
class PreprocessOptions:
    """What `preprocess` does.

    Attributes
    ----------
    trim : str
        ``"mean"`` (remove the record mean), ``"initial"`` (mean of the first
        ``trim_time`` seconds, the trim before the excitation) or ``"none"``.
    trim_time : float
        Seconds averaged for ``"initial"``.
    detrend : bool
        Remove a straight line (trim drift) after the trim.
    cutoff_hz : float or None
        −3 dB frequency of the zero-phase low-pass (Butterworth, applied forward and
        backward, so the magnitude is squared and the phase zero); None skips it.
    order : int
        Butterworth order of one pass.
    decimate_to_hz : float or None
        Target sample rate (an integer factor of the input rate is used).
    """

    trim: str = "mean"
    trim_time: float = 1.0
    detrend: bool = True
    cutoff_hz: float | None = 10.0
    order: int = 2
    decimate_to_hz: float | None = None


def check_samples(time, data, max_gap_factor: float = 3.0) -> float:
    """Check a record for NaNs and time jumps; return the sample interval.

    Parameters
    ----------
    time : array (n,)
    data : array (n, m)
    max_gap_factor : float
        A step longer than this many median intervals is a time jump.

    Returns
    -------
    float
        Median sample interval (s).

    Raises
    ------
    BadSamplesError
        naming the first NaN or jump.
    RecordTooShortError
        for fewer than 8 samples.
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(data, dtype=float).reshape(t.size, -1)
    if t.size < 8:
        raise RecordTooShortError(f"record holds only {t.size} samples")
    bad = ~np.isfinite(x)
    if bad.any():
        k = int(np.argmax(bad.any(axis=1)))
        raise BadSamplesError(f"{int(bad.sum())} NaN/inf samples, the first at t = {t[k]:.3f} s; "
                              "trim the segment or clean the log")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise BadSamplesError(f"time stamps do not increase at t = {t[k]:.3f} s")
    dt = float(np.median(steps))
    jump = steps > max_gap_factor * dt
    if jump.any():
        k = int(np.argmax(jump))
        raise BadSamplesError(f"time jump of {steps[k]:.3f} s at t = {t[k]:.3f} s "
                              f"(sample interval {dt:.4f} s); split the record or choose a segment")
    return dt


def remove_trim(data, mode: str = "mean", n_initial: int = 1) -> tuple:
    """Subtract the trim (per channel) from ``data``.

    Returns
    -------
    data : ndarray
    trim : ndarray
        The values removed.
    """
    x = np.asarray(data, dtype=float)
    if mode == "mean":
        trim = x.mean(axis=0)
    elif mode == "initial":
        trim = x[:max(1, n_initial)].mean(axis=0)
    elif mode == "none":
        trim = np.zeros(x.shape[1:])
    else:
        raise ValueError(f"unknown trim mode {mode!r}; use 'mean', 'initial' or 'none'")
    return x - trim, trim


def detrend(data) -> np.ndarray:
    """Remove a least-squares straight line from every channel."""
    return scipy.signal.detrend(np.asarray(data, dtype=float), axis=0, type="linear")


def lowpass_zero_phase(data, dt: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """The same zero-phase Butterworth low-pass on every channel (second-order sections).

    Raises
    ------
    RecordTooShortError
        if the cutoff is not below the Nyquist frequency.
    """
    nyq = 0.5 / dt
    if not 0 < cutoff_hz < nyq:
        raise RecordTooShortError(f"low-pass cutoff {cutoff_hz} Hz must lie below the Nyquist frequency {nyq:.3g} Hz")
    sos = scipy.signal.butter(order, cutoff_hz / nyq, output="sos")
    return scipy.signal.sosfiltfilt(sos, np.asarray(data, dtype=float), axis=0)


def decimate(data, dt: float, target_hz: float) -> tuple:
    """Keep every k-th sample, k = round(rate/target); filter first (see `preprocess`).

    Returns
    -------
    data : ndarray
    dt : float
        New sample interval.
    """
    k = max(1, int(round(1.0 / (dt * target_hz))))
    return np.asarray(data)[::k], dt * k


def preprocess(time, data, options: PreprocessOptions | None = None) -> tuple:
    """Check, de-trim, detrend, filter and decimate one record (inputs and outputs together).

    Parameters
    ----------
    time : array (n,)
    data : array (n, m)
        Inputs and outputs side by side: the same operations on every column.
    options : PreprocessOptions, optional

    Returns
    -------
    time : ndarray
    data : ndarray
    dt : float
    trim : ndarray
        Trim removed from each column.
    """
    options = options or PreprocessOptions()
    t = np.asarray(time, dtype=float)
    x = np.asarray(data, dtype=float).reshape(t.size, -1)
    dt = check_samples(t, x)
    x, trim = remove_trim(x, options.trim, int(round(options.trim_time / dt)))
    if options.detrend:
        x = detrend(x)
    # Anti-alias before decimating: never cut above 0.8 × the new Nyquist frequency.
    cutoff = options.cutoff_hz
    if options.decimate_to_hz:
        limit = 0.4 * options.decimate_to_hz
        cutoff = limit if cutoff is None else min(cutoff, limit)
    if cutoff is not None:
        x = lowpass_zero_phase(x, dt, cutoff, options.order)
    if options.decimate_to_hz:
        k = max(1, int(round(1.0 / (dt * options.decimate_to_hz))))
        x, t, dt = x[::k], t[::k], dt * k
    return t, x, dt, trim
