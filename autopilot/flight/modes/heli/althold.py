"""ALT_HOLD (2): self-levelling with the height held by the collective loop.

With neutral sticks (no RC transmitter) the attitude is level and the climb
rate demand zero: the helicopter holds its height and drifts with the wind.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode

__all__ = ["AltHold"]


class AltHold(Mode):
    mode_number = 2
    name = "ALT_HOLD"

    def enter(self) -> str | None:
        self._down = self.fc.nav.position_ned[2]
        return None

    def run(self, dt: float) -> None:
        fc = self.fc
        if fc.landed:
            fc.pilot.idle(fc.nav)
            self._down = fc.nav.position_ned[2]
            return
        fc.pilot.hold_altitude(fc.nav, dt, self._down)
