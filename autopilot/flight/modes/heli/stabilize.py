"""STABILIZE (0): self-levelling with the pilot's collective.

There is no RC transmitter in skyloop, so the sticks are neutral: roll and
pitch level, heading held, and the throttle stick at mid, which on a
helicopter is the hover collective (``H_COL_HOVER``). In the air the vehicle
therefore holds attitude and roughly height, and drifts with the wind; on the
ground it idles (collective ``H_COL_LAND_MIN``), since mid stick is not a climb.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode

__all__ = ["Stabilize"]


class Stabilize(Mode):
    mode_number = 0
    name = "STABILIZE"

    def run(self, dt: float) -> None:
        fc = self.fc
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        fc.pilot.fly_level(fc.nav, dt, collective=fc.params.get("H_COL_HOVER"))
