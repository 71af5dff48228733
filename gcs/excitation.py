"""Running a system-identification excitation on a vehicle through MAVLink.

One concern: describe the input (`ExcitationSpec`), check it before anything is sent,
fly it and report how it ended. Both front ends use it: ``gcs excite`` (the command
line) and the app's Tune screen.

Steps of `run_excitation`: set the ``SID_*`` parameters (each verified by the
vehicle's echo; ``SID_AXIS`` last, as it enables the rest), start the input
(helicopter: mode SYSTEMID 25; plane: MAV_CMD_DO_AUX_FUNCTION 184 high), follow its
progress by the vehicle's own clock (``time_boot_ms``, so a simulator's speed-up
shows as it flies), and wait for the vehicle's "SystemID Finished" or "SystemID
aborted: <reason>" STATUSTEXT.

`abort_excitation` sends aux function 184 low on either vehicle: the autopilot fades
the input out (0.5 s raised cosine) and a helicopter then returns to the mode it
came from. A mode change would abort too, but at once and without the fade.

Axes (``SID_AXIS``, numbered as ArduPilot's and the autopilot's
``autopilot/flight/excitation/setup.py``; the ground station cannot import it and
keeps this copy of the table): helicopter ``roll``, ``pitch``, ``yaw`` at ``angle``
(1–3), ``rate`` (7–9) or ``mixer`` (10–12) level and ``collective`` (13, mixer);
plane ``aileron`` and ``elevator`` at ``angle`` (24–25: bank, pitch demand), ``rate``
(26–27) or ``mixer`` (20–21) level, ``rudder`` at ``rate`` (28: yaw-rate demand) or
``mixer`` (22), and ``altitude`` (23, the height demand). Without a level a
helicopter is excited at the rate loop and a plane at the mixer (its surfaces, as
before the plane had angle and rate axes). ``SID_MAGNITUDE`` is in the axis's unit:
deg (angle), deg/s (rate and the heli's yaw "angle" axis, which moves the heading
target at a rate), −1..1 of travel (mixer), m (altitude).
"""

import math
import re
from dataclasses import dataclass

from gcs.errors import GcsError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.services.command import CommandError

__all__ = [
    "ExcitationSpec", "ExcitationOutcome", "ExcitationSpecError", "ExcitationRefused", "SIGNAL_TYPES",
    "HELI_AXES", "PLANE_AXES", "resolve_axis", "input_levels", "default_level", "magnitude_unit",
    "run_excitation",
    "abort_excitation", "SYSTEMID_MODE", "AUX_SYSTEMID",
]

SIGNAL_TYPES = {"chirp": 0, "sweep": 1, "doublet": 2, "3211": 3}  # SID_TYPE
HELI_AXES = ("roll", "pitch", "yaw", "collective")
PLANE_AXES = ("aileron", "elevator", "rudder", "altitude")
SYSTEMID_MODE = 25   # ArduCopter's SYSTEMID mode
AUX_SYSTEMID = 184   # ArduPilot's RCx_OPTION / DO_AUX_FUNCTION number for SystemID
_AUX_LOW, _AUX_HIGH = 0, 2
_HELI_NUMBERS = {
    ("roll", "angle"): 1, ("pitch", "angle"): 2, ("yaw", "angle"): 3,
    ("roll", "rate"): 7, ("pitch", "rate"): 8, ("yaw", "rate"): 9,
    ("roll", "mixer"): 10, ("pitch", "mixer"): 11, ("yaw", "mixer"): 12, ("collective", "mixer"): 13,
}
_PLANE_NUMBERS = {
    ("aileron", "mixer"): 20, ("elevator", "mixer"): 21, ("rudder", "mixer"): 22,
    ("altitude", "altitude"): 23, ("aileron", "angle"): 24, ("elevator", "angle"): 25,
    ("aileron", "rate"): 26, ("elevator", "rate"): 27, ("rudder", "rate"): 28,
}
_LEVEL_ORDER = ("angle", "rate", "mixer", "altitude")
_MIXER = "-1..1"
_UNITS = {1: "deg", 2: "deg", 3: "deg/s", 4: "deg", 5: "deg", 6: "deg/s",
          7: "deg/s", 8: "deg/s", 9: "deg/s", 10: _MIXER, 11: _MIXER, 12: _MIXER, 13: _MIXER,
          20: _MIXER, 21: _MIXER, 22: _MIXER, 23: "m", 24: "deg", 25: "deg",
          26: "deg/s", 27: "deg/s", 28: "deg/s"}
