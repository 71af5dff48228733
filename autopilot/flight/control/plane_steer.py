"""Ground steering of a plane (as ArduPilot's AP_SteerController with ``GROUND_STEER_ALT``).

Below ``GROUND_STEER_ALT`` above home the rudder (which turns the nose wheel
too) is driven by this controller instead of the yaw damper:

* the runway line: a heading demand that is the runway heading turned back
  towards the centre line by ``atan(offset / look-ahead)`` (limited to
  ``STEER_XTRK_MAX``), the look-ahead growing with ground speed, so a drift
  off the centre line is flown out rather than held;
* heading → yaw-rate demand over ``STEER2SRV_TCONST``, limited to
  ``STEER2SRV_RMAX``. On the wheels (``on_wheels``) the error is taken
  against the ground course (GPS-aided velocity), as ArduPlane holds a course
  on the runway: there course and heading agree, and the course does not
  carry the compass heading error a tilt error gives while the aircraft
  accelerates; the estimated heading is used at walking pace, blended over
  ``STEER2SRV_MINSPD``…2×. In the air (the flare) the heading is held, so a
  crab into a crosswind is taken out before the wheels touch;
* yaw rate → rudder: on wheels the yaw rate a steering angle gives grows with
  speed (``r ≈ V·δ/wheelbase``), so the feed-forward (``STEER2SRV_FF``) and
  proportional (``STEER2SRV_P``) terms are divided by the ground speed,
  floored at ``STEER2SRV_MINSPD``. The integrator (``STEER2SRV_I``, limited to
  ``STEER2SRV_IMAX``) is not: what it must hold is a steady yaw moment (a
  crosswind weathervaning the aircraft), which needs rudder whatever the speed.

The output is the normalised rudder channel (positive yaws right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import clamp, wrap_pi
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = ["SteerParams", "STEER_PARAMS", "GroundSteer", "runway_offset"]

LOOKAHEAD_TIME = 3.0  # s of ground travel over which a centre-line offset is steered out
LOOKAHEAD_MIN = 5.0   # m: the look-ahead at walking pace (keeps the correction gentle)


@dataclass(frozen=True)
class SteerParams:
    """``STEER2SRV_*``: the ground steering controller."""

    tconst: float
    p: float
    i: float
    ff: float
    imax: float
    minspd: float
    rmax: float


@dataclass(frozen=True)
class _GroundAlt:
    ground_steer_alt: float
    steer_xtrk_max: float


STEER_PARAMS = (
    param_group(
        "STEER2SRV_",
        ParamSpec("TCONST", 0.75, "s", (0.2, 5.0), increment=0.05,
                  description="Time constant from heading error to yaw-rate demand on the ground"),
        ParamSpec("P", 1.0, "m/rad", (0.0, 10.0), increment=0.05,
                  description="Rudder per yaw-rate error, times ground speed"),
        ParamSpec("I", 1.0, "", (0.0, 10.0), increment=0.05,
                  description="Rudder per second per rad/s of yaw-rate error (integrator)"),
        ParamSpec("FF", 2.0, "m/rad", (0.0, 10.0), increment=0.05,
                  description="Rudder per yaw-rate demand, times ground speed (wheelbase/steer ratio)"),
        ParamSpec("IMAX", 1.0, "", (0.0, 1.0), increment=0.01,
                  description="Largest rudder the integrator may hold"),
        ParamSpec("MINSPD", 2.0, "m/s", (0.1, 10.0), increment=0.1,
                  description="Ground speed floor in the speed scaling"),
        ParamSpec("RMAX", 30.0, "deg/s", (1.0, 180.0), increment=1.0,
                  description="Largest yaw-rate demand on the ground"),
    ),
    (
        ParamSpec("GROUND_STEER_ALT", 1.0, "m", (0.0, 50.0), increment=0.1,
                  description="Below this height above home the rudder steers for the runway "
                              "(0 = never)"),
        ParamSpec("STEER_XTRK_MAX", 10.0, "deg", (0.0, 45.0), increment=1.0,
                  description="Largest heading correction towards the runway centre line"),
    ),
)


def runway_offset(position, start, heading: float) -> tuple[float, float]:
    """``(along, right)``: distance along the runway from ``start`` and offset to its right (m)."""
    dn, de = position[0] - start[0], position[1] - start[1]
    c, s = math.cos(heading), math.sin(heading)
    return dn * c + de * s, -dn * s + de * c


class GroundSteer:
    """Heading hold on the runway through the rudder and nose wheel (module docstring)."""

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, SteerParams, "STEER2SRV_")
        self._alt = BoundParams(params, _GroundAlt, "")
        self.integrator = 0.0

    @property
    def altitude(self) -> float:
        """``GROUND_STEER_ALT`` (m; 0 disables ground steering)."""
        return self._alt.value.ground_steer_alt

    def active(self, height: float) -> bool:
        """Whether the rudder steers for the runway at ``height`` above home."""
        alt = self._alt.value.ground_steer_alt
        return alt > 0.0 and height < alt

    def reset(self) -> None:
        self.integrator = 0.0

    def line_heading(self, nav: NavState, start, heading: float) -> float:
        """The heading that flies back onto the line through ``start`` along ``heading``."""
        _, right = runway_offset(nav.position_ned, start, heading)
        lookahead = max(LOOKAHEAD_MIN, LOOKAHEAD_TIME * nav.groundspeed)
        limit = math.radians(self._alt.value.steer_xtrk_max)
        return wrap_pi(heading - clamp(math.atan2(right, lookahead), -limit, limit))

    def update(self, nav: NavState, heading: float, dt: float, on_wheels: bool = True) -> float:
        """Normalised rudder (positive right) that turns the nose onto ``heading`` (rad)."""
        p = self._p.value
        rmax = math.radians(p.rmax)
        error = wrap_pi(heading - nav.yaw)
        gs = nav.groundspeed
        weight = clamp((gs - p.minspd) / p.minspd, 0.0, 1.0) if on_wheels else 0.0
        if weight > 0.0:
            v = nav.velocity_ned
            course_error = wrap_pi(heading - math.atan2(v[1], v[0]))
            error = wrap_pi(error + weight * wrap_pi(course_error - error))
        rate_dem = clamp(error / p.tconst, -rmax, rmax)
        rate_err = rate_dem - nav.rates[2]
        speed = max(nav.groundspeed, p.minspd)
        if dt > 0.0 and p.i > 0.0:
            self.integrator = clamp(self.integrator + p.i * rate_err * dt, -p.imax, p.imax)
        elif p.i <= 0.0:
            self.integrator = 0.0
        return clamp((p.ff * rate_dem + p.p * rate_err) / speed + self.integrator, -1.0, 1.0)
