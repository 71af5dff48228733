"""Separation between vehicles: keep a minimum distance from the others' reported positions.

The other vehicles are known only through the traffic feed (their
GLOBAL_POSITION_INT / FOLLOW_TARGET, the same records FOLLOW reads). Parameters
follow ArduPilot's AP_Avoidance (``AVD_*``) with swarm-sized defaults:
``AVD_F_DIST_XY`` is the minimum horizontal separation, a neighbour counts only
within ``AVD_F_DIST_Z`` vertically, ``AVD_F_TIME`` is the look-ahead of the
conflict test, and ``AVD_F_ACTION`` says what to do:

* 1 report: STATUSTEXT only;
* 3 move horizontally (default): the helicopter's horizontal velocity demand
  loses whatever part of its closing speed towards each neighbour exceeds what
  it can brake away before the separation (√(2·a·gap), and at most gap/τ near
  it; a vehicle already inside is pushed out), as ArduPilot's AC_Avoid limits
  velocity towards fences, but relative to the neighbour's reported velocity;
* 6 hover: the horizontal demand is zeroed while a conflict lasts (and the
  closing limit still applies, so a vehicle coming at us is met by a retreat).

Each vehicle acts as if the other kept its velocity; when both run this, both
slow, so the pair stops early rather than late. The plane cannot stop: it only
reports. A conflict is a predicted closest approach (straight-line, within
``AVD_F_TIME``) nearer than the separation, or being nearer already.

The neighbour list is rebuilt at 10 Hz with a few array operations over every
system id (the table's arrays); between rebuilds the few near neighbours are
extrapolated with their velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from autopilot.flight.paramsets import BoundParams
from autopilot.params import ParamSpec, ParamType, param_group

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["AvoidParams", "AVOID_PARAMS", "Avoidance", "closest_approach", "closing_limit",
           "ACTION_NONE", "ACTION_REPORT", "ACTION_MOVE_HORIZONTALLY", "ACTION_HOVER"]

ACTION_NONE, ACTION_REPORT, ACTION_MOVE_HORIZONTALLY, ACTION_HOVER = 0, 1, 3, 6
REFRESH = 0.1          # s between neighbour-list rebuilds
STALE = 3.0            # s: reports older than this are ignored (as FOLLOW's timeout)
BRAKE_FRACTION = 0.5   # of PSC_ACC_XY_MAX used to brake (the rest covers lag and the other's)
APPROACH_TAU = 1.0     # s: close to the separation the closing speed is at most gap / τ
PUSH_MAX = 1.0         # m/s: retreat speed when already inside the separation
BUFFER_MIN = 3.0       # m aimed outside the separation (position errors of both vehicles)
REPORT_INTERVAL = 2.0  # s between STATUSTEXTs of the same kind
CLEAR_AFTER = 1.0      # s without conflict before "Avoid: clear"


@dataclass(frozen=True)
class AvoidParams:
    """``AVD_*`` (AP_Avoidance names; distances sized for a swarm, not for manned aircraft)."""

    enable: int
    f_action: int
    f_dist_xy: float
    f_dist_z: float
    f_time: float


AVOID_PARAMS = param_group(
    "AVD_",
    ParamSpec("ENABLE", 0, "", type=ParamType.INT8, values={0: "Disabled", 1: "Enabled"},
              description="Keep separation from other vehicles' reported positions"),
    ParamSpec("F_ACTION", ACTION_MOVE_HORIZONTALLY, "", type=ParamType.INT8,
              values={0: "None", 1: "Report", 3: "Move Horizontally", 6: "Hover"},
              description="What to do on a conflict (the plane only reports)"),
    ParamSpec("F_DIST_XY", 5.0, "m", (0.5, 1000.0), increment=0.5,
              description="Minimum horizontal separation"),
    ParamSpec("F_DIST_Z", 2.0, "m", (0.1, 1000.0), increment=0.5,
              description="Vehicles closer than this vertically need the horizontal separation"),
    ParamSpec("F_TIME", 3.0, "s", (0.5, 120.0), increment=0.5,
              description="Look-ahead of the conflict test"),
)


def closest_approach(rel_pos, rel_vel, horizon: float) -> float:
    """Smallest horizontal distance within ``horizon`` s, moving straight at ``rel_vel``."""
    rn, re = rel_pos
    wn, we = rel_vel
    w2 = wn * wn + we * we
    t = 0.0 if w2 < 1e-9 else min(horizon, max(0.0, -(rn * wn + re * we) / w2))
    return math.hypot(rn + wn * t, re + we * t)


def closing_limit(gap: float, brake: float) -> float:
    """Largest closing speed (m/s) that can still stop ``gap`` m short; negative inside."""
    if gap <= 0.0:
        return max(-PUSH_MAX, gap / APPROACH_TAU)
    return min(math.sqrt(2.0 * brake * gap), gap / APPROACH_TAU + 0.5 * brake * APPROACH_TAU)


class Avoidance:
    """One vehicle's separation keeping; the heli position loop calls :meth:`adjust`.

    Parameters
    ----------
    fc : FlightController
        Read for ``params``, ``nav``, ``traffic``, ``time`` and ``log``.
    """

    def __init__(self, fc: "FlightController"):
        self.fc = fc
        self.params = BoundParams(fc.params, AvoidParams, "AVD_")
        self._near: list[tuple[int, tuple[float, float, float], tuple[float, float], float]] = []
        self._next_refresh = -math.inf
        self.conflict: int | None = None   # system id of the worst conflict, if any
        self.acting = False                # the last adjust changed the demand
        self.min_distance = math.inf       # nearest neighbour at the last rebuild (m)
        self._last_conflict_time = -math.inf
        self._last_text: dict[str, float] = {}
        self._reported = False

    @property
    def enabled(self) -> bool:
        return bool(self.params.value.enable) and self.fc.traffic is not None

    # -- neighbours -------------------------------------------------------------
    def update(self, dt: float) -> None:
        """Once per control step: rebuild the neighbour list when due, report conflicts."""
        fc = self.fc
        if not self.enabled or fc.nav.origin is None:
            self._near = []
            self.conflict = None
            return
        if fc.time >= self._next_refresh:
            self._next_refresh = fc.time + REFRESH
            self._rebuild()
        self._detect()

    def _rebuild(self) -> None:
        fc = self.fc
        p = self.params.value
        feed = fc.traffic
        table = feed.table
        live = np.flatnonzero(feed.live_mask(fc.time, STALE))
        self._near = []
        self.min_distance = math.inf
        if live.size == 0:
            return
        origin = fc.nav.origin
        n, e, d = origin.to_ned_arrays(table.lat[live], table.lon[live], table.alt[live])
        age = fc.time - table.time[live]
        vel = table.vel[live]
        n = n + vel[:, 0] * age
        e = e + vel[:, 1] * age
        d = d + vel[:, 2] * age
        me = fc.nav.position_ned
        mv = fc.nav.velocity_ned
        dn, de, dd = n - me[0], e - me[1], d - me[2]
        # Heights above home compare better than AMSL (each vehicle's AMSL carries its own
        # GPS height error; vehicles started on one field share their homes' level).
        rel = table.alt_rel[live]
        height = fc.home_ned[2] - me[2]
        dd = np.where(np.isnan(rel), dd, height - (rel - vel[:, 2] * age))
        dist = np.hypot(dn, de)
        reach = p.f_dist_xy + self._buffer(p) + (math.hypot(mv[0], mv[1]) + np.hypot(vel[:, 0], vel[:, 1])) \
            * max(p.f_time, 2.0) + 2.0
        keep = (np.abs(dd) < p.f_dist_z) & (dist < reach)
        if np.any(np.abs(dd) < p.f_dist_z):
            self.min_distance = float(np.min(dist[np.abs(dd) < p.f_dist_z]))
        now = fc.time
        for k in np.flatnonzero(keep):
            self._near.append((int(live[k]), (float(n[k]), float(e[k]), float(d[k])),
                               (float(vel[k, 0]), float(vel[k, 1])), now))

    @staticmethod
    def _buffer(p: AvoidParams) -> float:
        """Aim this far outside the separation.

        Two GPS vehicles' reported positions each differ from the truth by about a
        metre (drift and noise), and the vehicle lags its demand: 3 m (or a fifth of the
        separation) keeps the true distance outside ``AVD_F_DIST_XY``.
        """
        return max(BUFFER_MIN, 0.2 * p.f_dist_xy)

    def _neighbours(self):
        """(sysid, rel north, rel east, distance, their velocity) now, extrapolated."""
        fc = self.fc
        me = fc.nav.position_ned
        out = []
        for sysid, pos, vel, t in self._near:
            age = fc.time - t
            rn = pos[0] + vel[0] * age - me[0]
            re = pos[1] + vel[1] * age - me[1]
            out.append((sysid, rn, re, math.hypot(rn, re), vel))
        return out

    # -- reporting ------------------------------------------------------------------
    def _detect(self) -> None:
        fc = self.fc
        p = self.params.value
        mv = fc.nav.velocity_ned
        worst, worst_miss, worst_dist = None, math.inf, math.inf
        limit = p.f_dist_xy + self._buffer(p)
        for sysid, rn, re, dist, vel in self._neighbours():
            miss = closest_approach((rn, re), (vel[0] - mv[0], vel[1] - mv[1]), p.f_time)
            if miss < limit and miss < worst_miss:
                worst, worst_miss, worst_dist = sysid, miss, dist
        self.conflict = worst
        if worst is not None:
            self._last_conflict_time = fc.time
            if not self._reported and p.f_action != ACTION_NONE:
                verb = {ACTION_MOVE_HORIZONTALLY: ", slowing", ACTION_HOVER: ", holding"}.get(p.f_action, "")
                if fc.vehicle_type == "plane":
                    verb = ""
                self._say("conflict", 4, f"Avoid: system {worst} at {worst_dist:.1f} m{verb}")
                self._reported = True
        elif self._reported and fc.time - self._last_conflict_time >= CLEAR_AFTER:
            self._reported = False
            self._say("clear", 6, "Avoid: clear")

    def _say(self, kind: str, severity: int, text: str) -> None:
        now = self.fc.time
        if now - self._last_text.get(kind, -math.inf) >= REPORT_INTERVAL:
            self._last_text[kind] = now
            self.fc.log(severity, text)

    # -- acting -----------------------------------------------------------------------
    def adjust(self, vn: float, ve: float) -> tuple[float, float]:
        """The horizontal velocity demand (NED m/s) made safe; unchanged when not acting."""
        self.acting = False
        p = self.params.value
        if not self._near or not self.enabled or p.f_action not in (ACTION_MOVE_HORIZONTALLY, ACTION_HOVER):
            return vn, ve
        fc = self.fc
        if p.f_action == ACTION_HOVER and self.conflict is not None:
            vn = ve = 0.0
            self.acting = True
        brake = BRAKE_FRACTION * fc.params.get("PSC_ACC_XY_MAX")
        target = p.f_dist_xy + self._buffer(p)
        for _sysid, rn, re, dist, vel in self._neighbours():
            if dist < 1e-3:
                continue
            un, ue = rn / dist, re / dist
            closing = (vn - vel[0]) * un + (ve - vel[1]) * ue
            allowed = closing_limit(dist - target, brake)
            if closing > allowed:
                cut = closing - allowed
                vn -= cut * un
                ve -= cut * ue
                self.acting = True
        return vn, ve
