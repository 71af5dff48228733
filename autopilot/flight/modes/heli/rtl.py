"""RTL (6): climb to RTL_ALT, return home, hover RTL_LOIT_TIME, then land (or hold)."""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import ReturnToLaunch

__all__ = ["Rtl"]


class Rtl(Mode):
    mode_number = 6
    name = "RTL"
    requires_position = True
    allows_arming = False
    guided = True
    disarm_on_land = True

    def enter(self) -> str | None:
        if not self.fc.home_set:
            return "home is not set"
        if self.fc.landed:
            return "vehicle is landed"
        self._rtl = ReturnToLaunch(self.fc)
        self._rtl.start()
        return None

    def run(self, dt: float) -> None:
        if self.fc.landed:
            self.fc.pilot.idle(self.fc.nav)
            return
        self._rtl.run(dt)

    def nav_target(self):
        return self._rtl.target
