"""GUIDED (15): loiter around the point the ground station sends (here until one is sent)."""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.plane.behaviours import Loiter

__all__ = ["Guided"]


class Guided(Mode):
    mode_number = 15
    name = "GUIDED"
    requires_position = True
    guided = True

    def enter(self) -> str | None:
        self._loiter = Loiter(self.fc, self.fc.nav.position_ned)
        self._loiter.start()
        self.fc.pilot.reset()
        return None

    def set_position(self, target, yaw: float | None = None, speed: float | None = None) -> str | None:
        """Loiter around ``target`` (estimator NED); ``speed`` sets the airspeed."""
        if speed:
            problem = self.fc.pilot.check_speed(self.fc, speed)
            if problem:
                return problem
            self.fc.pilot.set_speed(speed)
        self._loiter = Loiter(self.fc, target)
        self._loiter.start()
        return None

    def set_velocity(self, velocity, yaw: float | None = None) -> str | None:
        return "a plane cannot fly a velocity target; send a position"

    def run(self, dt: float) -> None:
        self._loiter.run(dt)

    def nav_target(self):
        return self._loiter.center
