"""RTL (11): fly home at RTL_ALTITUDE and loiter there (RTL_RADIUS, else WP_LOITER_RAD).

A plane does not land by itself in RTL, as in ArduPilot without an
auto-landing sequence.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.plane.behaviours import Loiter, Track

__all__ = ["Rtl", "home_loiter"]


def home_loiter(fc):
    """The track home and the loiter over it, as (Track, Loiter)."""
    rp = fc.pilot.rtl.value
    home = fc.home_ned
    p = fc.nav.position_ned
    down = p[2] if rp.altitude < 0 else home[2] - rp.altitude
    target = (home[0], home[1], down)
    radius = rp.radius or fc.pilot.wp.value.loiter_rad
    return Track(fc, target, origin=(p[0], p[1], p[2]), radius=abs(radius)), Loiter(fc, target, radius)


class Rtl(Mode):
    mode_number = 11
    name = "RTL"
    requires_position = True
    allows_arming = False
    guided = True

    def enter(self) -> str | None:
        if not self.fc.home_set:
            return "home is not set"
        self._track, self._loiter = home_loiter(self.fc)
        self._track.start()
        self._step = self._track
        self.fc.pilot.reset()
        return None

    def run(self, dt: float) -> None:
        if self._step is self._track and self._track.done:
            self._step = self._loiter
            self._loiter.start()
        self._step.run(dt)

    @property
    def loitering(self) -> bool:
        return self._step is self._loiter

    def nav_target(self):
        return self._step.destination
