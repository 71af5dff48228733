"""Landed / flying decisions for the helicopter and the plane (as ArduPilot's land detectors).

Helicopter: landed when, for ``LAND_DETECT_TIME``, the collective asks for
less than 80 % of the hover thrust while the vehicle is neither
climbing, sinking nor drifting faster than 1 m/s (the ground is holding it up); flying once it
has risen ``LIFTOFF_HEIGHT`` above where it landed.

Plane: flying above 60 % of ``AIRSPEED_MIN`` (or the same groundspeed without
an airspeed sensor); landed after ``LAND_DETECT_TIME`` with the ground speed
below 3 m/s, the airspeed below that 60 % and not descending. Both speeds are
checked, as ArduPlane's ``is_flying``: a plane standing in a wind reads the wind
as airspeed, and a plane flying into a strong headwind can be slow over the
ground.
"""

from __future__ import annotations

import math

from autopilot.flight.estimator.base import NavState

__all__ = ["HeliLandDetector", "PlaneLandDetector", "LAND_DETECT_TIME", "LIFTOFF_HEIGHT"]

LAND_DETECT_TIME = 1.0   # s the landed conditions must hold
LIFTOFF_HEIGHT = 0.5     # m above the landed height that means airborne
THRUST_LANDED = 0.8      # fraction of hover thrust below which the ground must be carrying weight
STILL_VERTICAL = 1.0     # m/s (generous, as ArduPilot's: the estimate lags at touch-down)
STILL_HORIZONTAL = 1.0   # m/s
PLANE_STILL_VERTICAL = 0.3  # m/s


class HeliLandDetector:
    """Tracks ``landed`` for a helicopter (starts landed)."""

    def __init__(self, landed: bool = True):
        self.landed = landed
        self.landed_down: float | None = None
        self._timer = 0.0

    def force(self, landed: bool, nav: NavState) -> None:
        self.landed = landed
        self._timer = 0.0
        self.landed_down = nav.position_ned[2] if landed else None

    def update(self, nav: NavState, dt: float, collective: float, hover: float, zero: float) -> bool:
        """One step; returns ``landed``."""
        p, v = nav.position_ned, nav.velocity_ned
        if self.landed:
            if self.landed_down is None:
                self.landed_down = p[2]
            # Slow drift of the height estimate while sitting: follow it.
            if p[2] > self.landed_down:
                self.landed_down = p[2]
            if self.landed_down - p[2] > LIFTOFF_HEIGHT:
                self.landed = False
                self._timer = 0.0
            return self.landed
        thrust_frac = (collective - zero) / max(1e-6, hover - zero)
        still = abs(v[2]) < STILL_VERTICAL and math.hypot(v[0], v[1]) < STILL_HORIZONTAL
        if thrust_frac < THRUST_LANDED and still:
            self._timer += dt
            if self._timer >= LAND_DETECT_TIME:
                self.landed = True
                self.landed_down = p[2]
        else:
            self._timer = 0.0
        return self.landed


class PlaneLandDetector:
    """Tracks ``landed`` for a plane from its speed."""

    def __init__(self, landed: bool = True):
        self.landed = landed
        self._timer = 0.0

    def force(self, landed: bool, nav: NavState) -> None:
        self.landed = landed
        self._timer = 0.0

    def update(self, nav: NavState, dt: float, airspeed_min: float) -> bool:
        """One step; returns ``landed``."""
        speed = nav.airspeed if math.isfinite(nav.airspeed) else nav.groundspeed
        if self.landed:
            if speed > 0.6 * airspeed_min:
                self.landed = False
                self._timer = 0.0
            return self.landed
        slow_air = speed < 0.6 * airspeed_min
        if slow_air and nav.groundspeed < 3.0 and abs(nav.velocity_ned[2]) < PLANE_STILL_VERTICAL:
            self._timer += dt
            if self._timer >= LAND_DETECT_TIME:
                self.landed = True
        else:
            self._timer = 0.0
        return self.landed