_PARAMS = {"axis": "SID_AXIS", "signal": "SID_TYPE", "magnitude": "SID_MAGNITUDE",
           "f_start_hz": "SID_F_START_HZ", "f_stop_hz": "SID_F_STOP_HZ", "record_s": "SID_T_REC",
           "fade_in_s": "SID_T_FADE_IN", "fade_out_s": "SID_T_FADE_OUT",
           "abort_angle_deg": "SID_ABORT_ANG", "abort_alt_m": "SID_ABORT_ALT"}
_END = re.compile(r"^SystemID (Finished|aborted|stopped)", re.IGNORECASE)
_REASON_WAIT = 0.5  # s to wait for the vehicle's STATUSTEXT after a refusal


class ExcitationSpecError(GcsError, ValueError):
    """The spec does not describe an excitation this vehicle can fly.

    Attributes
    ----------
    field : str
        The `ExcitationSpec` field at fault (its front end maps it to a form field or
        an option); the message names the front end's label and the SID_ parameter.
    """

    def __init__(self, field, message):
        self.field = field
        super().__init__(message)


class ExcitationRefused(GcsError):
    """The vehicle refused to start the input; `reason` is its answer (and STATUSTEXT)."""

    def __init__(self, reason):
        self.reason = reason
        super().__init__(f"excitation refused: {reason}")


def input_levels(axis, heli):
    """Where `axis` (a name) can be injected, in the order angle, rate, mixer.

    Heli roll, pitch, yaw and the plane's aileron and elevator: angle, rate, mixer;
    the plane's rudder: rate, mixer; the collective: mixer; the plane's altitude axis
    moves the height demand (level ``altitude``). An unknown name has none.
    """
    name = str(axis).strip().lower()
    numbers = _HELI_NUMBERS if heli else _PLANE_NUMBERS
    levels = {level for (n, level) in numbers if n == name}
    return tuple(level for level in _LEVEL_ORDER if level in levels)


def default_level(axis, heli):
    """The level `axis` is excited at when none is chosen (None for an unknown name).

    A helicopter's rate loop (ArduPilot's advice for identification data); a plane's
    surfaces (its mixer, the bare airframe); the only level where there is one.
    """
    levels = input_levels(axis, heli)
    preferred = "rate" if heli else "mixer"
    return preferred if preferred in levels else (levels[0] if levels else None)


def resolve_axis(axis, level, heli, labels=None):
    """SID_AXIS number for `axis` (name or number) on a helicopter (`heli`) or plane.

    `level` (angle, rate, mixer; None: `default_level`) matters for the axes that have
    more than one (`input_levels`); `labels` as in `ExcitationSpec.sid_values`.

    Raises
    ------
    ExcitationSpecError
    """
    names = _labels(labels)
    label = names["axis"]
    text = str(axis).strip().lower()
    if text.isdigit():
        return int(text)
    levels = input_levels(text, heli)
    if not levels:
        if heli and input_levels(text, False):
            raise ExcitationSpecError("axis", f"{label} (SID_AXIS) {axis}: a plane axis; a helicopter "
                                              "has roll, pitch, yaw, collective")
        if heli:
            raise ExcitationSpecError("axis", f"{label} (SID_AXIS) {axis!r} unknown; choose roll, "
                                              "pitch, yaw or collective")
        raise ExcitationSpecError("axis", f"{label} (SID_AXIS) {axis!r} unknown for a plane; choose "
                                          "aileron, elevator, rudder, altitude")
    if not level or len(levels) == 1:
        # an axis with one level takes it whatever level a form or option still shows
        level = default_level(text, heli)
    if level not in levels:
        raise ExcitationSpecError("level", f"{names['level']} {level!r} unknown for {text}; "
                                           f"choose {_either(levels)}")
    return (_HELI_NUMBERS if heli else _PLANE_NUMBERS)[(text, level)]


