"""Plane manoeuvres shared by its modes: track, loiter, take-off, landing approach.

Each has ``start()``, ``run(dt)`` and ``done``. Heights are metres above the
estimator origin (what TECS flies); positions are estimator NED.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from autopilot.flight.control.l1 import waypoint_reached
from autopilot.flight.vecmath import wrap_pi

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["Track", "Loiter", "Takeoff", "Landing"]

GROUND_ROLL_HEIGHT = 5.0  # m: below this the take-off keeps the wings level and steers by rudder
STEER_GAIN = 2.0          # normalised rudder per rad of heading error on the ground roll


def _height(point) -> float:
    return -point[2]


class Track:
    """Fly from ``origin`` to ``destination`` on the L1 track.

    The height demand slides linearly along the leg (ArduPilot's altitude
    slope), so a climb between waypoints is spread over the leg. Done within
    the acceptance distance (``radius``, else ``WP_RADIUS``, shortened for
    gentle turns) or when past the line through the destination.
    """

    def __init__(self, fc: "FlightController", destination, origin=None, radius: float | None = None):
        self.fc = fc
        self.destination = tuple(destination)
        self.origin = None if origin is None else tuple(origin)
        self.radius = radius if radius and radius > 0.0 else None
        self.reason = ""
        self._done = False

    def start(self) -> None:
        if self.origin is None:
            p = self.fc.nav.position_ned
            self.origin = (p[0], p[1], self.destination[2])
        self._done = False

    def _height_demand(self) -> float:
        o, d = self.origin, self.destination
        length = math.hypot(d[0] - o[0], d[1] - o[1])
        if length < 1.0:
            return _height(d)
        p = self.fc.nav.position_ned
        s = ((p[0] - o[0]) * (d[0] - o[0]) + (p[1] - o[1]) * (d[1] - o[1])) / (length * length)
        s = min(1.0, max(0.0, s))
        return _height(o) + s * (_height(d) - _height(o))

    def run(self, dt: float) -> None:
        fc = self.fc
        fc.pilot.fly_track(fc.nav, dt, self.origin, self.destination, self._height_demand())
        if not self._done:
            radius = self.radius or fc.pilot.wp.value.radius
            acceptance = fc.pilot.l1.turn_distance(fc.nav, radius)
            self._done, self.reason = waypoint_reached(fc.nav.position_ned, self.origin,
                                                       self.destination, acceptance)

    @property
    def done(self) -> bool:
        return self._done


class Loiter:
    """Circle ``center`` at ``radius`` (negative: anticlockwise); ``duration`` s once on it."""

    def __init__(self, fc: "FlightController", center, radius: float | None = None,
                 duration: float | None = None):
        self.fc = fc
        self.center = tuple(center)
        self.radius = radius
        self.duration = duration
        self.elapsed = 0.0
        self.reached = False

    @property
    def destination(self):
        return self.center

    def start(self) -> None:
        if not self.radius:
            self.radius = self.fc.pilot.wp.value.loiter_rad
        self.elapsed = 0.0
        self.reached = False

    def run(self, dt: float) -> None:
        fc = self.fc
        out = fc.pilot.fly_loiter(fc.nav, dt, self.center, self.radius, _height(self.center))
        if not self.reached:
            p = fc.nav.position_ned
            dist = math.hypot(p[0] - self.center[0], p[1] - self.center[1])
            self.reached = out.on_circle or dist <= abs(self.radius) + 5.0
        if self.reached:
            self.elapsed += dt

    @property
    def done(self) -> bool:
        return self.duration is not None and self.reached and self.elapsed >= self.duration


class Takeoff:
    """Full take-off throttle, wings level on the initial heading, climb to ``altitude``.

    On the ground the pitch is held level until ``TKOFF_ROTATE_SPD``; then the
    climb pitch ``TKOFF_PITCH_DEG`` (or ``min_pitch`` of a mission item, if larger).
    """

    def __init__(self, fc: "FlightController", altitude: float, min_pitch_deg: float = 0.0):
        self.fc = fc
        self.altitude = altitude
        self.min_pitch = min_pitch_deg
        self.heading = fc.nav.yaw
        self.point = fc.nav.position_ned

    @property
    def destination(self):
        p = self.point
        return (p[0], p[1], self.fc.home_ned[2] - self.altitude)

    def start(self) -> None:
        self.heading = self.fc.nav.yaw
        self.point = self.fc.nav.position_ned
        self.fc.takeoff_requested()

    def run(self, dt: float) -> None:
        fc = self.fc
        tp = fc.pilot.takeoff_params.value
        nav = fc.nav
        airspeed = nav.airspeed if math.isfinite(nav.airspeed) else nav.groundspeed
        height = fc.height_above_home()
        low = height < GROUND_ROLL_HEIGHT
        pitch = 0.0
        if airspeed >= tp.rotate_spd or not low:
            pitch = math.radians(max(tp.pitch_deg, self.min_pitch))
        guidance = fc.pilot.l1.update_heading_hold(nav, self.heading)
        fc.pilot.last_l1 = guidance
        # On the runway and just after lift-off: wings level, heading held with the rudder
        # (it steers the wheel too); higher up the L1 heading hold banks as usual.
        bank = 0.0 if low else guidance.bank
        rudder = STEER_GAIN * wrap_pi(self.heading - nav.yaw) if low else 0.0
        fc.pilot.fly_attitude(nav, dt, bank, pitch, tp.thr_max, rudder=rudder)

    @property
    def done(self) -> bool:
        return not self.fc.landed and self.fc.height_above_home() >= self.altitude - 2.0


class Landing:
    """Approach ``point`` from ``origin`` on a straight glide to the ground, flare, touch down."""

    def __init__(self, fc: "FlightController", point, origin=None):
        self.fc = fc
        self.point = tuple(point)
        self.origin = None if origin is None else tuple(origin)
        self.flaring = False
        self.heading = 0.0

    @property
    def destination(self):
        return self.point

    @property
    def descending(self) -> bool:
        return True

    def start(self) -> None:
        if self.origin is None:
            self.origin = self.fc.nav.position_ned
        self.heading = math.atan2(self.point[1] - self.origin[1], self.point[0] - self.origin[0])
        self.flaring = False

    def run(self, dt: float) -> None:
        fc = self.fc
        nav = fc.nav
        lp = fc.pilot.land_params.value
        if fc.landed:
            fc.pilot.fly_attitude(nav, dt, 0.0, 0.0, 0.0)
            return
        if not self.flaring and fc.height_above_home() <= lp.flare_alt:
            self.flaring = True
        if self.flaring:
            guidance = fc.pilot.l1.update_heading_hold(nav, self.heading)
            fc.pilot.fly_attitude(nav, dt, 0.5 * guidance.bank, math.radians(lp.pitch_deg), 0.0)
            return
        o, d = self.origin, self.point
        length = math.hypot(d[0] - o[0], d[1] - o[1])
        p = nav.position_ned
        remaining = math.hypot(d[0] - p[0], d[1] - p[1])
        frac = 0.0 if length < 1.0 else min(1.0, remaining / length)
        home_h = -fc.home_ned[2]
        target_h = home_h + frac * (-o[2] - home_h)
        fc.pilot.fly_track(nav, dt, o, d, target_h)

    @property
    def done(self) -> bool:
        return self.fc.landed
