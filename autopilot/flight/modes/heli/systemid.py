"""SYSTEMID (25): hold the hover and inject the ``SID_*`` excitation (ArduCopter's mode 25).

Entered from a hover only (armed and flying); the set-up is checked first and a
refusal names the parameter. There is no RC transmitter, so instead of ArduCopter's
pilot sticks the mode holds the point where the vehicle can stop and the height it
had, with the position loops; the excitation is added at the point ``SID_AXIS``
chooses (angle, rate or mixer level), so what is recorded is the closed-loop
response, as in flight test. At the end, or after an abort, the vehicle returns to
the mode it came from (see :mod:`autopilot.flight.sysid`).
"""

from __future__ import annotations

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import Hold

__all__ = ["SystemId"]


class SystemId(Mode):
    mode_number = 25
    name = "SYSTEMID"
    requires_position = True
    allows_arming = False

    def enter(self) -> str | None:
        fc = self.fc
        if not fc.armed or fc.landed:
            return "enter SYSTEMID from a hover (the vehicle is landed)"
        problem = fc.sysid.check()
        if problem:
            return problem
        self._hold = Hold(fc)
        self._hold.start()
        previous = fc.mode.mode_number
        return_mode = previous if previous != self.mode_number else fc.registry.default
        started = fc.sysid.start(owner_mode=self.mode_number, return_mode=return_mode)
        return None if started.ok else started.reason

    def run(self, dt: float) -> None:
        fc = self.fc
        injection = fc.sysid.update()
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        fc.pilot.fly_to(fc.nav, dt, self._hold.point, injection=injection)

    def exit(self) -> None:
        if self.fc.sysid.active:
            # the new mode was chosen by the pilot (or a failsafe): no return to the old one
            self.fc.sysid.abort("mode change", fade=False, return_back=False)

    def nav_target(self):
        return self._hold.point
