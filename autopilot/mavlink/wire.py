"""Shared MAVLink plumbing for the vehicle servers: dialect, types, unit scaling.

All servers use the MAVLink 2 ``ardupilotmega`` dialect module directly instead of
``mavutil``'s process-wide dialect switch, so importing this package changes no
global state (no ``MAVLINK20`` environment variable, no ``set_dialect``).
MAVLink scaling (1e7 degrees, centi-units, mm) lives here and in the servers only.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = [
    "mavlink",
    "Message",
    "Sender",
    "Clock",
    "COMPONENT_ID",
    "Severity",
    "deg_to_e7",
    "e7_to_deg",
    "encode_text",
    "addresses",
    "finite_or_none",
    "GLOBAL_FRAMES",
    "RELATIVE_ALT_FRAMES",
    "normalise_frame",
    "METRES_PER_DEGREE",
    "global_to_local_ned",
]

Message = mavlink.MAVLink_message
Sender = Callable[[Message], None]
Clock = Callable[[], float]

COMPONENT_ID = 1  # MAV_COMP_ID_AUTOPILOT1: MAVSDK reads "armed" only from component 1

# ArduPilot's LOCATION_SCALING_FACTOR (m per 1e-7 degree) times 1e7.
METRES_PER_DEGREE = 111318.84502145034

GLOBAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})
RELATIVE_ALT_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
})
_INT_TO_PLAIN_FRAME = {
    mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}

_INT32_MIN, _INT32_MAX = -(2 ** 31), 2 ** 31 - 1


class Severity(IntEnum):
    """MAV_SEVERITY values for STATUSTEXT."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


def deg_to_e7(deg: float) -> int:
    """Degrees → MAVLink 1e7 integer degrees (rounded, clamped to int32)."""
    if not math.isfinite(deg):
        return 0
    return max(_INT32_MIN, min(_INT32_MAX, int(round(deg * 1e7))))


def e7_to_deg(value: int) -> float:
    """MAVLink 1e7 integer degrees → degrees."""
    return value * 1e-7


def encode_text(text: str, length: int) -> bytes:
    """ASCII bytes of at most ``length`` for a MAVLink char array (others become '?')."""
    return text.encode("ascii", errors="replace")[:length]


def addresses(msg: Message, sysid: int, compid: int = COMPONENT_ID) -> bool:
    """Whether ``msg`` is meant for (sysid, compid): broadcast (0) or an exact match.

    Messages without target fields (HEARTBEAT, telemetry of other systems) count as
    addressed to everybody, as in ArduPilot's MAVLink routing.
    """
    target_system = getattr(msg, "target_system", None)
    if target_system is not None and target_system not in (0, sysid):
        return False
    target_component = getattr(msg, "target_component", None)
    if target_component is not None and target_component not in (0, compid):
        return False
    return True


def finite_or_none(value: float) -> float | None:
    """``value`` when finite, else None (MAVLink uses NaN for 'not set')."""
    return value if value is not None and math.isfinite(value) else None


def normalise_frame(frame: int) -> int:
    """Map the ``*_INT`` global frames to their plain twins (same meaning for a MissionItem)."""
    return _INT_TO_PLAIN_FRAME.get(frame, frame)


def global_to_local_ned(lat_deg: float, lon_deg: float, home_lat_deg: float,
                        home_lon_deg: float) -> tuple[float, float]:
    """North and east offsets (m) of a position from home, flat-earth as ArduPilot does."""
    mid_lat = math.radians(0.5 * (lat_deg + home_lat_deg))
    north = (lat_deg - home_lat_deg) * METRES_PER_DEGREE
    east = _wrap_deg(lon_deg - home_lon_deg) * METRES_PER_DEGREE * max(math.cos(mid_lat), 0.01)
    return north, east


def _wrap_deg(delta: float) -> float:
    return (delta + 180.0) % 360.0 - 180.0
