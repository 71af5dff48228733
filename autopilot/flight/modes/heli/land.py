"""LAND (9): descend where the vehicle is and disarm on touch-down.

Without a position estimate it descends level (drifting with the wind), as
ArduPilot does.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import Land as LandManoeuvre

__all__ = ["Land"]


class Land(Mode):
    mode_number = 9
    name = "LAND"
    allows_arming = False
    disarm_on_land = True

    def enter(self) -> str | None:
        self._land = LandManoeuvre(self.fc)
        self._land.start()
        return None

    def run(self, dt: float) -> None:
        fc = self.fc
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        if not fc.nav.health.position:
            p = fc.params.get("LAND_SPEED")
            fc.pilot.fly_level(fc.nav, dt, climb_rate=-p)
            return
        self._land.run(dt)

    def nav_target(self):
        n, e = self._land.xy
        return (n, e, self.fc.home_ned[2])
