"""`RouteSpec`: what a terrain route must respect (clearance, ceiling, speed, climb limits).

One frozen dataclass shared by the planner and the smoother, validated on construction:
a bad field raises `gcs.errors.RouteError` naming it. Heights are metres *up* from the
terrain datum (the NED origin's level, as `sim.terrain.Terrain` gives them).
"""

import math
from dataclasses import dataclass, fields

from gcs.errors import RouteError

__all__ = ["RouteSpec"]


@dataclass(frozen=True)
class RouteSpec:
    """Limits and resolution of a terrain-following route.

    Attributes
    ----------
    clearance_m : float
        Minimum height above the terrain under the aircraft that the *flown* track must
        keep (m, > 0).
    margin_m : float
        Tracking allowance added when planning (m, ≥ 0): the planned and smoothed
        reference keeps ``clearance_m + margin_m`` above the highest terrain within
        ``corridor_m`` of the track, so a tracking error below the margin still leaves
        ``clearance_m``.
    ceiling_m : float
        Highest altitude allowed (m above the datum). A route whose terrain plus
        clearance and margin exceeds it anywhere is impossible.
    speed_m_s : float
        Airspeed flown along the route (m/s, > 0); the trajectory is timed with it.
    max_climb_m_s, max_descent_m_s : float
        Largest climb and sink rates at ``speed_m_s`` (m/s, > 0). The smoother checks
        them against what the airframe can trim at that speed.
    corridor_m : float
        Half-width of the lateral corridor whose terrain counts (m, > 0): covers
        cross-track error and turn overshoot.
    max_leg_m : float
        Longest straight piece between waypoints (m): each leg between goals is cut into
        pieces no longer than this, each with its own altitude.
    sample_m : float
        Spacing of the dense checks along the route (m, ≤ ``max_leg_m``).
    """

    clearance_m: float = 60.0
    margin_m: float = 10.0
    ceiling_m: float = 1000.0
    speed_m_s: float = 25.0
    max_climb_m_s: float = 4.0
    max_descent_m_s: float = 3.0
    corridor_m: float = 50.0
    max_leg_m: float = 300.0
    sample_m: float = 5.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise RouteError(f"must be a number, got {value!r}", f"RouteSpec.{f.name}")
            if not math.isfinite(value):
                raise RouteError(f"must be finite, got {value!r}", f"RouteSpec.{f.name}")
        for name in ("clearance_m", "speed_m_s", "max_climb_m_s", "max_descent_m_s", "corridor_m",
                     "max_leg_m", "sample_m"):
            if getattr(self, name) <= 0.0:
                raise RouteError(f"must be > 0, got {getattr(self, name)!r}", f"RouteSpec.{name}")
        if self.margin_m < 0.0:
            raise RouteError(f"must be >= 0, got {self.margin_m!r}", "RouteSpec.margin_m")
        if self.sample_m > self.max_leg_m:
            raise RouteError(f"must be <= max_leg_m ({self.max_leg_m:g}), got {self.sample_m!r}",
                             "RouteSpec.sample_m")
        for name in ("max_climb_m_s", "max_descent_m_s"):
            if getattr(self, name) >= self.speed_m_s:
                raise RouteError(f"must be below speed_m_s ({self.speed_m_s:g}), got "
                                 f"{getattr(self, name)!r}", f"RouteSpec.{name}")

    @property
    def floor_m(self) -> float:
        """Height the reference keeps above the corridor's terrain: clearance plus margin (m)."""
        return self.clearance_m + self.margin_m

    @property
    def climb_slope(self) -> float:
        """Steepest climb gradient dh/ds along the ground track at ``speed_m_s``."""
        return self.max_climb_m_s / math.sqrt(self.speed_m_s ** 2 - self.max_climb_m_s ** 2)

    @property
    def descent_slope(self) -> float:
        """Steepest descent gradient −dh/ds along the ground track at ``speed_m_s``."""
        return self.max_descent_m_s / math.sqrt(self.speed_m_s ** 2 - self.max_descent_m_s ** 2)
