"""AUTO (10): fly the uploaded mission.

NAV items become tracks, loiters, a take-off or a landing approach; terrain-frame
waypoints become terrain-following tracks (:mod:`~autopilot.flight.modes.plane.terrain`).
When the mission ends the plane switches to RTL and loiters over home, as ArduPilot's
plane does ("Mission complete, changing mode to RTL").
"""

from __future__ import annotations

from autopilot.flight.mission import commands as cmd
from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.plane.behaviours import Landing, Loiter, Takeoff, Track
from autopilot.flight.modes.plane.rtl import home_loiter
from autopilot.flight.modes.plane.terrain import TerrainTrack, terrain_target
from autopilot.interface import MissionItem

__all__ = ["Auto"]

_TERRAIN_COMMANDS = frozenset({cmd.NAV_WAYPOINT, cmd.NAV_LOITER_UNLIM, cmd.NAV_LOITER_TIME,
                               cmd.NAV_LOITER_TURNS})


class Auto(Mode):
    mode_number = 10
    name = "AUTO"
    requires_position = True
    guided = True
    disarm_on_land = True

    def enter(self) -> str | None:
        fc = self.fc
        if not fc.executor.has_nav:
            return "no mission loaded"
        self._action = None
        self._prev = None
        self._rtl_loiter = None
        fc.pilot.reset()
        fc.executor.callbacks(self._start_nav, self._verify_nav, self._complete)
        if not fc.executor.running:
            fc.executor.start(fc.mission_start_seq())
        return None

    def exit(self) -> None:
        self.fc.executor.stop()

    def _origin(self):
        """Where the next leg starts: the last destination, else here."""
        if self._prev is not None:
            return self._prev
        return self.fc.nav.position_ned

    def _start_nav(self, item: MissionItem, seq: int) -> bool:
        fc = self.fc
        c = item.command
        target = fc.item_position(item)
        # Take-off and landing stay on the simulated (flat) ground; the rest may follow terrain.
        above_terrain = terrain_target(fc, item, seq) if c in _TERRAIN_COMMANDS else None
        if above_terrain is not None:
            target = above_terrain
        origin = self._origin()
        if c == cmd.NAV_TAKEOFF:
            alt = fc.item_altitude_rel(item)
            self._action = Takeoff(fc, alt, min_pitch_deg=item.param1)
        elif c == cmd.NAV_WAYPOINT and above_terrain is not None:
            self._action = TerrainTrack(fc, target, origin=origin, radius=item.param2, agl=item.alt, seq=seq)
        elif c == cmd.NAV_WAYPOINT:
            self._action = Track(fc, target, origin=origin, radius=item.param2)
        elif c == cmd.NAV_LOITER_TIME:
            self._action = Loiter(fc, target, radius=item.param3 or None, duration=max(0.0, item.param1))
        elif c == cmd.NAV_LOITER_UNLIM:
            self._action = Loiter(fc, target, radius=item.param3 or None)
        elif c == cmd.NAV_RETURN_TO_LAUNCH:
            track, loiter = home_loiter(fc)
            self._action, self._rtl_loiter = track, loiter
        elif c == cmd.NAV_LAND:
            self._action = Landing(fc, target, origin=origin)
        else:
            return False
        self._action.start()
        return True

    def _verify_nav(self, item: MissionItem, seq: int) -> bool:
        action = self._action
        if action.done:
            if self._rtl_loiter is not None and action is not self._rtl_loiter:
                # RETURN_TO_LAUNCH: arrived over home; loiter there for ever.
                self._action = self._rtl_loiter
                self._action.start()
                return False
            if isinstance(action, Takeoff):
                # The next leg starts where the climb ended, as ArduPlane's prev_WP.
                p = self.fc.nav.position_ned
                self._prev = (p[0], p[1], action.destination[2])
            else:
                self._prev = getattr(action, "destination", None)
            return True
        return False

    def approach_from_here(self) -> None:
        """The next NAV item starts its leg at the current position (a GCS-ordered landing)."""
        self._prev = None

    def _complete(self) -> None:
        fc = self.fc
        if not fc.landed:
            fc.log(6, "Mission complete, changing mode to RTL")
            fc.defer_mode(fc.registry.rtl, "mission complete")

    @property
    def taking_off(self) -> bool:
        return isinstance(self._action, Takeoff)

    def run(self, dt: float) -> None:
        if self._action is not None:
            self._action.run(dt)
        self.fc.executor.update()

    def nav_target(self):
        return getattr(self._action, "destination", None)
