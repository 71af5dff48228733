"""Checks of what the user types: numbers in range, coordinates, mission fields, values.

Each parser returns the value or raises `InputError` with the message shown inline
under the field; nothing is sent to a vehicle until every field of a form passes.
"""

import math
import os
import re
from dataclasses import replace
from pathlib import Path

from gcs.excitation import ExcitationSpec, ExcitationSpecError
from gcs.link.codec import mavlink
from gcs.mission_item import is_global_frame
from gcs.services.param import (ParamEncoding, ParamValueError, encode_param_value,
                                is_integer_type)

__all__ = ["InputError", "parse_number", "parse_int", "parse_go_to", "parse_mission_fields",
           "parse_param_value", "MISSION_FIELDS", "command_number", "frame_number",
           "parse_excitation", "EXCITATION_FORM_FIELDS", "parse_output_path"]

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


def parse_output_path(text, field):
    """Where to save a download: None (blank: the current directory) or a `Path`.

    The path may be a directory or a file, and may not exist yet (the savers create
    missing directories), but what it would be written into must be a directory this
    process can write: checked before anything is transferred.

    Raises
    ------
    InputError
    """
    raw = (text or "").strip()
    if not raw:
        return None
    path = Path(raw).expanduser()
    base = path if path.is_dir() else path.parent
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise InputError(field, f"{base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise InputError(field, f"cannot write in {base}")
    return path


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


# the excitation form's fields: ExcitationSpec field → form field (its errors name these)
EXCITATION_FORM_FIELDS = {"axis": "axis", "level": "level", "signal": "signal",
                          "magnitude": "magnitude", "f_start_hz": "f_start", "f_stop_hz": "f_stop",
                          "record_s": "duration", "fade_in_s": "fade_in", "fade_out_s": "fade_out"}


class _SpecInputError(InputError):
    """An `ExcitationSpec` check: its message already names the field and the SID_ parameter."""

    def __init__(self, field, message):
        super().__init__(field, message)
        self.args = (message,)


def parse_excitation(texts, heli=True):
    """An `ExcitationSpec` from the form's texts (form field → text), checked.

    The numbers are parsed here; every consistency rule is `ExcitationSpec.sid_values`'s
    (the one the command line applies). A blank fade_in or fade_out takes the default.

    Raises
    ------
    InputError
    """
    numbers = {}
    for field in ("magnitude", "f_start_hz", "f_stop_hz", "record_s", "fade_in_s", "fade_out_s"):
        name = EXCITATION_FORM_FIELDS[field]
        text = (texts.get(name) or "").strip()
        optional = field in ("fade_in_s", "fade_out_s")
        numbers[field] = None if optional and not text else parse_number(text, name)
    spec = ExcitationSpec(axis=(texts.get("axis") or "").strip(),
                          level=(texts.get("level") or "").strip(),
                          signal=(texts.get("signal") or "").strip(), **numbers)
    try:
        spec.sid_values(heli, EXCITATION_FORM_FIELDS)
    except ExcitationSpecError as exc:
        raise _SpecInputError(EXCITATION_FORM_FIELDS.get(exc.field, exc.field), str(exc)) from None
    return spec
