"""Following another vehicle: ArduPilot's AP_Follow parameters and estimate.

The leader is known only through :class:`~autopilot.traffic.FollowTarget`
records (its GLOBAL_POSITION_INT or FOLLOW_TARGET, decoded by the MAVLink side)
read from the vehicle's :class:`~autopilot.traffic.TrafficFeed`. This module
turns the latest record into the point to fly to:

* the record is placed in the estimator frame (``FOLL_ALT_TYPE`` 1: the
  leader's height above home read as height above *our* home, as AP_Follow;
  0: its altitude AMSL) and projected forward by its age with its velocity;
* the offset ``FOLL_OFS_X/Y/Z`` is added in NED (``FOLL_OFS_TYPE`` 0) or turned
  with the leader's heading (1: X forward, Y right, Z down), and a turning
  leader moves a heading-relative offset point with ω × offset;
* the velocity demand is the leader's velocity (feed-forward) plus
  ``FOLL_POS_P`` × the distance to the offset point, horizontal speed limited to
  ``PSC_VEL_XY_MAX`` (as ArduCopter's ModeFollow before 4.6 limits it to its
  position controller's speed); the leader's
  acceleration (differenced from its velocity reports and smoothed) is fed
  forward too, so curves are tracked without lag.

The estimate is invalid when the leader has been silent for 3 s
(``AP_FOLLOW_TIMEOUT_MS``) or is farther than ``FOLL_DIST_MAX``; FOLLOW then
holds position. Pure geometry is in functions; :class:`LeaderTracker` holds
the little state there is (heading rate, acceleration filter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import constrain_norm2, wrap_pi
from autopilot.params import ParamSpec, ParamType, param_group
from autopilot.traffic import FollowTarget

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController
    from autopilot.flight.geo import GeoReference

__all__ = [
    "FollowParams", "FOLLOW_PARAMS", "FOLLOW_TIMEOUT", "LeaderState", "FollowDemand",
    "offset_ned", "leader_in_frame", "LeaderTracker", "initial_offsets",
]

FOLLOW_TIMEOUT = 3.0   # s without a report before the estimate is invalid (AP_FOLLOW_TIMEOUT_MS)
ACCEL_TAU = 0.5        # s: smoothing of the acceleration differenced from velocity reports
ACCEL_MAX = 5.0        # m/s/s: a differenced acceleration beyond this is a glitch, not a manoeuvre
FACE_LEAD_MIN = 1.0    # m: closer than this, FOLL_YAW_BEHAVE 1 keeps the heading
FLIGHT_DIR_MIN = 1.0   # m/s: slower than this, FOLL_YAW_BEHAVE 3 keeps the heading

YAW_NONE, YAW_FACE_LEAD, YAW_SAME_AS_LEAD, YAW_DIRECTION_OF_FLIGHT = 0, 1, 2, 3
OFS_NED, OFS_RELATIVE = 0, 1
ALT_ABSOLUTE, ALT_RELATIVE = 0, 1


@dataclass(frozen=True)
class FollowParams:
    """``FOLL_*`` as ArduPilot's AP_Follow (copter defaults)."""

    enable: int
    sysid: int
    dist_max: float
    ofs_type: int
    ofs_x: float
    ofs_y: float
    ofs_z: float
    yaw_behave: int
    pos_p: float
    alt_type: int

    @property
    def offsets(self) -> tuple[float, float, float]:
        return (self.ofs_x, self.ofs_y, self.ofs_z)


