"""Pre-arm checks: the reasons a vehicle refuses to arm (first failure reported)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from autopilot.params import ParamSpec, ParamType

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["ARMING_PARAMS", "prearm_failure"]

ARMING_PARAMS = (
    ParamSpec("ARMING_CHECK", 1, "", type=ParamType.INT8, values={0: "Disabled", 1: "All"},
              description="Run the pre-arm checks before arming"),
    ParamSpec("DISARM_DELAY", 10, "s", (0, 127), type=ParamType.INT8, increment=1,
              description="Disarm after this long landed without taking off (0 = never)"),
)


def prearm_failure(fc: "FlightController") -> str | None:
    """The first reason ``fc`` must not arm now, or None.

    The mode check always runs; the others only with ``ARMING_CHECK`` = 1.
    """
    mode = fc.mode
    if not mode.allows_arming:
        return f"Mode not armable: {mode.name}"
    if not fc.params.get("ARMING_CHECK"):
        return None
    nav = fc.nav
    if not nav.health.attitude:
        return f"Estimator not healthy: {nav.health.reason}"
    gps = fc.last_frame.gps if fc.last_frame is not None else None
    if gps is None or not gps.usable:
        return "GPS: no 3D fix"
    if not nav.health.position:
        return f"Estimator not healthy: {nav.health.reason}"
    if not fc.home_set:
        return "Home not set"
    battery = fc.battery.arming_failure()
    if battery:
        return battery
    return None
