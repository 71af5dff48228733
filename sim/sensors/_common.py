"""Small helpers the sensor models share: buffered noise, sample clock, state access.

Sensors run at hundreds of hertz from Python, so these work on plain floats:
normals are drawn from the generator in blocks and handed out one by one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim.errors import SimConfigError
from sim.rigid_body import N_RIGID

__all__ = ["NormalStream", "SampleClock", "GaussMarkov", "gauss_markov_coefficients", "extra_stream",
           "rigid_state", "body_to_ned_matrix", "TIME_EPS"]

TIME_EPS = 1e-9  # s: absorbs rounding in accumulated simulation time


class NormalStream:
    """Standard normal floats from a seeded generator, drawn ``block`` at a time."""

    def __init__(self, seed: Any = None, block: int = 2048):
        self.rng = np.random.default_rng(seed)
        self._block = block
        self._buf: list[float] = []
        self._i = 0

    def next(self) -> float:
        """One N(0, 1) sample."""
        if self._i >= len(self._buf):
            self._buf = self.rng.standard_normal(self._block).tolist()
            self._i = 0
        v = self._buf[self._i]
        self._i += 1
        return v


class SampleClock:
    """Decides when a sensor running at ``rate`` (Hz) takes its next sample."""

    def __init__(self, rate: float):
        self.period = 1.0 / rate
        self.next_time = -math.inf
        self.last_time: float | None = None

    def due(self, time: float) -> bool:
        """True (and the clock advanced) when a sample is due at ``time``."""
        if time + TIME_EPS < self.next_time:
            return False
        # Stay on the sample grid, but never schedule in the past after a gap.
        nxt = self.next_time + self.period
        self.next_time = nxt if nxt > time + TIME_EPS else time + self.period
        self.last_time = time
        return True


def rigid_state(state: Any) -> list[float]:
    """The 13 rigid-body states as Python floats (checked length)."""
    try:
        values = state[:N_RIGID]
        values = values.tolist() if hasattr(values, "tolist") else [float(v) for v in values]
    except TypeError as exc:
        raise SimConfigError("state", f"must be a sequence of at least {N_RIGID} numbers") from exc
    if len(values) != N_RIGID:
        raise SimConfigError("state", f"must have at least {N_RIGID} entries, got {len(values)}")
    return values


def body_to_ned_matrix(qw: float, qx: float, qy: float, qz: float) -> tuple:
    """Rows of the body-to-NED rotation of a unit quaternion, as float tuples."""
    return (
        (qw * qw + qx * qx - qy * qy - qz * qz, 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy)),
        (2.0 * (qx * qy + qw * qz), qw * qw - qx * qx + qy * qy - qz * qz, 2.0 * (qy * qz - qw * qx)),
        (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), qw * qw - qx * qx - qy * qy + qz * qz),
    )


def gauss_markov_coefficients(sigma: float, tau: float, dt: float) -> tuple[float, float]:
    """``(a, k)`` of the exact discretisation ``x ← a·x + k·w``, ``w ~ N(0, 1)``.

    A first-order Gauss–Markov process with stationary standard deviation
    ``sigma`` and correlation time ``tau`` sampled every ``dt``: ``a = e^{−dt/τ}``,
    ``k = σ√(1 − a²)`` keeps the variance at ``σ²`` whatever the step. ``tau <= 0``
    gives white noise (``a = 0``, ``k = σ``).
    """
    if tau <= 0.0:
        return 0.0, sigma
    a = math.exp(-dt / tau)
    return a, sigma * math.sqrt(max(0.0, 1.0 - a * a))


class GaussMarkov:
    """``n`` independent first-order Gauss–Markov processes (coloured noise), plain floats.

    Parameters
    ----------
    sigma : float
        Stationary standard deviation.
    tau : float
        Correlation time (s); the spectrum is flat below ``1/(2πτ)`` Hz and falls
        at 20 dB/decade above it, unlike white noise that a Kalman filter assumes.
    stream : NormalStream
        Where the driving normals come from.
    n : int
        Number of axes.
    """

    def __init__(self, sigma: float, tau: float, stream: "NormalStream", n: int = 3):
        self.sigma, self.tau = sigma, tau
        self._stream = stream
        # Start in the stationary distribution so there is no turn-on transient.
        self.value = [sigma * stream.next() for _ in range(n)]
        self._dt = None
        self._a = self._k = 0.0

    def step(self, dt: float) -> list[float]:
        """Advance by ``dt`` seconds and return the new values."""
        if dt != self._dt:
            self._dt = dt
            self._a, self._k = gauss_markov_coefficients(self.sigma, self.tau, dt)
        a, k, z, v = self._a, self._k, self._stream.next, self.value
        for i in range(len(v)):
            v[i] = a * v[i] + k * z()
        return v


def extra_stream(primary: NormalStream) -> NormalStream:
    """An independent stream for optional error sources, leaving ``primary`` untouched.

    The realism options (coloured noise, vibration phases, multipath, …) draw from
    here, so with every option at its default a seed gives exactly the samples it
    gave before the options existed.
    """
    return NormalStream(primary.rng.bit_generator.jumped())
