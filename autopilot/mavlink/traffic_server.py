"""Other systems' GLOBAL_POSITION_INT and FOLLOW_TARGET → :class:`~autopilot.traffic.FollowTarget`.

What AP_Follow decodes, and the same rules: lat = lon = 0 means no fix and is
ignored; FOLLOW_TARGET needs ``est_capabilities`` bit 0 (position), gives its
velocity with bit 1 and its heading (from ``attitude_q``) with bit 3; a
GLOBAL_POSITION_INT heading of 65535 (UINT16_MAX) is "unknown". Our own
packets never get here (the endpoint drops what it sent itself).

:meth:`TrafficReceiver.publish_own` records the vehicle's own outgoing
GLOBAL_POSITION_INT: inside one swarm process the table is shared, so that is
how each vehicle's broadcasts reach the others without a ground station.
"""

from __future__ import annotations

import math

from autopilot.mavlink.wire import Clock, Message, e7_to_deg
from autopilot.traffic import SOURCE_FOLLOW_TARGET, SOURCE_POSITION, FollowTarget, TrafficTable

__all__ = ["TrafficReceiver", "decode_global_position_int", "decode_follow_target"]

_HEADING_UNKNOWN = 65535
_FT_POSITION, _FT_VELOCITY, _FT_ATTITUDE = 1, 2, 8


def decode_global_position_int(msg: Message, now: float, sysid: int | None = None) -> FollowTarget | None:
    """A report from GLOBAL_POSITION_INT (None without a position); ``sysid`` overrides the sender."""
    if msg.lat == 0 and msg.lon == 0:
        return None
    heading = None if msg.hdg > 36000 else math.radians(msg.hdg * 0.01)
    return FollowTarget(
        sysid=msg.get_srcSystem() if sysid is None else sysid, time=now, sent=msg.time_boot_ms * 1e-3,
        lat_deg=e7_to_deg(msg.lat), lon_deg=e7_to_deg(msg.lon), alt_amsl=msg.alt * 1e-3,
        alt_rel=msg.relative_alt * 1e-3, velocity_ned=(msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01),
        heading=heading, source=SOURCE_POSITION)


def decode_follow_target(msg: Message, now: float) -> FollowTarget | None:
    """A report from FOLLOW_TARGET (None without a position estimate)."""
    caps = int(msg.est_capabilities)
    if not caps & _FT_POSITION or (msg.lat == 0 and msg.lon == 0) or not math.isfinite(msg.alt):
        return None
    vel = (0.0, 0.0, 0.0)
    if caps & _FT_VELOCITY and all(math.isfinite(v) for v in msg.vel):
        vel = tuple(float(v) for v in msg.vel)
    heading = None
    if caps & _FT_ATTITUDE:
        w, x, y, z = (float(q) for q in msg.attitude_q)
        if all(math.isfinite(q) for q in (w, x, y, z)) and (w or x or y or z):
            heading = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return FollowTarget(
        sysid=msg.get_srcSystem(), time=now, sent=msg.timestamp * 1e-3,
        lat_deg=e7_to_deg(msg.lat), lon_deg=e7_to_deg(msg.lon), alt_amsl=float(msg.alt),
        alt_rel=None, velocity_ned=vel, heading=heading, source=SOURCE_FOLLOW_TARGET)


class TrafficReceiver:
    """Feeds a :class:`TrafficTable` from received (and, in a swarm, own) position messages.

    Parameters
    ----------
    table : TrafficTable
    clock : callable() -> float
        The endpoint's clock (the time stamped on every report).
    """

    def __init__(self, table: TrafficTable, clock: Clock):
        self.table = table
        self._clock = clock
        self.received = 0  # reports accepted from other systems

    def handle_global_position_int(self, msg: Message) -> None:
        report = decode_global_position_int(msg, self._clock())
        if report is not None and self.table.update(report):
            self.received += 1

    def handle_follow_target(self, msg: Message) -> None:
        report = decode_follow_target(msg, self._clock())
        if report is not None and self.table.update(report):
            self.received += 1

    def publish_own(self, msg: Message, sysid: int) -> None:
        """Record our own outgoing GLOBAL_POSITION_INT (its source id is set only when packed)."""
        report = decode_global_position_int(msg, self._clock(), sysid)
        if report is not None:
            self.table.update(report)
