"""FBWA (5): fly-by-wire with the attitude stabilised.

Neutral sticks (no RC transmitter): wings level, pitch level and the throttle
stick at cruise (``TECS_THR_CRUISE``); the plane holds its wings level and
settles on whatever climb or descent that trim gives.
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode

__all__ = ["Fbwa"]


class Fbwa(Mode):
    mode_number = 5
    name = "FBWA"

    def run(self, dt: float) -> None:
        fc = self.fc
        fc.pilot.fly_attitude(fc.nav, dt, 0.0, 0.0, fc.pilot.tecs.params.thr_cruise)