FOLLOW_PARAMS = param_group(
    "FOLL_",
    ParamSpec("ENABLE", 0, "", type=ParamType.INT8, values={0: "Disabled", 1: "Enabled"},
              description="Enable following a target (FOLLOW mode refuses to start without it)"),
    ParamSpec("SYSID", 0, "", (0, 255), type=ParamType.INT16,
              description="Leader's MAVLink system id (0: the first vehicle heard)"),
    ParamSpec("DIST_MAX", 100.0, "m", (1.0, 1000.0), increment=1.0,
              description="Leader (or offset) farther than this: refuse to follow, hold position"),
    ParamSpec("OFS_TYPE", 0, "", type=ParamType.INT8,
              values={0: "North-East-Down", 1: "Relative to lead vehicle heading"},
              description="Frame of FOLL_OFS_X/Y/Z"),
    ParamSpec("OFS_X", 0.0, "m", (-100.0, 100.0), increment=1.0,
              description="Offset north/forward of the leader (positive: ahead or north)"),
    ParamSpec("OFS_Y", 0.0, "m", (-100.0, 100.0), increment=1.0,
              description="Offset east/right of the leader (positive: right or east)"),
    ParamSpec("OFS_Z", 0.0, "m", (-100.0, 100.0), increment=1.0,
              description="Offset down from the leader (positive: below the leader)"),
    ParamSpec("YAW_BEHAVE", 1, "", type=ParamType.INT8,
              values={0: "None", 1: "Face Lead Vehicle", 2: "Same as Lead vehicle",
                      3: "Direction of Flight"},
              description="Heading while following"),
    ParamSpec("POS_P", 0.1, "1/s", (0.01, 1.0), increment=0.01,
              description="Distance to the offset point to velocity (added to the leader's velocity)"),
    ParamSpec("ALT_TYPE", 1, "", type=ParamType.INT8, values={0: "absolute", 1: "relative"},
              description="Leader altitude: AMSL (0) or above home (1, read as above our home)"),
)


@dataclass(frozen=True, slots=True)
class LeaderState:
    """The leader now, in this vehicle's estimator frame (projected by the report's age)."""

    sysid: int
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    heading: float | None
    heading_rate: float
    age: float


@dataclass(frozen=True, slots=True)
class FollowDemand:
    """What FOLLOW flies: the offset point, the velocity and acceleration demands, a heading."""

    target: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    yaw: float | None
    distance: float          # m, from us to the leader (3-D, as FOLL_DIST_MAX is checked)


def offset_ned(offsets, ofs_type: int, heading: float | None) -> tuple[float, float, float] | None:
    """The offset in NED; None when a heading-relative offset has no heading to turn with."""
    x, y, z = offsets
    if ofs_type != OFS_RELATIVE or (x == 0.0 and y == 0.0):
        return (x, y, z)
    if heading is None:
        return None
    c, s = math.cos(heading), math.sin(heading)
    return (x * c - y * s, x * s + y * c, z)


def leader_in_frame(report: FollowTarget, origin: "GeoReference", home_alt_amsl: float,
                    alt_type: int) -> tuple[float, float, float]:
    """The report's position in the estimator frame about ``origin``.

    ``FOLL_ALT_TYPE`` 1 reads GLOBAL_POSITION_INT's height above the *leader's*
    home as a height above *our* home (``home_alt_amsl``), as AP_Follow does;
    FOLLOW_TARGET carries AMSL only and is always absolute.
    """
    n, e, d = origin.to_ned(report.lat_deg, report.lon_deg, report.alt_amsl)
    if alt_type == ALT_RELATIVE and report.alt_rel is not None:
        d = origin.alt_amsl - (home_alt_amsl + report.alt_rel)
    return (n, e, d)


def initial_offsets(my_position, leader: LeaderState, ofs_type: int) -> tuple[float, float, float]:
    """FOLL_OFS_X/Y/Z that keep us where we are (AP_Follow's init_offsets_if_required)."""
    rel = tuple(my_position[i] - leader.position[i] for i in range(3))
    if ofs_type == OFS_RELATIVE and leader.heading is not None:
        c, s = math.cos(leader.heading), math.sin(leader.heading)
        return (rel[0] * c + rel[1] * s, -rel[0] * s + rel[1] * c, rel[2])
    return rel


