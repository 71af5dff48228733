"""``QGC WPL 110`` waypoint files (MAVProxy, Mission Planner, QGC).

One header line, then one tab-separated line per item::

    INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X/LAT Y/LON Z/ALT AUTOCONTINUE

For ArduPilot line 0 (item 0) is home; the items are kept exactly as in the file.
"""

import math
from pathlib import Path

from gcs.errors import FileFormatError
from gcs.mission_item import MissionItem

__all__ = ["read_wpl", "write_wpl", "parse_wpl", "format_wpl", "WPL_HEADER"]

WPL_HEADER = "QGC WPL 110"
_FIELDS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4",
           "x", "y", "z", "autocontinue")
_INT_FIELDS = {"index", "current", "frame", "command", "autocontinue"}


def read_wpl(path):
    """Read a waypoint file into a list of `MissionItem`.

    Raises
    ------
    FileFormatError
        Names the line and field of the first problem.
    OSError
        If the file cannot be read.
    """
    return parse_wpl(Path(path).read_text(encoding="utf-8", errors="replace"), str(path))


def parse_wpl(text, path="<text>"):
    """Parse the text of a waypoint file (see `read_wpl`)."""
    lines = text.splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL"):
        raise FileFormatError(path, 1, "header", f"expected {WPL_HEADER!r}")
    version = lines[0].split()[-1]
    if version != "110":
        raise FileFormatError(path, 1, "header", f"unsupported version {version!r} (need 110)")
    items = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        parts = [p.strip() for p in parts if p.strip() != ""]
        if len(parts) != len(_FIELDS):
            raise FileFormatError(path, number, None,
                                  f"expected {len(_FIELDS)} fields, found {len(parts)}")
        values = {}
        for name, text_value in zip(_FIELDS, parts):
            values[name] = _parse_field(path, number, name, text_value)
        if values["index"] != len(items):
            raise FileFormatError(path, number, "index",
                                  f"expected {len(items)}, found {values['index']}")
        items.append(MissionItem(
            seq=values["index"], frame=values["frame"], command=values["command"],
            current=values["current"], autocontinue=values["autocontinue"],
            param1=values["param1"], param2=values["param2"], param3=values["param3"],
            param4=values["param4"], x=values["x"], y=values["y"], z=values["z"]))
    return items


def format_wpl(items):
    """The text of a waypoint file for `items` (renumbered from 0)."""
    out = [WPL_HEADER]
    for i, it in enumerate(items):
        fields = [i, it.current, it.frame, it.command, it.param1, it.param2, it.param3,
                  it.param4, it.x, it.y, it.z, it.autocontinue]
        out.append("\t".join(_format(v) for v in fields))
    return "\n".join(out) + "\n"


def write_wpl(path, items):
    """Write `items` as a ``QGC WPL 110`` file."""
    Path(path).write_text(format_wpl(items), encoding="utf-8")


def _parse_field(path, line, name, text):
    try:
        if name in _INT_FIELDS:
            value = float(text)
            if value != int(value):
                raise ValueError
            return int(value)
        return float(text)
    except ValueError:
        kind = "an integer" if name in _INT_FIELDS else "a number"
        raise FileFormatError(path, line, name, f"{text!r} is not {kind}") from None


def _format(value):
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isfinite(value) and value == int(value) and abs(value) < 1e16:
            return f"{value:.1f}"
        # repr is the shortest text that reads back to the same float: exact round trip
        return repr(value)
    return str(int(value))
