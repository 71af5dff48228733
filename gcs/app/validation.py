"""Checks of what the user types: numbers in range, coordinates, mission fields, values.

Each parser returns the value or raises `InputError` with the message shown inline
under the field; nothing is sent to a vehicle until every field of a form passes.
"""

import math
import re
from dataclasses import dataclass, replace

from gcs.link.codec import mavlink
from gcs.mission_item import is_global_frame
from gcs.services.param import (ParamEncoding, ParamValueError, encode_param_value,
                                is_integer_type)

__all__ = ["InputError", "parse_number", "parse_int", "parse_go_to", "parse_mission_fields",
           "parse_param_value", "MISSION_FIELDS", "command_number", "frame_number",
           "ExcitationRequest", "parse_excitation", "EXCITATION_AXES", "EXCITATION_SIGNALS"]

# editable fields of a mission item, in form order
MISSION_FIELDS = ("command", "frame", "param1", "param2", "param3", "param4", "x", "y", "z")


class InputError(ValueError):
    """What is wrong with one field, worded for the user.

    Parameters
    ----------
    field : str
        The field's name.
    message : str
    """

    def __init__(self, field, message):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def parse_number(text, field, low=-math.inf, high=math.inf, allow_nan=False):
    """A finite float in [low, high] from `text`.

    Raises
    ------
    InputError
    """
    raw = (text or "").strip()
    if not raw:
        raise InputError(field, "required")
    try:
        value = float(raw)
    except ValueError:
        raise InputError(field, f"{raw!r} is not a number") from None
    if math.isnan(value) and allow_nan:
        return value
    if not math.isfinite(value):
        raise InputError(field, f"{raw!r} is not a finite number")
    if not low <= value <= high:
        raise InputError(field, f"{value:g} is out of range [{low:g}, {high:g}]")
    return value


def parse_int(text, field, low=-(2 ** 31), high=2 ** 31 - 1):
    """An integer in [low, high] from `text`.

    Raises
    ------
    InputError
    """
    raw = (text or "").strip()
    if not re.fullmatch(r"[+-]?\d+", raw):
        raise InputError(field, f"{raw!r} is not a whole number" if raw else "required")
    value = int(raw)
    if not low <= value <= high:
        raise InputError(field, f"{value} is out of range [{low}, {high}]")
    return value


def parse_go_to(text):
    """``LAT, LON, ALT`` (degrees, degrees, metres above home) for a guided go-to.

    Raises
    ------
    InputError
    """
    parts = [p for p in re.split(r"[,\s]+", (text or "").strip()) if p]
    if len(parts) != 3:
        raise InputError("target", "expected 'LAT, LON, ALT' (degrees, degrees, metres)")
    lat = parse_number(parts[0], "latitude", -90.0, 90.0)
    lon = parse_number(parts[1], "longitude", -180.0, 180.0)
    alt = parse_number(parts[2], "altitude", -100.0, 10000.0)
    return lat, lon, alt


def command_number(text):
    """MAV_CMD from a number or a name (``NAV_WAYPOINT``, ``MAV_CMD_NAV_LAND``).

    Raises
    ------
    InputError
    """
    return _enum_number(text, "command", "MAV_CMD", "MAV_CMD_")


def frame_number(text):
    """MAV_FRAME from a number or a name (``GLOBAL_RELATIVE_ALT``).

    Raises
    ------
    InputError
    """
    return _enum_number(text, "frame", "MAV_FRAME", "MAV_FRAME_")


def _enum_number(text, field, enum, prefix):
    raw = (text or "").strip().upper()
    entries = mavlink.enums[enum]
    if re.fullmatch(r"\d+", raw):
        number = int(raw)
        if number in entries and not entries[number].name.endswith("ENUM_END"):
            return number
        raise InputError(field, f"{number} is not a known {enum}")
    name = raw if raw.startswith(prefix) else prefix + raw
    for number, entry in entries.items():
        if entry.name == name and not name.endswith("ENUM_END"):
            return number
    raise InputError(field, f"{text.strip()!r} is not a known {enum}" if raw else "required")