def _either(words):
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


def magnitude_unit(axis_number):
    """Unit of ``SID_MAGNITUDE`` on SID_AXIS `axis_number` (``""`` if unknown here)."""
    return _UNITS.get(axis_number, "")


@dataclass(frozen=True)
class ExcitationSpec:
    """One excitation, as the user asks for it (units as the ``SID_*`` parameters).

    Attributes
    ----------
    axis : str or int
        Axis name (see the module docstring) or the SID_AXIS number.
    level : str or None
        ``angle``, ``rate`` or ``mixer``: injection point of heli roll/pitch/yaw and the
        plane's aileron/elevator (angle, rate, mixer) and rudder (rate, mixer); None:
        `default_level` (helicopter rate, plane mixer).
    signal : str
        A key of `SIGNAL_TYPES`.
    magnitude : float
        In the axis's unit (`magnitude_unit`).
    f_start_hz, f_stop_hz : float
    record_s : float
        SID_T_REC, the whole input.
    fade_in_s, fade_out_s : float or None
        None: 10 % of `record_s` (at most 5 s) and 5 % (at most 2 s).
    abort_angle_deg, abort_alt_m : float or None
        None: the vehicle's current ``SID_ABORT_ANG`` / ``SID_ABORT_ALT``.
    """

    axis: object
    level: str = None
    signal: str = "chirp"
    magnitude: float = 0.0
    f_start_hz: float = 0.5
    f_stop_hz: float = 5.0
    record_s: float = 60.0
    fade_in_s: float = None
    fade_out_s: float = None
    abort_angle_deg: float = None
    abort_alt_m: float = None

    @property
    def fade_in(self):
        """SID_T_FADE_IN to set, s."""
        return min(5.0, 0.1 * self.record_s) if self.fade_in_s is None else self.fade_in_s

    @property
    def fade_out(self):
        """SID_T_FADE_OUT to set, s."""
        return min(2.0, 0.05 * self.record_s) if self.fade_out_s is None else self.fade_out_s

    def axis_number(self, heli, labels=None):
        """The SID_AXIS number on a helicopter (`heli`) or plane (see `resolve_axis`)."""
        return resolve_axis(self.axis, self.level, heli, labels)

    def sid_values(self, heli, labels=None):
        """The ``SID_*`` values to set (name → value, SID_AXIS last), checked for consistency.

        Parameters
        ----------
        heli : bool
        labels : dict, optional
            Field name → what the user calls it (``--f0``, ``f_start``); default the
            field names. Errors read "<label> (<SID_ parameter>) ...".

        Raises
        ------
        ExcitationSpecError
            For the first field that fails; the vehicle still applies its own limits
            (e.g. ``ANGLE_MAX``) when the input starts.
        """
        names = _labels(labels)

        def say(field, text):
            return f"{names[field]} ({_PARAMS[field]}) {text}"

        def bad(field, text):
            return ExcitationSpecError(field, say(field, text))

        axis = self.axis_number(heli, labels)
        if self.signal not in SIGNAL_TYPES:
            raise bad("signal", f"{self.signal!r} unknown; choose {', '.join(SIGNAL_TYPES)}")
        for field in ("record_s", "magnitude", "f_start_hz", "f_stop_hz", "fade_in_s", "fade_out_s",
                      "abort_angle_deg", "abort_alt_m"):
            value = getattr(self, field)
            if value is not None and not math.isfinite(value):
                raise bad(field, f"must be a finite number, got {value!r}")
        if not self.record_s > 0:
            raise bad("record_s", f"must be positive, got {self.record_s:g}")
        if not self.magnitude > 0:
            raise bad("magnitude", f"must be positive, got {self.magnitude:g}")
        unit = magnitude_unit(axis)
        if unit == _MIXER and self.magnitude > 1.0:
            raise bad("magnitude", f"{self.magnitude:g} beyond 1: on SID_AXIS {axis} (mixer) it is a "
                                   "fraction of full travel")
        if not self.f_start_hz > 0:
            raise bad("f_start_hz", f"must be positive, got {self.f_start_hz:g}")
        if not self.f_start_hz < self.f_stop_hz:
            # marks f_stop: the usual slip is a stop frequency typed too low
            below = f"{self.f_start_hz:g} must be below {say('f_stop_hz', '')}{self.f_stop_hz:g}"
            raise ExcitationSpecError("f_stop_hz", say("f_start_hz", below))
        fade_in, fade_out = self.fade_in, self.fade_out
        for field, value in (("fade_in_s", fade_in), ("fade_out_s", fade_out)):
            if value < 0:
                raise bad(field, f"must not be negative, got {value:g}")
        if fade_in + fade_out > self.record_s:
            raise bad("fade_in_s", f"+ {say('fade_out_s', '')}{fade_in:g} + {fade_out:g} s exceed "
                                   f"{say('record_s', '')}{self.record_s:g} s")
        if self.signal in ("chirp", "sweep"):
            # ArduPilot dwells two cycles at the start frequency before sweeping
            dwell = 2.0 / self.f_start_hz
            if not self.record_s > dwell:
                raise bad("record_s", f"{self.record_s:g} s must exceed the {dwell:g} s dwell (two "
                                      f"cycles of {say('f_start_hz', '')}{self.f_start_hz:g} Hz)")
        for field in ("abort_angle_deg", "abort_alt_m"):
            value = getattr(self, field)
            if value is not None and value < 0:
                raise bad(field, f"must not be negative, got {value:g}")
        values = {
            "SID_TYPE": SIGNAL_TYPES[self.signal], "SID_MAGNITUDE": self.magnitude,
            "SID_F_START_HZ": self.f_start_hz, "SID_F_STOP_HZ": self.f_stop_hz,
            "SID_T_REC": self.record_s, "SID_T_FADE_IN": fade_in, "SID_T_FADE_OUT": fade_out,
        }
        if self.abort_angle_deg is not None:
            values["SID_ABORT_ANG"] = self.abort_angle_deg
        if self.abort_alt_m is not None:
            values["SID_ABORT_ALT"] = self.abort_alt_m
        values["SID_AXIS"] = axis  # last: the axis enables the rest
        return values

    def summary(self, heli):
        """One line for confirmations and logs (call `sid_values` first)."""
        axis = self.axis_number(heli)
        unit = magnitude_unit(axis)
        level = self.level if self.level is not None else default_level(self.axis, heli)
        where = str(self.axis) if str(self.axis).isdigit() else \
            f"{self.axis}{f' {level}' if len(input_levels(self.axis, heli)) > 1 else ''}"
        return (f"{self.signal} {self.f_start_hz:g}-{self.f_stop_hz:g} Hz, {self.magnitude:g}"
                f"{f' {unit}' if unit else ''} on {where} (SID_AXIS {axis}), {self.record_s:g} s")


