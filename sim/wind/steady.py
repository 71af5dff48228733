"""Constant wind in earth axes, given as a speed and the direction it blows from."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.validation import bounded, validate_params

__all__ = ["SteadyWindConfig", "steady_wind_ned", "SteadyWind"]


@dataclass(frozen=True)
class SteadyWindConfig:
    """A steady wind.

    Attributes
    ----------
    speed : float
        Horizontal wind speed (m/s), >= 0.
    direction_from : float
        Direction the wind blows *from* (rad, clockwise from north), the
        meteorological convention: 0 is a north wind blowing towards the south.
    down : float
        Vertical component (m/s, positive down: a downdraft).
    """

    speed: float = bounded(0.0, 0.0, 200.0)
    direction_from: float = bounded(0.0, -4.0 * math.pi, 4.0 * math.pi)
    down: float = bounded(0.0, -50.0, 50.0)

    def __post_init__(self):
        validate_params(self)


def steady_wind_ned(speed: float, direction_from: float, down: float = 0.0) -> np.ndarray:
    """NED wind vector (m/s) of a wind of ``speed`` blowing from ``direction_from`` (rad).

    Examples
    --------
    >>> steady_wind_ned(5.0, 0.0).round(12).tolist()   # from the north: air moves south
    [-5.0, -0.0, 0.0]
    """
    return np.array([-speed * math.cos(direction_from), -speed * math.sin(direction_from), down])


class SteadyWind:
    """Steady wind source; ``ned`` is constant, ``update`` exists for a uniform interface."""

    def __init__(self, config: SteadyWindConfig | None = None):
        self.config = SteadyWindConfig() if config is None else config
        self.ned = steady_wind_ned(self.config.speed, self.config.direction_from, self.config.down)

    def update(self, dt: float) -> np.ndarray:
        """Return the (unchanging) NED wind (m/s); ``dt`` is ignored."""
        return self.ned
