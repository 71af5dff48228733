"""GUIDED (4): fly to targets sent by the ground station; take-off starts here.

Targets are a position (with optional velocity feed-forward and heading), a
velocity, or a take-off altitude. With no target the vehicle holds the point
where it can stop.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import Hold, Takeoff, Waypoint

__all__ = ["Guided"]


class Guided(Mode):
    mode_number = 4
    name = "GUIDED"
    requires_position = True
    guided = True

    def enter(self) -> str | None:
        self._action = None
        self._velocity = None
        self._yaw = None
        return None

    # -- targets --------------------------------------------------------
    def start_takeoff(self, altitude: float) -> str | None:
        """Begin a take-off to ``altitude`` above home; a refusal reason or None."""
        fc = self.fc
        if not fc.armed:
            return "vehicle is not armed"
        if not fc.landed:
            return "already flying"
        self._action = Takeoff(fc, altitude)
        self._action.start()
        self._velocity = None
        return None

    def set_position(self, target, yaw: float | None = None, speed: float | None = None) -> str | None:
        """Fly to ``target`` (estimator NED); refusal reason or None."""
        if self.fc.landed:
            return "vehicle is landed: take off first"
        self._action = Waypoint(self.fc, target, speed=speed)
        self._action.start()
        self._velocity = None
        self._yaw = yaw
        return None

    def set_velocity(self, velocity, yaw: float | None = None) -> str | None:
        """Fly the NED ``velocity``; refusal reason or None."""
        if self.fc.landed:
            return "vehicle is landed: take off first"
        self._action = None
        self._velocity = tuple(velocity)
        self._yaw = yaw
        return None

    def run(self, dt: float) -> None:
        fc = self.fc
        action = self._action
        if isinstance(action, Takeoff):
            action.run(dt)
            if action.done:
                self._action = Hold(fc, action.target)
                self._action.start()
            return
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        if self._velocity is not None:
            fc.pilot.fly_to(fc.nav, dt, None, self._velocity, yaw=self._yaw)
            return
        if action is None:
            self._action = action = Hold(fc)
            action.start()
        if isinstance(action, Waypoint) and self._yaw is not None:
            tgt, vel = fc.pilot.track.update(fc.nav.position_ned, dt)
            fc.pilot.fly_to(fc.nav, dt, tgt, vel, yaw=self._yaw)
            return
        action.run(dt)

    @property
    def taking_off(self) -> bool:
        return isinstance(self._action, Takeoff)

    def nav_target(self):
        a = self._action
        return getattr(a, "destination", None) or getattr(a, "target", None) or getattr(a, "point", None)