class LeaderTracker:
    """The leader's state from its reports, and the demand that follows it.

    Parameters
    ----------
    fc : FlightController
        Read for ``params``, ``nav``, ``home``, ``traffic`` (the feed) and ``time``.
    """

    def __init__(self, fc: "FlightController"):
        self.fc = fc
        self.params = BoundParams(fc.params, FollowParams, "FOLL_")
        self.reset()

    def reset(self) -> None:
        self._last: FollowTarget | None = None
        self._heading_rate = 0.0
        self._accel = (0.0, 0.0, 0.0)

    # -- which leader ------------------------------------------------------
    def find(self, sysid: int) -> FollowTarget | None:
        """The live report of ``sysid`` (0: the first system heard), or None."""
        feed = self.fc.traffic
        if feed is None:
            return None
        now = self.fc.time
        report = feed.first_heard(now, FOLLOW_TIMEOUT) if sysid == 0 else feed.get(sysid)
        if report is None or now - report.time > FOLLOW_TIMEOUT:
            return None
        return report

    # -- estimate ----------------------------------------------------------
    def state(self, report: FollowTarget) -> LeaderState | None:
        """The leader now in the estimator frame; None without an origin."""
        fc = self.fc
        origin = fc.nav.origin
        if origin is None:
            return None
        self._learn(report)
        p = self.params.value
        home_alt = fc.home.alt_amsl if fc.home is not None else origin.alt_amsl
        pos = leader_in_frame(report, origin, home_alt, p.alt_type)
        age = max(0.0, fc.time - report.time)
        v, a = report.velocity_ned, self._accel
        projected = tuple(pos[i] + v[i] * age + 0.5 * a[i] * age * age for i in range(3))
        velocity = tuple(v[i] + a[i] * age for i in range(3))
        heading = report.heading
        if heading is not None:
            heading = wrap_pi(heading + self._heading_rate * age)
        return LeaderState(report.sysid, projected, velocity, a, heading, self._heading_rate, age)

    def _learn(self, report: FollowTarget) -> None:
        """Heading rate and acceleration from successive reports."""
        last = self._last
        if last is report:
            return
        self._last = report
        if last is None or last.sysid != report.sysid:
            self._heading_rate = 0.0
            self._accel = (0.0, 0.0, 0.0)
            return
        dt = report.time - last.time
        if dt <= 1e-3:
            return
        if report.heading is not None and last.heading is not None:
            self._heading_rate = wrap_pi(report.heading - last.heading) / dt
        raw = tuple((report.velocity_ned[i] - last.velocity_ned[i]) / dt for i in range(3))
        if math.sqrt(sum(x * x for x in raw)) > ACCEL_MAX:
            raw = (0.0, 0.0, 0.0)
        k = min(1.0, dt / ACCEL_TAU)
        self._accel = tuple(self._accel[i] + k * (raw[i] - self._accel[i]) for i in range(3))

    # -- demand -------------------------------------------------------------
    def demand(self, leader: LeaderState) -> FollowDemand | None:
        """Where to fly and how fast; None when a relative offset has no heading."""
        fc = self.fc
        p = self.params.value
        offset = offset_ned(p.offsets, p.ofs_type, leader.heading)
        if offset is None:
            return None
        me = fc.nav.position_ned
        target = tuple(leader.position[i] + offset[i] for i in range(3))
        vel = list(leader.velocity)
        acc = list(leader.acceleration)
        if p.ofs_type == OFS_RELATIVE and leader.heading_rate != 0.0:
            # The offset point swings with the leader's turn: ω × offset (ω about down).
            w = leader.heading_rate
            vel[0] += -w * offset[1]
            vel[1] += w * offset[0]
            acc[0] += -w * w * offset[0]
            acc[1] += -w * w * offset[1]
        vn = vel[0] + p.pos_p * (target[0] - me[0])
        ve = vel[1] + p.pos_p * (target[1] - me[1])
        vd = vel[2] + p.pos_p * (target[2] - me[2])
        # ArduCopter limits this to its position controller's speed; ours is PSC_VEL_XY_MAX
        # (WPNAV_SPEED, 5 m/s here, would leave no margin to catch up a leader flying at it).
        vn, ve = constrain_norm2(vn, ve, fc.params.get("PSC_VEL_XY_MAX"))
        distance = math.dist(me, leader.position)
        return FollowDemand(target, (vn, ve, vd), tuple(acc), self._yaw(p, leader, me, (vn, ve)),
                            distance)

    @staticmethod
    def _yaw(p: FollowParams, leader: LeaderState, me, velocity) -> float | None:
        if p.yaw_behave == YAW_FACE_LEAD:
            dn, de = leader.position[0] - me[0], leader.position[1] - me[1]
            return math.atan2(de, dn) if math.hypot(dn, de) > FACE_LEAD_MIN else None
        if p.yaw_behave == YAW_SAME_AS_LEAD:
            return leader.heading
        if p.yaw_behave == YAW_DIRECTION_OF_FLIGHT:
            return math.atan2(velocity[1], velocity[0]) if math.hypot(*velocity) > FLIGHT_DIR_MIN else None
        return None
