"""AUTO (3): fly the uploaded mission.

Each NAV item becomes one of the shared manoeuvres (take-off, waypoint, hold,
land, RTL). When the mission ends the helicopter holds where it is, or stays
landed (and disarmed) if the last item landed it, as ArduPilot's copter does.
"""

from __future__ import annotations

from autopilot.flight.mission import commands as cmd
from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import Hold, Land, ReturnToLaunch, Takeoff, Waypoint
from autopilot.interface import MissionItem

__all__ = ["Auto"]


class Auto(Mode):
    mode_number = 3
    name = "AUTO"
    requires_position = True
    allows_arming = False
    guided = True
    disarm_on_land = True

    def enter(self) -> str | None:
        fc = self.fc
        if not fc.executor.has_nav:
            return "no mission loaded"
        if fc.landed and not fc.armed:
            return "vehicle is disarmed"
        self._action = None
        fc.executor.callbacks(self._start_nav, self._verify_nav, self._complete)
        if not fc.executor.running:
            fc.executor.start(fc.mission_start_seq())
        return None

    def exit(self) -> None:
        self.fc.executor.stop()

    def _start_nav(self, item: MissionItem, seq: int) -> bool:
        fc = self.fc
        c = item.command
        target = fc.item_position(item)
        if c == cmd.NAV_TAKEOFF:
            alt = fc.item_altitude_rel(item)
            if not fc.landed and fc.height_above_home() >= alt - 1.0:
                # Already there (e.g. a GUIDED take-off first, as MAVSDK and QGC do):
                # hold here for no time, so the item completes on this tick.
                self._action = Hold(fc, duration=0.0)
            else:
                self._action = Takeoff(fc, alt)
        elif c == cmd.NAV_WAYPOINT:
            self._action = Waypoint(fc, target, radius=item.param2)
            self._hold_time = max(0.0, item.param1)
            self._held = 0.0
        elif c == cmd.NAV_LAND:
            point = None if (item.lat_deg == 0.0 and item.lon_deg == 0.0) else target
            self._action = Land(fc, point)
        elif c == cmd.NAV_RETURN_TO_LAUNCH:
            self._action = ReturnToLaunch(fc)
        elif c == cmd.NAV_LOITER_TIME:
            self._action = Waypoint(fc, target, radius=item.param2)
            self._hold_time = max(0.0, item.param1)
            self._held = 0.0
        elif c == cmd.NAV_LOITER_UNLIM:
            self._action = Waypoint(fc, target, radius=item.param2)
            self._hold_time = float("inf")
            self._held = 0.0
        else:
            return False
        self._action.start()
        return True

    def _verify_nav(self, item: MissionItem, seq: int) -> bool:
        action = self._action
        if action is None:
            return True
        if isinstance(action, Waypoint):
            if not action.done:
                return False
            self._held += self.fc.dt
            return self._held >= self._hold_time
        return action.done

    def _complete(self) -> None:
        fc = self.fc
        if not fc.landed:
            self._action = Hold(fc)
            self._action.start()
        else:
            self._action = None

    def run(self, dt: float) -> None:
        fc = self.fc
        action = self._action
        if fc.landed and not isinstance(action, Takeoff):
            fc.pilot.idle(fc.nav)
        else:
            if action is None:
                self._action = action = Hold(fc)
                action.start()
            action.run(dt)
        fc.executor.update()

    @property
    def taking_off(self) -> bool:
        return isinstance(self._action, Takeoff)

    def nav_target(self):
        a = self._action
        if a is None:
            return None
        return getattr(a, "destination", None) or getattr(a, "target", None) or getattr(a, "point", None)
