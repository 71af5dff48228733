"""LOITER (5): hold position and height (centred sticks: the stopping point on entry)."""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import Hold

__all__ = ["Loiter"]


class Loiter(Mode):
    mode_number = 5
    name = "LOITER"
    requires_position = True
    guided = True

    def enter(self) -> str | None:
        self._hold = Hold(self.fc)
        self._hold.start()
        return None

    def run(self, dt: float) -> None:
        if self.fc.landed:
            self.fc.pilot.idle(self.fc.nav)
            self._hold = Hold(self.fc)
            self._hold.start()
            return
        self._hold.run(dt)

    def nav_target(self):
        return self._hold.point
