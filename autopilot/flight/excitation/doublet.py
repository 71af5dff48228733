"""The symmetric doublet: +A for Δt then −A for Δt (the thesis's validation input).

A doublet is one period of a square wave: with Δt = 1/(2 f) its energy is centred
near f. It is the two-step :class:`~autopilot.flight.excitation.multistep.PulseTrain`.
"""

from __future__ import annotations

from autopilot.flight.excitation.multistep import PulseTrain

__all__ = ["Doublet", "DOUBLET_STEPS"]

DOUBLET_STEPS = (1, -1)


class Doublet(PulseTrain):
    """``+magnitude`` on [start, start + Δt), ``−magnitude`` on [start + Δt, start + 2Δt).

    Parameters
    ----------
    magnitude : float
    pulse : float
        Δt (s).
    start : float
        First edge (s).
    record : float, optional
        Record length (s); default the end of the doublet.

    Examples
    --------
    >>> d = Doublet(1.0, 0.5, start=1.0)
    >>> [d.sample(t) for t in (0.5, 1.0, 1.49, 1.5, 1.99, 2.0)]
    [0.0, 1.0, 1.0, -1.0, -1.0, 0.0]
    """

    def __init__(self, magnitude: float, pulse: float, start: float = 0.0, record: float | None = None):
        super().__init__(magnitude, pulse, DOUBLET_STEPS, start, record)
