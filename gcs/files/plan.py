"""QGroundControl ``.plan`` files (JSON): mission, geofence and rally points.

Only ``SimpleItem`` mission items are supported (a ``ComplexItem`` such as a survey
needs QGC to expand it); they raise a `FileFormatError` naming the item.
"""

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from gcs.errors import FileFormatError
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem, MissionType, renumber

__all__ = ["Plan", "read_plan", "write_plan", "parse_plan", "format_plan"]

_FENCE_POLYGON_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
_FENCE_POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
_FENCE_CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
_FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


@dataclass
class Plan:
    """The content of a .plan file.

    Attributes
    ----------
    items : list of MissionItem
        Mission items, without home.
    home : tuple of float or None
        Planned home (latitude deg, longitude deg, altitude m AMSL).
    fence : list of MissionItem
        Fence items (mission_type 1).
    rally : list of MissionItem
        Rally points (mission_type 2).
    vehicle_type, firmware_type : int
        MAV_TYPE and MAV_AUTOPILOT as QGC stores them.
    cruise_speed, hover_speed : float
        m/s.
    """

    items: list = field(default_factory=list)
    home: tuple = None
    fence: list = field(default_factory=list)
    rally: list = field(default_factory=list)
    vehicle_type: int = mavlink.MAV_TYPE_HELICOPTER
    firmware_type: int = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    cruise_speed: float = 15.0
    hover_speed: float = 5.0

    def mission_items(self, with_home=True):
        """Items to upload; ArduPilot expects home as item 0 (QGC adds it the same way)."""
        items = list(self.items)
        if with_home:
            lat, lon, alt = self.home if self.home is not None else (0.0, 0.0, 0.0)
            items.insert(0, MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, command=mavlink.MAV_CMD_NAV_WAYPOINT,
                                        current=0, autocontinue=1, x=lat, y=lon, z=alt))
        return renumber(items)

    @classmethod
    def from_mission_items(cls, items, home_first=True, **kwargs):
        """A plan from items downloaded from ArduPilot (item 0 is home if `home_first`)."""
        items = list(items)
        home = None
        if home_first and items:
            h = items.pop(0)
            home = (h.x, h.y, h.z)
        return cls(items=renumber(items), home=home, **kwargs)


def read_plan(path):
    """Read a .plan file.

    Raises
    ------
    FileFormatError
        Names the line (for JSON syntax errors) or the item and field.
    OSError
        If the file cannot be read.
    """
    return parse_plan(Path(path).read_text(encoding="utf-8", errors="replace"), str(path))


