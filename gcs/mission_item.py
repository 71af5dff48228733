"""`MissionItem`: one mission, fence or rally item in SI units.

Positions are degrees (latitude/longitude) and metres in global frames and metres in
local frames; the 1e7 and 1e4 integer scalings of MISSION_ITEM_INT are applied only
when items are put on the wire (`gcs.services.mission`).
"""

import math
from dataclasses import dataclass, fields, replace

from gcs.link.codec import mavlink

__all__ = ["MissionItem", "MissionType", "GLOBAL_FRAMES", "LOCAL_FRAMES", "is_global_frame",
           "renumber"]


class MissionType:
    """MAV_MISSION_TYPE values."""

    MISSION = mavlink.MAV_MISSION_TYPE_MISSION
    FENCE = mavlink.MAV_MISSION_TYPE_FENCE
    RALLY = mavlink.MAV_MISSION_TYPE_RALLY


GLOBAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})
LOCAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_ENU, mavlink.MAV_FRAME_LOCAL_OFFSET_NED,
    mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED, mavlink.MAV_FRAME_BODY_FRD,
    mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_LOCAL_FLU,
})


def is_global_frame(frame):
    """True if x/y of an item in `frame` are latitude/longitude."""
    return frame in GLOBAL_FRAMES


@dataclass(eq=False)
class MissionItem:
    """One item of a mission, fence or rally list (the fields of MISSION_ITEM_INT).

    Attributes
    ----------
    seq : int
    frame : int
        MAV_FRAME.
    command : int
        MAV_CMD.
    current : int
        1 for the current item.
    autocontinue : int
    param1, param2, param3, param4 : float
    x, y : float
        Latitude/longitude in degrees (global frames), metres (local frames), or
        the raw param5/param6 (MAV_FRAME_MISSION).
    z : float
        Altitude, m, or param7.
    mission_type : int
        MAV_MISSION_TYPE.

    Notes
    -----
    Equality treats NaN as equal to NaN (QGC writes unused params as NaN/null).
    """

    seq: int = 0
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    command: int = mavlink.MAV_CMD_NAV_WAYPOINT
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION

    def __eq__(self, other):
        if not isinstance(other, MissionItem):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    @property
    def params(self):
        """The seven command parameters (param1..4, x, y, z)."""
        return [self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z]

    @property
    def command_name(self):
        """MAV_CMD name without its prefix, e.g. ``NAV_WAYPOINT``."""
        entry = mavlink.enums["MAV_CMD"].get(self.command)
        return entry.name[len("MAV_CMD_"):] if entry is not None else str(self.command)


def renumber(items):
    """Copies of `items` with seq set to 0, 1, 2, ..."""
    return [replace(item, seq=i) for i, item in enumerate(items)]


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
