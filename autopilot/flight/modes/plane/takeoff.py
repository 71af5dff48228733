"""TAKEOFF (13): climb at take-off throttle to TKOFF_ALT, then loiter where it levelled off."""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.plane.behaviours import Loiter, Takeoff as Climb

__all__ = ["Takeoff"]


class Takeoff(Mode):
    mode_number = 13
    name = "TAKEOFF"
    requires_position = True

    def enter(self) -> str | None:
        fc = self.fc
        self._climb = Climb(fc, fc.params.get("TKOFF_ALT"))
        self._climb.start()
        self._step = self._climb
        fc.pilot.reset()
        return None

    @property
    def taking_off(self) -> bool:
        return self._step is self._climb

    def run(self, dt: float) -> None:
        fc = self.fc
        if self._step is self._climb and self._climb.done:
            p = fc.nav.position_ned
            self._step = Loiter(fc, (p[0], p[1], fc.home_ned[2] - self._climb.altitude))
            self._step.start()
        self._step.run(dt)

    def nav_target(self):
        return self._step.destination