def parse_mission_fields(item, texts):
    """A copy of `item` with the fields of `texts` (name → text), all checked.

    Latitude/longitude must be in range for global frames; parameters may be ``nan``.

    Raises
    ------
    InputError
        For the first field that fails (in `MISSION_FIELDS` order).
    """
    values = {}
    values["command"] = command_number(texts.get("command", str(item.command)))
    values["frame"] = frame_number(texts.get("frame", str(item.frame)))
    for name in ("param1", "param2", "param3", "param4"):
        values[name] = parse_number(texts.get(name, repr(getattr(item, name))), name,
                                    allow_nan=True)
    if is_global_frame(values["frame"]):
        values["x"] = parse_number(texts.get("x", repr(item.x)), "x", -90.0, 90.0)
        values["y"] = parse_number(texts.get("y", repr(item.y)), "y", -180.0, 180.0)
    else:
        values["x"] = parse_number(texts.get("x", repr(item.x)), "x")
        values["y"] = parse_number(texts.get("y", repr(item.y)), "y")
    values["z"] = parse_number(texts.get("z", repr(item.z)), "z", -1000.0, 100000.0)
    return replace(item, **values)


def parse_param_value(text, param):
    """The value to set for a `Param` from `text`, checked against its MAVLink type.

    Raises
    ------
    InputError
    """
    field = param.name
    if is_integer_type(param.type):
        value = parse_int(text, field)
    else:
        value = parse_number(text, field, -3.4028234e38, 3.4028234e38)
    try:
        encode_param_value(value, param.type, ParamEncoding.C_CAST)
    except ParamValueError as exc:
        raise InputError(field, str(exc)) from None
    return value


# excitation form: axis and signal choices (the names later issues' SID_* params use)
EXCITATION_AXES = ("roll", "pitch", "yaw", "collective", "throttle")
EXCITATION_SIGNALS = ("chirp", "doublet", "3211", "multisine")


@dataclass(frozen=True)
class ExcitationRequest:
    """A checked excitation request from the tuning form.

    Attributes
    ----------
    axis, signal : str
    magnitude : float
        Fraction of full command, 0..1.
    f_start, f_stop : float
        Hz (chirp and multisine).
    duration, fade : float
        s.
    """

    axis: str
    signal: str
    magnitude: float
    f_start: float
    f_stop: float
    duration: float
    fade: float


def parse_excitation(texts):
    """An `ExcitationRequest` from the form's texts (name → text).

    Raises
    ------
    InputError
    """
    axis = (texts.get("axis") or "").strip()
    if axis not in EXCITATION_AXES:
        raise InputError("axis", f"choose one of {', '.join(EXCITATION_AXES)}")
    signal = (texts.get("signal") or "").strip()
    if signal not in EXCITATION_SIGNALS:
        raise InputError("signal", f"choose one of {', '.join(EXCITATION_SIGNALS)}")
    magnitude = parse_number(texts.get("magnitude"), "magnitude", 0.001, 1.0)
    f_start = parse_number(texts.get("f_start"), "f_start", 0.01, 50.0)
    f_stop = parse_number(texts.get("f_stop"), "f_stop", 0.01, 50.0)
    if signal in ("chirp", "multisine") and f_stop <= f_start:
        raise InputError("f_stop", f"must be above f_start ({f_start:g} Hz)")
    duration = parse_number(texts.get("duration"), "duration", 1.0, 600.0)
    fade = parse_number(texts.get("fade"), "fade", 0.0, 60.0)
    if 2 * fade >= duration:
        raise InputError("fade", f"fade in + out must be shorter than the duration ({duration:g} s)")
    return ExcitationRequest(axis, signal, magnitude, f_start, f_stop, duration, fade)
