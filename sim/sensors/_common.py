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

__all__ = ["NormalStream", "SampleClock", "rigid_state", "body_to_ned_matrix", "TIME_EPS"]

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
