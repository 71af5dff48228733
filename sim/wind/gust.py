"""MIL-F-8785C discrete "1 − cosine" gust.

With ``x`` the distance the vehicle has flown into the gust, ``d_m`` the gust
length and ``V_m`` its amplitude, the standard's shape ramps up and holds::

    v = 0                                  x < 0
    v = (V_m / 2) (1 − cos(π x / d_m))     0 <= x <= d_m
    v = V_m                                x > d_m

Other standards use the same half-cosine as a rise-and-fall pulse over
``2 d_m`` (up to ``V_m`` at ``x = d_m``, back to 0 at ``2 d_m``); it is offered as
``shape="rise_fall"``. A scenario must say which it uses.

Distance into the gust. The gust is frozen in the air mass, so the vehicle
penetrates it at its airspeed: by default :class:`DiscreteGust` integrates the
airspeed passed to :meth:`DiscreteGust.update` from ``start_time`` on. For a
benchmark whose gust must last a fixed time regardless of how the vehicle
responds, set ``speed``: then ``x = speed · (t − start_time)``, a pure function
of time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.errors import SimConfigError
from sim.validation import bounded, check_positive, validate_params

__all__ = [
    "GUST_AXES",
    "GUST_SHAPES",
    "GustConfig",
    "one_minus_cosine",
    "one_minus_cosine_pulse",
    "gust_profile",
    "DiscreteGust",
]

# Axis name → index in the 6-number wind input (NED wind, then body-axis wind).
GUST_AXES = {"north": 0, "east": 1, "down": 2, "u": 3, "v": 4, "w": 5}
GUST_SHAPES = ("ramp_hold", "rise_fall")


@dataclass(frozen=True)
class GustConfig:
    """One discrete gust.

    Attributes
    ----------
    start_time : float
        Time the vehicle enters the gust (s), >= 0.
    length : float
        Gust length ``d_m`` (m), > 0: distance over which it builds to ``V_m``.
    amplitude : float
        ``V_m`` (m/s); the sign sets the direction along ``axis``.
    axis : str
        ``"u"``, ``"v"``, ``"w"`` (body axes) or ``"north"``, ``"east"``, ``"down"``.
    shape : str
        ``"ramp_hold"`` (MIL-F-8785C) or ``"rise_fall"`` (pulse over ``2 d_m``).
    speed : float or None
        Fixed penetration speed (m/s, > 0); ``None`` integrates the airspeed
        given to :meth:`DiscreteGust.update`.
    """

    start_time: float = bounded(0.0, 0.0, None)
    length: float = bounded(120.0, 0.0, None)
    amplitude: float = bounded(10.0, -100.0, 100.0)
    axis: str = "w"
    shape: str = "ramp_hold"
    speed: float | None = None

    def __post_init__(self):
        validate_params(self)
        check_positive("length", self.length)
        if self.speed is not None:
            check_positive("speed", self.speed)
        if self.axis not in GUST_AXES:
            raise SimConfigError("axis", f"must be one of {tuple(GUST_AXES)}, got {self.axis!r}")
        if self.shape not in GUST_SHAPES:
            raise SimConfigError("shape", f"must be one of {GUST_SHAPES}, got {self.shape!r}")


def one_minus_cosine(x: Any, length: float, amplitude: float) -> np.ndarray:
    """MIL-F-8785C gust at distance ``x`` (m) into it: ramp to ``amplitude`` over ``length``, then hold."""
    x = np.asarray(x, dtype=float)
    ramp = 0.5 * amplitude * (1.0 - np.cos(math.pi * np.clip(x, 0.0, length) / length))
    return np.where(x < 0.0, 0.0, np.where(x > length, amplitude, ramp))


def one_minus_cosine_pulse(x: Any, length: float, amplitude: float) -> np.ndarray:
    """Rise-and-fall gust: the same half-cosine up over ``length`` and back down over the next."""
    x = np.asarray(x, dtype=float)
    inside = (x >= 0.0) & (x <= 2.0 * length)
    return np.where(inside, 0.5 * amplitude * (1.0 - np.cos(math.pi * np.clip(x, 0.0, 2.0 * length) / length)), 0.0)


def gust_profile(x: Any, length: float, amplitude: float, shape: str = "ramp_hold") -> np.ndarray:
    """Gust speed (m/s) at distance ``x`` (m) into it for ``shape`` in :data:`GUST_SHAPES`."""
    if shape == "ramp_hold":
        return one_minus_cosine(x, length, amplitude)
    if shape == "rise_fall":
        return one_minus_cosine_pulse(x, length, amplitude)
    raise SimConfigError("shape", f"must be one of {GUST_SHAPES}, got {shape!r}")


class DiscreteGust:
    """A 1 − cosine gust seen by one vehicle or by ``n`` vehicles.

    Parameters
    ----------
    config : GustConfig
    n : int or None
        ``None`` for one vehicle (scalar values), else the batch size
        (values of shape ``(n,)``).

    Attributes
    ----------
    time : float
        Time of the current value (s), starting at 0.
    distance : float or ndarray
        Distance flown into the gust (m), 0 before ``start_time``.
    value : float or ndarray
        Gust speed (m/s) along ``config.axis`` at ``time``.
    index : int
        Where the value goes in the 6-number wind input.
    """

    def __init__(self, config: GustConfig, n: int | None = None):
        if n is not None and (not isinstance(n, (int, np.integer)) or n < 1):
            raise SimConfigError("n", f"must be None or a whole number >= 1, got {n!r}")
        self.config = config
        self.n = n
        self.index = GUST_AXES[config.axis]
        self.time = 0.0
        self.distance = 0.0 if n is None else np.zeros(n)
        self.value = self._evaluate()

    def update(self, dt: float, airspeed: Any = None) -> Any:
        """Advance ``dt`` (s) and return the gust at the new time.

        ``airspeed`` (m/s; scalar or ``(n,)``) is the speed through the air mass
        over the step; it is required unless the config fixes ``speed``.
        """
        cfg = self.config
        t_new = self.time + dt
        if cfg.speed is not None:
            # Recomputed from time, not accumulated, so the shape is exact in t.
            self.distance = cfg.speed * max(0.0, t_new - cfg.start_time)
            if self.n is not None:
                self.distance = np.full(self.n, self.distance)
        else:
            inside = min(dt, t_new - cfg.start_time)
            if inside > 0.0:
                if airspeed is None:
                    raise SimConfigError("airspeed", "needed to fly into a gust without a fixed speed")
                if self.n is None:
                    self.distance += float(airspeed) * inside
                else:
                    self.distance = self.distance + np.asarray(airspeed, dtype=float) * inside
        self.time = t_new
        self.value = self._evaluate()
        return self.value

    def _evaluate(self):
        # Distance stays 0 until start_time, where both shapes are 0.
        c = self.config
        if self.n is None:
            return _profile_scalar(self.distance, c.length, c.amplitude, c.shape == "rise_fall")
        return gust_profile(self.distance, c.length, c.amplitude, c.shape)


def _profile_scalar(x: float, length: float, amplitude: float, pulse: bool) -> float:
    # Plain-float twin of gust_profile: the single-vehicle path runs every physics step.
    if x < 0.0:
        return 0.0
    if pulse:
        return 0.5 * amplitude * (1.0 - math.cos(math.pi * x / length)) if x <= 2.0 * length else 0.0
    return 0.5 * amplitude * (1.0 - math.cos(math.pi * x / length)) if x <= length else amplitude
