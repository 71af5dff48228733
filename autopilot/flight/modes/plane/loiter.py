"""LOITER (12): circle the current position at WP_LOITER_RAD and the current height."""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.plane.behaviours import Loiter as Circle

__all__ = ["Loiter"]


class Loiter(Mode):
    mode_number = 12
    name = "LOITER"
    requires_position = True
    guided = True

    def enter(self) -> str | None:
        self._circle = Circle(self.fc, self.fc.nav.position_ned)
        self._circle.start()
        self.fc.pilot.reset()
        return None

    def run(self, dt: float) -> None:
        self._circle.run(dt)

    def nav_target(self):
        return self._circle.center