def _labels(labels):
    names = {f: f for f in ("axis", "level", *_PARAMS)}
    names.update(labels or {})
    return names


@dataclass(frozen=True)
class ExcitationOutcome:
    """How an excitation ended.

    Attributes
    ----------
    axis : int
        SID_AXIS flown.
    result : str
        ``finished``, ``aborted: <reason>`` (the vehicle's words) or ``stopped ...``.
    elapsed_s : float or None
        Vehicle clock from the start to the end report, s.
    """

    axis: int
    result: str
    elapsed_s: float = None

    @property
    def finished(self):
        """True when the input ran to its end."""
        return self.result == "finished"


async def run_excitation(vehicle, spec, progress=None, timeout=None, note=None):
    """Fly `spec` on `vehicle` and wait for its end; returns the `ExcitationOutcome`.

    Parameters
    ----------
    vehicle : gcs.vehicle.Vehicle
    spec : ExcitationSpec
    progress : callable, optional
        ``progress(elapsed_s, record_s)`` whenever the vehicle's clock moves during
        the run (elapsed may pass record_s by the last report's latency).
    timeout : float, optional
        Wall-clock limit for the end to be reported, s (default 3 × record + 60 s).
    note : callable, optional
        ``note(text)`` for each step: every parameter as echoed, the start.

    Raises
    ------
    ExcitationSpecError
        Before anything is sent.
    ExcitationRefused
        The vehicle would not start (its STATUSTEXT reason included).
    GcsError
        A parameter not confirmed, no end within `timeout`, or the link lost.
    """
    heli = vehicle.is_copter
    values = spec.sid_values(heli)
    say = note or (lambda text: None)
    for name in values:
        # a set needs the type: read them all first, so a read's late duplicate answer
        # arrives while another name is read, never as a stale "echo" of its own set
        if name not in vehicle.params.cache:
            await vehicle.params.read(name)
    for name, value in values.items():
        param = await vehicle.params.set(name, value)
        say(f"{param.name} = {param.value:g}")
    since = vehicle.channel.now()
    try:
        if heli:
            await vehicle.commands.set_mode_number(SYSTEMID_MODE)
        else:
            await vehicle.commands.send_long(mavlink.MAV_CMD_DO_AUX_FUNCTION, AUX_SYSTEMID, _AUX_HIGH)
    except CommandError as exc:
        said = await _vehicle_reasons(vehicle, since)
        raise ExcitationRefused(f"{exc}" + (f"; vehicle says: {' / '.join(said)}" if said else ""))
    axis = values["SID_AXIS"]
    say(f"excitation started on SID_AXIS {axis} ({spec.signal}, {spec.f_start_hz:g}-{spec.f_stop_hz:g} Hz, "
        f"{spec.record_s:g} s)")
    limit = timeout if timeout is not None else 3.0 * spec.record_s + 60.0
    return await _wait_end(vehicle, since, axis, spec.record_s, limit, progress)


