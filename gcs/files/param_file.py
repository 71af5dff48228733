"""Parameter files: ArduPilot/MAVProxy ``.param``/``.parm`` and QGC ``.params``.

Read: one ``NAME VALUE`` per line, separated by a comma, tabs or spaces; ``#`` starts
a comment; QGC's tab-separated ``SYSID COMPID NAME VALUE TYPE`` lines are accepted too.
Write: MAVProxy style (``NAME VALUE``, name padded), Mission Planner (``NAME,VALUE``) or
QGC (``SYSID<tab>COMPID<tab>NAME<tab>VALUE<tab>TYPE`` under QGC's comment header: QGC's
loader reads only that form). Values are the shortest text that reads back to the same
float32, the value the vehicle holds.
"""

import math
import re
import struct
from pathlib import Path

from gcs.errors import FileFormatError

__all__ = ["read_param_file", "write_param_file", "parse_param_text", "format_param_text",
           "format_value", "style_for_path", "STYLES"]

STYLES = ("mavproxy", "missionplanner", "qgc")
# MAV_PARAM_TYPE for QGC's TYPE column: integral values as INT32, the rest REAL32
_QGC_INT32, _QGC_REAL32 = 6, 9

_NAME = re.compile(r"^[A-Za-z0-9_]{1,16}$")


def read_param_file(path):
    """Read a parameter file into an ordered name → value dict (int where integral text).

    Raises
    ------
    FileFormatError
        Names the line and field of the first problem (also duplicate names).
    OSError
        If the file cannot be read.
    """
    return parse_param_text(Path(path).read_text(encoding="utf-8", errors="replace"), str(path))


def parse_param_text(text, path="<text>"):
    """Parse parameter file text (see `read_param_file`)."""
    values = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = [p for p in re.split(r"[,\s]+", line) if p]
        if len(parts) == 5 and parts[0].isdigit() and parts[1].isdigit():
            parts = parts[2:4]  # QGC: sysid compid name value type
        if len(parts) != 2:
            raise FileFormatError(path, number, None,
                                  f"expected 'NAME VALUE', found {len(parts)} fields")
        name, value_text = parts
        if not _NAME.match(name):
            raise FileFormatError(path, number, "name",
                                  f"{name!r} is not a parameter name (1-16 of A-Z, 0-9, _)")
        if name in values:
            raise FileFormatError(path, number, "name", f"{name} appears twice")
        values[name] = _parse_value(path, number, value_text)
    return values


def style_for_path(path):
    """The style a file name asks for: QGC for ``.params``, MAVProxy otherwise."""
    return "qgc" if str(path).lower().endswith(".params") else "mavproxy"


def format_param_text(values, style="mavproxy", *, sort=True, types=None, system_id=1,
                      component_id=1):
    """File text for a name → value mapping (sorted by name unless ``sort`` is False).

    Parameters
    ----------
    values : mapping of str to int or float
    style : {"mavproxy", "missionplanner", "qgc"}
    types : mapping of str to int, optional
        MAV_PARAM_TYPE per name for QGC's TYPE column, which QGC checks against the
        vehicle's own (default: INT32 for integral values, REAL32 for the rest).
    system_id, component_id : int
        The vehicle columns of the QGC style.
    """
    if style not in STYLES:
        raise ValueError(f"unknown parameter file style {style!r} (one of {', '.join(STYLES)})")
    lines = []
    if style == "qgc":
        lines += [f"# Onboard parameters for Vehicle {system_id}", "#",
                  "# Vehicle-Id Component-Id Name Value Type"]
    for name in (sorted(values) if sort else values):
        value = values[name]
        text = format_value(value)
        if style == "qgc":
            integral = isinstance(value, int) and not isinstance(value, bool)
            kind = (types or {}).get(name, _QGC_INT32 if integral else _QGC_REAL32)
            lines.append(f"{system_id}\t{component_id}\t{name}\t{text}\t{kind}")
        elif style == "missionplanner":
            lines.append(f"{name},{text}")
        else:
            lines.append(f"{name:<16} {text}")
    return "\n".join(lines) + "\n"


def write_param_file(path, values, style="mavproxy", **options):
    """Write a parameter file (see `format_param_text` for the styles and options)."""
    Path(path).write_text(format_param_text(values, style, **options), encoding="utf-8")


def _parse_value(path, line, text):
    try:
        if re.fullmatch(r"[+-]?\d+", text):
            return int(text)
        value = float(text)
    except ValueError:
        raise FileFormatError(path, line, "value", f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise FileFormatError(path, line, "value", f"{text!r} is not a finite number")
    return value


def format_value(value):
    """The text of one value: integers as such, floats as the shortest float32 text."""
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        return repr(value)
    if value == int(value) and abs(value) < 1e9:
        return str(int(value))
    # the shortest text that reads back to the same float32 (what the vehicle holds)
    f32 = struct.unpack("<f", struct.pack("<f", value))[0]
    for digits in range(1, 10):
        text = f"{f32:.{digits}g}"
        if struct.unpack("<f", struct.pack("<f", float(text)))[0] == f32:
            return text
    return repr(f32)
