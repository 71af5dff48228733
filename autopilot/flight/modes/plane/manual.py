"""MANUAL (0): the pilot's sticks straight to the surfaces.

There is no RC transmitter in skyloop, so the sticks are neutral: surfaces
centred and the throttle stick at cruise (``TECS_THR_CRUISE``); the plane flies
on its own trim and drifts off.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode

__all__ = ["Manual"]


class Manual(Mode):
    mode_number = 0
    name = "MANUAL"

    def run(self, dt: float) -> None:
        self.fc.pilot.manual(self.fc.nav)
