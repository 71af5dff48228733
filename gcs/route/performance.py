"""What the airframe can climb and sink at a speed, from the simulator's trim.

A straight, steady climb at airspeed V and flight-path angle γ exists while the trim's
throttle stays within 0..1 (and the elevator within its limit): the steepest climb is at
full throttle, the steepest steady descent at idle (faster would need the speed to grow).
Bisection on γ with `sim.fixedwing.trim_level` finds both (offline: the GCS may use sim).
"""

import math
from functools import lru_cache

from gcs.errors import RouteError

__all__ = ["climb_limits", "check_rates"]

_BISECT_STEPS = 30  # γ to ~1e-9 rad over a 0.8 rad bracket


def _trims(airspeed: float, gamma: float) -> bool:
    from sim.errors import SimConfigError
    from sim.fixedwing import trim_level

    try:
        trim_level(airspeed=airspeed, flight_path=gamma)
        return True
    except SimConfigError:
        return False


def _edge(airspeed: float, direction: float) -> float:
    lo, hi = 0.0, 0.8  # rad: a climb or dive steeper than ~46° is never steady here
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        if _trims(airspeed, direction * mid):
            lo = mid
        else:
            hi = mid
    return lo


@lru_cache(maxsize=32)
def climb_limits(airspeed: float) -> tuple[float, float]:
    """``(max_climb, max_descent)`` (m/s, both positive) of the Aerosonde in steady flight at ``airspeed``.

    Raises
    ------
    RouteError
        if the airframe cannot trim level flight at that speed.
    """
    airspeed = float(airspeed)
    if not (math.isfinite(airspeed) and airspeed > 0.0) or not _trims(airspeed, 0.0):
        raise RouteError(f"the airframe cannot fly level at {airspeed:g} m/s (no trim)", "RouteSpec.speed_m_s")
    up, down = _edge(airspeed, 1.0), _edge(airspeed, -1.0)
    return airspeed * math.sin(up), airspeed * math.sin(down)


def check_rates(spec) -> None:
    """Refuse a `RouteSpec` whose climb or sink rate the airframe cannot fly at its speed.

    Raises
    ------
    RouteError
        naming the field and the airframe's limit.
    """
    climb, descent = climb_limits(spec.speed_m_s)
    if spec.max_climb_m_s > climb:
        raise RouteError(f"{spec.max_climb_m_s:g} m/s is more than the airframe's steady climb at "
                         f"{spec.speed_m_s:g} m/s ({climb:.2f} m/s at full throttle)",
                         "RouteSpec.max_climb_m_s")
    if spec.max_descent_m_s > descent:
        raise RouteError(f"{spec.max_descent_m_s:g} m/s is more than the airframe's steady descent at "
                         f"{spec.speed_m_s:g} m/s ({descent:.2f} m/s at idle)", "RouteSpec.max_descent_m_s")
