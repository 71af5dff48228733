"""FOLLOW (23): keep an offset from another vehicle heard over MAVLink (ArduPilot's ModeFollow).

The leader is read from the vehicle's traffic feed only (:mod:`autopilot.flight.follow`).
Entering is refused, with the reason as STATUSTEXT, when ``FOLL_ENABLE`` is 0,
``FOLL_SYSID`` is this vehicle, nothing was heard from the leader in the last
3 s (an unknown id), the vehicle is landed, or the leader or the offset is
beyond ``FOLL_DIST_MAX``. All-zero offsets are first set to the present offset
from the leader (as AP_Follow, not saved; cleared again on exit).

While following, a leader silent for 3 s or farther than ``FOLL_DIST_MAX``
makes the vehicle hold where it can stop (STATUSTEXT once); it resumes, again
with a STATUSTEXT, when the leader is back within reach.
"""

from __future__ import annotations

import math

from autopilot.flight.follow import FOLLOW_TIMEOUT, LeaderTracker, initial_offsets, offset_ned
from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.heli.behaviours import Hold

__all__ = ["Follow"]

_WARNING, _INFO = 4, 6


class Follow(Mode):
    mode_number = 23
    name = "FOLLOW"
    requires_position = True
    guided = True

    def __init__(self, fc):
        super().__init__(fc)
        self.tracker = LeaderTracker(fc)
        self.leader_id: int | None = None
        self._hold: Hold | None = None
        self._auto_offsets = False
        self.demand = None

    # -- entry ---------------------------------------------------------------
    def enter(self) -> str | None:
        fc = self.fc
        p = self.tracker.params.value
        if not p.enable:
            return "Set FOLL_ENABLE = 1"
        feed = fc.traffic
        if feed is None:
            return "no traffic feed (no MAVLink endpoint)"
        if p.sysid and p.sysid == feed.own_sysid:
            return f"FOLL_SYSID {p.sysid} is this vehicle's own system id"
        if fc.landed:
            return "vehicle is landed: take off first"
        self.tracker.reset()
        report = self.tracker.find(p.sysid)
        if report is None:
            who = f"system {p.sysid} (FOLL_SYSID)" if p.sysid else "any other vehicle (FOLL_SYSID 0)"
            return f"no position from {who} in the last {FOLLOW_TIMEOUT:g} s"
        leader = self.tracker.state(report)
        if leader is None:
            return "no position estimate origin yet"
        distance = math.dist(fc.nav.position_ned, leader.position)
        if distance > p.dist_max:
            return (f"leader {report.sysid} is {distance:.0f} m away, beyond FOLL_DIST_MAX "
                    f"{p.dist_max:g} m")
        self._auto_offsets = False
        if p.offsets == (0.0, 0.0, 0.0):
            self._load_offsets(leader, p.ofs_type)
            p = self.tracker.params.value
        offset = offset_ned(p.offsets, p.ofs_type, leader.heading)
        if offset is None:
            self._clear_offsets()
            return f"leader {report.sysid} reports no heading (needed by FOLL_OFS_TYPE 1)"
        length = math.sqrt(sum(x * x for x in offset))
        if length > p.dist_max:
            self._clear_offsets()
            return f"offset {length:.0f} m is beyond FOLL_DIST_MAX {p.dist_max:g} m"
        self.leader_id = report.sysid
        self._hold = None
        self.demand = None
        fc.log(_INFO, f"Follow: following system {report.sysid}")
        return None

    def _load_offsets(self, leader, ofs_type: int) -> None:
        fc = self.fc
        ofs = initial_offsets(fc.nav.position_ned, leader, ofs_type)
        relative = ofs_type == 1 and leader.heading is not None
        for name, value in zip(("FOLL_OFS_X", "FOLL_OFS_Y", "FOLL_OFS_Z"), ofs):
            fc.params.set(name, max(-100.0, min(100.0, round(value, 2))), persist=False)
        if not relative:
            fc.params.set("FOLL_OFS_TYPE", 0, persist=False)
        self._auto_offsets = True
        fc.log(_INFO, "Relative follow offset loaded" if relative else "N-E-D follow offset loaded")

    def _clear_offsets(self) -> None:
        if self._auto_offsets:
            for name in ("FOLL_OFS_X", "FOLL_OFS_Y", "FOLL_OFS_Z"):
                self.fc.params.set(name, 0.0, persist=False)
            self._auto_offsets = False

    def exit(self) -> None:
        self._clear_offsets()
        self.leader_id = None
        self._hold = None

    # -- flying -----------------------------------------------------------------
    def run(self, dt: float) -> None:
        fc = self.fc
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        p = self.tracker.params.value
        if p.sysid and p.sysid != self.leader_id:
            fc.log(_INFO, f"Follow: leader changed to system {p.sysid} (FOLL_SYSID)")
            self.leader_id = p.sysid
            self.tracker.reset()
        report = self.tracker.find(self.leader_id)
        if report is None:
            self._hold_here(f"Follow: lost leader {self.leader_id}, holding")
            return
        leader = self.tracker.state(report)
        demand = self.tracker.demand(leader) if leader is not None else None
        if demand is None:
            self._hold_here(f"Follow: no usable estimate of leader {self.leader_id}, holding")
            return
        if demand.distance > p.dist_max:
            self._hold_here(f"Follow: leader {self.leader_id} {demand.distance:.0f} m away "
                            f"(FOLL_DIST_MAX {p.dist_max:g}), holding")
            return
        if self._hold is not None:
            self._hold = None
            fc.log(_INFO, f"Follow: leader {self.leader_id} regained")
        self.demand = demand
        fc.pilot.fly_to(fc.nav, dt, None, demand.velocity, yaw=demand.yaw, acc_ff=demand.acceleration)

    def _hold_here(self, why: str) -> None:
        fc = self.fc
        if self._hold is None:
            self._hold = Hold(fc)
            self._hold.start()
            self.demand = None
            fc.log(_WARNING, why)
        self._hold.run(fc.dt)

    @property
    def holding(self) -> bool:
        """True while the leader is lost or out of reach."""
        return self._hold is not None

    def nav_target(self):
        if self._hold is not None:
            return self._hold.point
        return self.demand.target if self.demand is not None else None
