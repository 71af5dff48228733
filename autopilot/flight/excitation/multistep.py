"""Square-pulse inputs: a train of steps of whole multiples of one unit pulse.

A 3-2-1-1 is +A for 3Δt, −A for 2Δt, +A for Δt, −A for Δt (Koehler's input, widely
used in flight-test identification: its energy spreads over about 0.3/(2Δt) to
1.5/Δt). A doublet is the train (+1, −1). Each pulse holds on a half-open interval
[start, end), so a sample taken exactly on an edge takes the new level.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["PulseTrain", "MULTISTEP_3211"]

MULTISTEP_3211 = (3, -2, 1, -1)


class PulseTrain:
    """Steps of ``±magnitude`` lasting ``|n|·pulse`` each, from ``start`` on.

    Parameters
    ----------
    magnitude : float
        Step height (axis units).
    pulse : float
        Unit pulse Δt (s), positive.
    steps : sequence of int
        Signed multiples of Δt: the sign is the step's direction.
    start : float
        Signal time of the first edge (s); the signal is 0 before it.
    record : float, optional
        Length of the record (s); default: the end of the last pulse.

    Examples
    --------
    >>> p = PulseTrain(2.0, 0.5, MULTISTEP_3211, start=1.0)
    >>> [p.sample(t) for t in (0.9, 1.0, 2.4, 2.5, 3.5, 4.2, 4.5)]
    [0.0, 2.0, 2.0, -2.0, 2.0, -2.0, 0.0]
    """

    def __init__(self, magnitude: float, pulse: float, steps: Sequence[int], start: float = 0.0,
                 record: float | None = None):
        if not pulse > 0.0:
            raise ValueError("the unit pulse must be positive")
        if not steps or any(int(n) == 0 for n in steps):
            raise ValueError("steps must be non-zero multiples of the unit pulse")
        self.magnitude = float(magnitude)
        self.pulse = float(pulse)
        self.steps = tuple(int(n) for n in steps)
        self.start = float(start)
        edges = [self.start]
        for n in self.steps:
            edges.append(edges[-1] + abs(n) * self.pulse)
        self.edges = tuple(edges)
        self.record = self.edges[-1] if record is None else float(record)

    @property
    def duration(self) -> float:
        return self.record

    @property
    def end(self) -> float:
        """Signal time when the last pulse ends (s)."""
        return self.edges[-1]

    def sample(self, t: float) -> float:
        """The excitation at signal time ``t`` (s)."""
        if t < self.start or t >= self.edges[-1]:
            return 0.0
        for i, n in enumerate(self.steps):
            if t < self.edges[i + 1]:
                return self.magnitude if n > 0 else -self.magnitude
        return 0.0  # pragma: no cover - t < edges[-1] returned above

    def frequency(self, t: float) -> float:
        """Nominal frequency (Hz) of the pulse at ``t``: a pulse of k·Δt is half a period."""
        if t < self.start or t >= self.edges[-1]:
            return 0.0
        for i, n in enumerate(self.steps):
            if t < self.edges[i + 1]:
                return 1.0 / (2.0 * abs(n) * self.pulse)
        return 0.0  # pragma: no cover
