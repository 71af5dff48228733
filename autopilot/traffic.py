"""Other vehicles' reported positions: the record the MAVLink side hands the flight code.

A real vehicle hears its leader (and its neighbours) through the radio network
or a ground station forwarding their GLOBAL_POSITION_INT or FOLLOW_TARGET. The
MAVLink side (:mod:`autopilot.mavlink.traffic_server`) decodes those into
:class:`FollowTarget` records and stores them in a :class:`TrafficTable`; the
flight code (FOLLOW, separation) reads the table through a :class:`TrafficFeed`
that knows the vehicle's own system id. Nothing here knows MAVLink or the
simulator: SI units, degrees only for latitude and longitude.

Inside one swarm process every vehicle shares one table, so each vehicle's own
broadcasts reach the others without a ground station.

The table keeps the latest report per system id both as records (FOLLOW reads
one) and as arrays indexed by system id (separation checks every neighbour
with a few vectorised operations instead of a Python loop per neighbour).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FollowTarget", "TrafficTable", "TrafficFeed", "SOURCE_POSITION", "SOURCE_FOLLOW_TARGET",
           "MAX_SYSID"]

SOURCE_POSITION = "GLOBAL_POSITION_INT"
SOURCE_FOLLOW_TARGET = "FOLLOW_TARGET"
MAX_SYSID = 255
# A sender whose timestamp runs back by more than this restarted: accept it again.
_REBOOT_STEP = 10.0


@dataclass(frozen=True, slots=True)
class FollowTarget:
    """One position report of another system.

    Attributes
    ----------
    sysid : int
        MAVLink system id of the sender.
    time : float
        Receiver's clock (s) when the report arrived.
    sent : float
        Sender's timestamp (s since its boot), used to drop reordered reports.
    lat_deg, lon_deg : float
    alt_amsl : float
        m above mean sea level.
    alt_rel : float or None
        m above the sender's home (GLOBAL_POSITION_INT only).
    velocity_ned : (vn, ve, vd)
        m/s.
    heading : float or None
        rad, 0 = north; None when the sender did not report one.
    source : str
        ``"GLOBAL_POSITION_INT"`` or ``"FOLLOW_TARGET"``.
    """

    sysid: int
    time: float
    sent: float
    lat_deg: float
    lon_deg: float
    alt_amsl: float
    alt_rel: float | None
    velocity_ned: tuple[float, float, float]
    heading: float | None
    source: str = SOURCE_POSITION


class TrafficTable:
    """Latest :class:`FollowTarget` per system id, in arrival order of first contact.

    Rules (as ArduPilot's AP_Follow): once a system has sent FOLLOW_TARGET its
    GLOBAL_POSITION_INT reports are ignored; a report older (by the sender's
    timestamp) than the one held is dropped unless the sender's clock ran back
    by more than 10 s (it rebooted); a copy of the held report (a ground station
    forwarding what we already heard) is dropped too, so its arrival time stays
    the first one.

    Array attributes (index = system id, 0..255): ``lat``, ``lon``, ``alt``
    (AMSL), ``alt_rel`` (above the sender's home; NaN when not reported), ``vel``
    (n, 3), ``time`` (receiver clock; −inf when never heard).
    """

    def __init__(self):
        self._reports: dict[int, FollowTarget] = {}
        n = MAX_SYSID + 1
        self.lat = np.zeros(n)
        self.lon = np.zeros(n)
        self.alt = np.zeros(n)
        self.alt_rel = np.full(n, np.nan)
        self.vel = np.zeros((n, 3))
        self.time = np.full(n, -math.inf)
        self.updates = 0  # reports accepted so far (readers cache on it)

    def update(self, report: FollowTarget) -> bool:
        """Store ``report``; False when the rules above drop it."""
        sysid = int(report.sysid)
        if not 1 <= sysid <= MAX_SYSID:
            return False
        held = self._reports.get(sysid)
        if held is not None:
            if held.source == SOURCE_FOLLOW_TARGET and report.source != SOURCE_FOLLOW_TARGET:
                return False
            if held.source == report.source and held.sent - _REBOOT_STEP < report.sent < held.sent:
                return False
            if report.sent == held.sent and (report.lat_deg, report.lon_deg, report.alt_amsl) == \
                    (held.lat_deg, held.lon_deg, held.alt_amsl):
                return False  # the same report again (forwarded by a ground station): keep the first
        self._reports[sysid] = report
        self.lat[sysid] = report.lat_deg
        self.lon[sysid] = report.lon_deg
        self.alt[sysid] = report.alt_amsl
        self.alt_rel[sysid] = np.nan if report.alt_rel is None else report.alt_rel
        self.vel[sysid] = report.velocity_ned
        self.time[sysid] = report.time
        self.updates += 1
        return True

    def get(self, sysid: int) -> FollowTarget | None:
        return self._reports.get(int(sysid))

    def sysids(self) -> list[int]:
        """System ids heard, in order of first contact."""
        return list(self._reports)

    def __len__(self) -> int:
        return len(self._reports)


class TrafficFeed:
    """What one vehicle's flight code sees of the table: everybody but itself.

    Parameters
    ----------
    table : TrafficTable
    own_sysid : int
        This vehicle's system id (excluded from every answer).
    """

    def __init__(self, table: TrafficTable | None = None, own_sysid: int = 1):
        self.table = TrafficTable() if table is None else table
        self.own_sysid = int(own_sysid)

    def get(self, sysid: int) -> FollowTarget | None:
        """The latest report of ``sysid`` (None for unknown ids and for ourselves)."""
        if int(sysid) == self.own_sysid:
            return None
        return self.table.get(sysid)

    def first_heard(self, now: float, timeout: float) -> FollowTarget | None:
        """The first-heard system still reporting within ``timeout`` s (FOLL_SYSID = 0)."""
        for sysid in self.table.sysids():
            if sysid == self.own_sysid:
                continue
            report = self.table.get(sysid)
            if now - report.time <= timeout:
                return report
        return None

    def live_mask(self, now: float, timeout: float) -> np.ndarray:
        """Boolean array over system ids: heard within ``timeout`` s, not ourselves."""
        mask = (now - self.table.time) <= timeout
        mask[self.own_sysid] = False
        return mask
