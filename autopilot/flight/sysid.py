"""Running an excitation in flight: start checks, the injected value, limits, the end.

:class:`SystemId` belongs to the :class:`~autopilot.flight.controller.FlightController`.
The helicopter's SYSTEMID mode (25) and the plane's aux function 184 start it; every
control step :meth:`SystemId.update` returns the :class:`Injection` the controllers
add at the chosen point (see :mod:`autopilot.flight.excitation.setup` for the axes).

Safety, as ArduPilot's SystemID and a little more:

* the set-up is checked before anything moves; a refusal names the parameter;
* the run aborts when the vehicle lands or is disarmed, when roll or pitch exceeds
  ``SID_ABORT_ANG`` (0: ``ANGLE_MAX`` on the helicopter as ArduPilot's lean-angle
  check, ``ROLL_LIMIT_DEG`` + 15° on the plane, whose turns use up to
  ``ROLL_LIMIT_DEG``), when the height leaves the start height
  by more than ``SID_ABORT_ALT``, on any mode change, and on command (aux 184 low);
* a limit or command abort fades the input out over :data:`ABORT_FADE_TIME` with a
  raised cosine; landing, disarming and a mode change stop it at once (the pilot or
  the failsafe has taken over);
* at the end (or after an abort's fade) the helicopter returns to the mode it was in
  when SYSTEMID was entered; STATUSTEXT reports the start, the end and any abort.

Signal time is counted in whole microseconds from the start, so it is exactly the
difference of the ``TimeUS`` stamps the on-board log writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from autopilot.flight.excitation.setup import Axis, SignalType, SystemIdSetup, axes_for, build_signal, \
    check_setup
from autopilot.flight.paramsets import BoundParams
from autopilot.interface import CommandOutcome, Outcome

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["Injection", "SystemId", "ABORT_FADE_TIME", "AUX_SYSTEMID"]

ABORT_FADE_TIME = 0.5   # s: raised-cosine fade of the input after a limit or command abort
PLANE_ANGLE_MARGIN = 15.0  # deg beyond ROLL_LIMIT_DEG: the plane banks up to the limit in turns
AUX_SYSTEMID = 184      # ArduPilot's RCx_OPTION / DO_AUX_FUNCTION number for SystemID
_INFO, _WARNING = 6, 4  # MAV_SEVERITY


@dataclass(frozen=True, slots=True)
class Injection:
    """What to add where, in SI units (rad, rad/s, normalised output, m).

    Attributes
    ----------
    level : str
        ``"angle"``, ``"rate"``, ``"mixer"`` or ``"altitude"``.
    channel : str
        As :attr:`~autopilot.flight.excitation.setup.Axis.channel`.
    value : float
    """

    level: str
    channel: str
    value: float


class SystemId:
    """One excitation at a time for one vehicle.

    Attributes
    ----------
    active : bool
        Running or fading out.
    run_id : int
        Increments at every start (the on-board log writes SIDS when it changes).
    setup : SystemIdSetup or None
        The parameters the current (or last) run started with.
    axis : Axis or None
    time : float
        Signal time of the last step (s).
    sample : float
        Last value injected, in the axis unit (what SIDD.Targ logs).
    frequency : float
        Instantaneous frequency of the last step (Hz).
    start_us : int
        Vehicle clock at the start (µs), signal time zero.
    result : str
        ``"finished"``, ``"aborted: <reason>"`` or ``""`` while running.
    """

    def __init__(self, fc: "FlightController"):
        self.fc = fc
        self._params = BoundParams(fc.params, SystemIdSetup, "SID_") if "SID_AXIS" in fc.params else None
        self.active = False
        self.run_id = 0
        self.setup: SystemIdSetup | None = None
        self.axis: Axis | None = None
        self.signal = None
        self.time = 0.0
        self.sample = 0.0
        self.frequency = 0.0
        self.start_us = 0
        self.result = ""
        self.owner_mode: int | None = None
        self.return_mode: int | None = None
        self._fading_since: float | None = None
        self._start_height = 0.0

    # -- starting -------------------------------------------------------------
    def check(self) -> str | None:
        """Why the current ``SID_*`` set-up cannot be flown now (None: it can)."""
        if self._params is None:
            return "SystemID parameters are not available on this vehicle"
        fc = self.fc
        loop_rate = 1.0 / fc.dt if fc.dt > 0.0 else 100.0
        return check_setup(self._params.value, fc.vehicle_type, fc.params, loop_rate)

    def start(self, owner_mode: int | None = None, return_mode: int | None = None) -> CommandOutcome:
        """Start the excitation the parameters describe, from this step on.

        Parameters
        ----------
        owner_mode : int, optional
            The mode that runs it (SYSTEMID); a change to any other mode aborts.
            ``None``: any mode change aborts.
        return_mode : int, optional
            Mode to switch back to at the end (helicopter: the mode before SYSTEMID).
        """
        fc = self.fc
        problem = self.check()
        if problem:
            return CommandOutcome(Outcome.DENIED, f"SystemID: {problem}")
        setup = self._params.value
        self.setup = setup
        self.axis = axes_for(fc.vehicle_type)[setup.axis]
        self.signal = build_signal(setup)
        self.start_us = _micros(fc.time)
        self.time = self.sample = 0.0
        self.frequency = self.signal.frequency(0.0)
        self.result = ""
        self.owner_mode, self.return_mode = owner_mode, return_mode
        self._fading_since = None
        self._start_height = -fc.nav.position_ned[2]
        self.active = True
        self.run_id += 1
        kind = SignalType.NAMES[setup.type]
        unit = f" {self.axis.unit}" if self.axis.unit else ""
        fc.log(_INFO, f"SystemID Starting: axis={setup.axis} ({self.axis.name}), {kind} "
                      f"{setup.f_start_hz:g}-{setup.f_stop_hz:g} Hz, {setup.magnitude:g}{unit}, "
                      f"{setup.t_rec:g} s")
        return CommandOutcome(Outcome.ACCEPTED)

    # -- every step -------------------------------------------------------------
    def update(self) -> Injection | None:
        """Advance to the current control step; the injection to apply, or None."""
        if not self.active:
            return None
        fc = self.fc
        now = fc.time
        t = (_micros(now) - self.start_us) * 1e-6
        self.time = t
        if self._fading_since is None:
            problem = self._limit_violation()
            if problem is not None:
                if problem[1]:
                    self.abort(problem[0], fade=True)
                else:
                    self.abort(problem[0], fade=False)
                    return None
            elif t > self.signal.duration:
                self._end("finished", _INFO, "SystemID Finished")
                return None
        value = self.signal.sample(t)
        if self._fading_since is not None:
            elapsed = now - self._fading_since
            if elapsed >= ABORT_FADE_TIME:
                self._end(self.result, _INFO, "SystemID stopped after fade-out")
                return None
            value *= 0.5 + 0.5 * math.cos(math.pi * elapsed / ABORT_FADE_TIME)
        self.sample = value
        self.frequency = self.signal.frequency(t)
        axis = self.axis
        return Injection(axis.level, axis.channel, axis.to_si(value))

    def abort(self, reason: str, fade: bool = True, return_back: bool = True) -> None:
        """Stop the run: fade out first (limits, command) or at once (mode change, landing).

        ``return_back`` False keeps the mode (the pilot chose a new one).
        """
        if not self.active or self._fading_since is not None:
            if not return_back:
                self.return_mode = None
            return
        if not return_back:
            self.return_mode = None
        self.result = f"aborted: {reason}"
        self.fc.log(_WARNING, f"SystemID aborted: {reason}")
        if fade:
            self._fading_since = self.fc.time
        else:
            self._end(self.result, None, "")

    def mode_changed(self, new_mode: int) -> None:
        """The controller switched to ``new_mode``: a run owned by another mode stops."""
        if self.active and new_mode != self.owner_mode:
            self.abort("mode change", fade=False, return_back=False)

    # -- internals ---------------------------------------------------------------
    def _limit_violation(self) -> tuple[str, bool] | None:
        """(reason, fade) of a violated limit, or None."""
        fc = self.fc
        if not fc.armed:
            return "disarmed", False
        if fc.landed:
            return "landed", False
        setup, nav = self.setup, fc.nav
        limit_deg = setup.abort_ang
        if limit_deg <= 0.0:
            limit_deg = (fc.params.get("ANGLE_MAX") if fc.vehicle_type == "heli"
                         else fc.params.get("ROLL_LIMIT_DEG") + PLANE_ANGLE_MARGIN)
        limit = math.radians(limit_deg)
        if fc.vehicle_type == "heli":
            lean = math.acos(max(-1.0, min(1.0, math.cos(nav.roll) * math.cos(nav.pitch))))
            if lean > limit:
                return f"lean {math.degrees(lean):.1f} deg beyond {limit_deg:g} deg", True
        else:
            worst = max(abs(nav.roll), abs(nav.pitch))
            if worst > limit:
                which = "roll" if abs(nav.roll) >= abs(nav.pitch) else "pitch"
                return f"{which} {math.degrees(worst):.1f} deg beyond {limit_deg:g} deg", True
        if setup.abort_alt > 0.0:
            change = -nav.position_ned[2] - self._start_height
            if abs(change) > setup.abort_alt:
                return f"height change {change:+.1f} m beyond SID_ABORT_ALT {setup.abort_alt:g} m", True
        return None

    def _end(self, result: str, severity: int | None, text: str) -> None:
        self.active = False
        self.result = result
        self.sample = 0.0
        self._fading_since = None
        if severity is not None:
            self.fc.log(severity, text)
        back = self.return_mode
        self.return_mode = None
        if back is not None and self.fc.mode.mode_number == self.owner_mode:
            self.fc.defer_mode(back, f"SystemID {result.split(':')[0]}")


def _micros(t: float) -> int:
    return int(round(t * 1e6))