def parse_plan(text, path="<text>"):
    """Parse the text of a .plan file (see `read_plan`)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FileFormatError(path, exc.lineno, None, f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise FileFormatError(path, None, None, "JSON nested too deeply") from None
    try:
        return _parse_doc(doc, path)
    except (TypeError, ValueError, AttributeError, KeyError, IndexError, OverflowError) as exc:
        if isinstance(exc, FileFormatError):
            raise
        # valid JSON of a shape no check above foresaw (found by fuzzing): still one line
        raise FileFormatError(path, None, None,
                              f"unexpected plan structure ({type(exc).__name__}: {exc})") from None


def _parse_doc(doc, path):
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise FileFormatError(path, None, "fileType", "not a QGC plan (fileType must be 'Plan')")
    mission = _require(path, doc, "mission", dict, "mission")
    raw_items = _require(path, mission, "items", list, "mission.items")
    items = [_parse_item(path, i, raw) for i, raw in enumerate(raw_items)]
    home = mission.get("plannedHomePosition")
    if home is not None:
        if not (isinstance(home, list) and len(home) == 3 and all(_is_number(v) for v in home)):
            raise FileFormatError(path, None, "mission.plannedHomePosition",
                                  "expected [latitude, longitude, altitude]")
        home = tuple(float(v) for v in home)
    plan = Plan(items=renumber(items), home=home,
                vehicle_type=int(mission.get("vehicleType", mavlink.MAV_TYPE_HELICOPTER)),
                firmware_type=int(mission.get("firmwareType", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)),
                cruise_speed=float(mission.get("cruiseSpeed", 15.0)),
                hover_speed=float(mission.get("hoverSpeed", 5.0)))
    plan.fence = _parse_fence(path, doc.get("geoFence") or {})
    plan.rally = _parse_rally(path, doc.get("rallyPoints") or {})
    return plan


def format_plan(plan):
    """The JSON text of a .plan file."""
    items = []
    for i, it in enumerate(plan.items):
        items.append({
            "type": "SimpleItem", "autoContinue": bool(it.autocontinue), "command": it.command,
            "doJumpId": i + 1, "frame": it.frame, "params": [_json_number(v) for v in it.params],
        })
    doc = {
        "fileType": "Plan", "groundStation": "skyloop", "version": 1,
        "mission": {
            "version": 2, "firmwareType": plan.firmware_type, "vehicleType": plan.vehicle_type,
            "cruiseSpeed": plan.cruise_speed, "hoverSpeed": plan.hover_speed, "items": items,
            "plannedHomePosition": list(plan.home) if plan.home is not None else [0, 0, 0],
        },
        "geoFence": _format_fence(plan.fence),
        "rallyPoints": {"version": 2, "points": [[p.x, p.y, p.z] for p in plan.rally]},
    }
    return json.dumps(doc, indent=4) + "\n"


def write_plan(path, plan):
    """Write `plan` as a .plan file."""
    Path(path).write_text(format_plan(plan), encoding="utf-8")


def _parse_item(path, index, raw):
    where = f"mission.items[{index}]"
    if not isinstance(raw, dict):
        raise FileFormatError(path, None, where, "expected an object")
    kind = raw.get("type")
    if kind != "SimpleItem":
        raise FileFormatError(path, None, f"{where}.type",
                              f"{kind!r} items are not supported (only SimpleItem)")
    for name in ("command", "frame"):
        if not isinstance(raw.get(name), int) or isinstance(raw.get(name), bool):
            raise FileFormatError(path, None, f"{where}.{name}", "missing or not an integer")
    params = raw.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise FileFormatError(path, None, f"{where}.params", "expected a list of 7 numbers")
    values = []
    for k, v in enumerate(params):
        if v is None:
            values.append(math.nan)
        elif _is_number(v):
            values.append(float(v))
        else:
            raise FileFormatError(path, None, f"{where}.params[{k}]", f"{v!r} is not a number")
    auto = raw.get("autoContinue", True)
    return MissionItem(frame=raw["frame"], command=raw["command"], autocontinue=int(bool(auto)),
                       param1=values[0], param2=values[1], param3=values[2], param4=values[3],
                       x=values[4], y=values[5], z=values[6])


def _parse_fence(path, fence):
    out = []
    for i, poly in enumerate(fence.get("polygons", [])):
        where = f"geoFence.polygons[{i}]"
        vertices = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(vertices, list) or len(vertices) < 3:
            raise FileFormatError(path, None, f"{where}.polygon", "expected 3 or more [lat, lon]")
        command = _FENCE_POLYGON_INCLUSION if poly.get("inclusion", True) else _FENCE_POLYGON_EXCLUSION
        for k, v in enumerate(vertices):
            if not (isinstance(v, list) and len(v) == 2 and all(_is_number(c) for c in v)):
                raise FileFormatError(path, None, f"{where}.polygon[{k}]", "expected [lat, lon]")
            out.append(MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, command=command,
                                   param1=float(len(vertices)), x=float(v[0]), y=float(v[1]),
                                   mission_type=MissionType.FENCE))
    for i, circle in enumerate(fence.get("circles", [])):
        where = f"geoFence.circles[{i}]"
        c = circle.get("circle") if isinstance(circle, dict) else None
        if not (isinstance(c, dict) and _is_number(c.get("radius"))
                and isinstance(c.get("center"), list) and len(c["center"]) == 2):
            raise FileFormatError(path, None, f"{where}.circle", "expected center and radius")
        command = _FENCE_CIRCLE_INCLUSION if circle.get("inclusion", True) else _FENCE_CIRCLE_EXCLUSION
        out.append(MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, command=command,
                               param1=float(c["radius"]), x=float(c["center"][0]),
                               y=float(c["center"][1]), mission_type=MissionType.FENCE))
    return renumber(out)


def _parse_rally(path, rally):
    out = []
    for i, p in enumerate(rally.get("points", [])):
        if not (isinstance(p, list) and len(p) == 3 and all(_is_number(c) for c in p)):
            raise FileFormatError(path, None, f"rallyPoints.points[{i}]", "expected [lat, lon, alt]")
        out.append(MissionItem(frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                               command=mavlink.MAV_CMD_NAV_RALLY_POINT, x=float(p[0]),
                               y=float(p[1]), z=float(p[2]), mission_type=MissionType.RALLY))
    return renumber(out)


def _format_fence(items):
    polygons, circles = [], []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (_FENCE_POLYGON_INCLUSION, _FENCE_POLYGON_EXCLUSION):
            count = max(1, int(it.param1))
            vertices = items[i:i + count]
            polygons.append({"inclusion": it.command == _FENCE_POLYGON_INCLUSION, "version": 1,
                             "polygon": [[v.x, v.y] for v in vertices]})
            i += count
        else:
            circles.append({"inclusion": it.command == _FENCE_CIRCLE_INCLUSION, "version": 1,
                            "circle": {"center": [it.x, it.y], "radius": it.param1}})
            i += 1
    return {"version": 2, "polygons": polygons, "circles": circles}


def _require(path, obj, key, kind, where):
    value = obj.get(key)
    if not isinstance(value, kind):
        raise FileFormatError(path, None, where, f"missing or not a {kind.__name__}")
    return value


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _json_number(v):
    return None if isinstance(v, float) and math.isnan(v) else v