async def abort_excitation(vehicle):
    """Ask `vehicle` to stop its excitation (aux 184 low); returns the `CommandAck`.

    Accepted also when nothing runs. The end itself is the vehicle's "SystemID
    aborted: stopped by aux switch", which a running `run_excitation` reports.

    Raises
    ------
    CommandError
    """
    return await vehicle.commands.send_long(mavlink.MAV_CMD_DO_AUX_FUNCTION, AUX_SYSTEMID, _AUX_LOW)


async def _wait_end(vehicle, since, axis, record_s, timeout, progress):
    started = [vehicle.state.time_boot]
    last = [None]
    ends = []

    def ended(state):
        for t in state.status_texts:
            if t.time >= since and _END.match(t.text):
                ends.append((t.text, state.time_boot))
                return True
        now = state.time_boot
        if now is not None and now != last[0]:
            if started[0] is None:
                started[0] = now
            last[0] = now
            if progress is not None:
                progress(max(0.0, now - started[0]), record_s)
        return False

    try:
        await vehicle.wait_for(ended, timeout, "the end of the excitation")
    except OperationTimeout:
        raise GcsError(f"no end of the excitation reported within {timeout:g} s") from None
    text, at = ends[0]
    result = "finished" if text.lower().startswith("systemid finished") else text[len("SystemID "):]
    elapsed = at - started[0] if at is not None and started[0] is not None else None
    return ExcitationOutcome(axis, result, elapsed)


async def _vehicle_reasons(vehicle, since):
    def warnings(s):
        return [t.text for t in s.status_texts
                if t.time >= since and t.severity <= mavlink.MAV_SEVERITY_WARNING]

    try:
        await vehicle.wait_for(warnings, _REASON_WAIT, "the vehicle's reason")
    except GcsError:
        pass
    return warnings(vehicle.state)
