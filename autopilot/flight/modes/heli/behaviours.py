"""Helicopter manoeuvres shared by several modes: take-off, waypoint, hold, land, RTL.

Each is a small state machine with ``start()``, ``run(dt)`` and ``done``;
modes and mission items compose them (ArduPilot's AUTO reuses the LAND and
RTL logic the same way). Positions are in the estimator's NED frame; heights
above ground are heights above home (there is no rangefinder).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from autopilot.flight.control.wpnav import stopping_point
from autopilot.flight.paramsets import BoundParams
from autopilot.params import ParamSpec, ParamType, param_group

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = [
    "LandParams", "RtlParams", "HELI_BEHAVIOUR_PARAMS",
    "Takeoff", "Waypoint", "Hold", "Land", "ReturnToLaunch",
]

TAKEOFF_ACCEPT = 1.0  # m: take-off altitude counts as reached within this


@dataclass(frozen=True)
class LandParams:
    """Landing descent (``LAND_*``)."""

    speed: float
    speed_high: float
    alt_low: float


@dataclass(frozen=True)
class RtlParams:
    """Return to launch (``RTL_*``)."""

    alt: float
    alt_final: float
    loit_time: float
    speed: float


@dataclass(frozen=True)
class YawBehaviour:
    """``WP_YAW_BEHAVIOR``: 0 hold heading, 1 face the next waypoint."""

    behavior: int


HELI_BEHAVIOUR_PARAMS = (
    param_group(
        "LAND_",
        ParamSpec("SPEED", 0.5, "m/s", (0.1, 3.0), increment=0.05,
                  description="Descent speed for the final stage of landing"),
        ParamSpec("SPEED_HIGH", 1.5, "m/s", (0.1, 5.0), increment=0.1,
                  description="Descent speed above LAND_ALT_LOW"),
        ParamSpec("ALT_LOW", 10.0, "m", (1.0, 100.0), increment=1.0,
                  description="Height above home where the slow final descent starts"),
    ),
    param_group(
        "RTL_",
        ParamSpec("ALT", 15.0, "m", (2.0, 300.0), increment=1.0,
                  description="Minimum height above home for the return"),
        ParamSpec("ALT_FINAL", 0.0, "m", (0.0, 300.0), increment=1.0,
                  description="Height to hold over home at the end (0 = land)"),
        ParamSpec("LOIT_TIME", 5.0, "s", (0.0, 300.0), increment=1.0,
                  description="Time to hover over home before the final descent"),
        ParamSpec("SPEED", 0.0, "m/s", (0.0, 20.0), increment=0.5,
                  description="Return speed (0 = WPNAV_SPEED)"),
    ),
    param_group(
        "WP_YAW_",
        ParamSpec("BEHAVIOR", 1, "", type=ParamType.INT8,
                  values={0: "Never change yaw", 1: "Face next waypoint"},
                  description="Heading while flying between waypoints"),
    ),
)


class Takeoff:
    """Climb vertically to ``altitude`` above home at ``WPNAV_SPEED_UP``."""

    def __init__(self, fc: "FlightController", altitude: float):
        self.fc = fc
        self.altitude = altitude
        self.target = fc.nav.position_ned

    def start(self) -> None:
        p = self.fc.nav.position_ned
        self.target = (p[0], p[1], self.fc.home_ned[2] - self.altitude)
        start = p if p[2] > self.target[2] else self.target
        self.fc.pilot.track.set_segment(start, self.target)
        self.fc.takeoff_requested()

    def run(self, dt: float) -> None:
        fc = self.fc
        tgt, vel = fc.pilot.track.update(fc.nav.position_ned, dt)
        fc.pilot.fly_to(fc.nav, dt, (self.target[0], self.target[1], tgt[2]), (0.0, 0.0, vel[2]),
                        on_ground=fc.landed)

    @property
    def done(self) -> bool:
        return (self.fc.pilot.track.finished and not self.fc.landed
                and abs(self.fc.nav.position_ned[2] - self.target[2]) < TAKEOFF_ACCEPT)


class Waypoint:
    """Fly the straight track to ``destination``; done within ``radius`` of it."""

    def __init__(self, fc: "FlightController", destination, radius: float | None = None,
                 speed: float | None = None):
        self.fc = fc
        self.destination = tuple(destination)
        self.radius = radius if radius and radius > 0.0 else fc.params.get("WPNAV_RADIUS")
        self.speed = speed
        self._yaw = BoundParams(fc.params, YawBehaviour, "WP_YAW_")

    def start(self, origin=None) -> None:
        fc = self.fc
        if origin is None:
            origin = stopping_point(fc.nav.position_ned, fc.nav.velocity_ned,
                                    fc.params.get("WPNAV_ACCEL"))
        fc.pilot.track.set_segment(origin, self.destination)
        fc.pilot.track.speed_override = self.speed or fc.speed_override

    def run(self, dt: float) -> None:
        fc = self.fc
        tgt, vel = fc.pilot.track.update(fc.nav.position_ned, dt)
        yaw = None
        if self._yaw.value.behavior == 1:
            yaw = fc.pilot.heading_to(fc.nav, self.destination)
            if yaw is None or fc.pilot.track.finished:
                yaw = None
            elif math.hypot(self.destination[0] - fc.nav.position_ned[0],
                            self.destination[1] - fc.nav.position_ned[1]) < 2.0 * self.radius:
                yaw = None  # close in: keep the heading rather than chase the point
        fc.pilot.fly_to(fc.nav, dt, tgt, vel, yaw=yaw)

    @property
    def distance(self) -> float:
        p = self.fc.nav.position_ned
        return math.dist(p, self.destination)

    @property
    def done(self) -> bool:
        return self.fc.pilot.track.finished and self.distance <= self.radius


class Hold:
    """Hold a point (default: where the vehicle can stop), for ``duration`` if given."""

    def __init__(self, fc: "FlightController", point=None, duration: float | None = None):
        self.fc = fc
        self.point = point
        self.duration = duration
        self.elapsed = 0.0

    def start(self) -> None:
        fc = self.fc
        if self.point is None:
            self.point = stopping_point(fc.nav.position_ned, fc.nav.velocity_ned,
                                        fc.params.get("WPNAV_ACCEL"))
        self.elapsed = 0.0

    def run(self, dt: float) -> None:
        fc = self.fc
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        self.elapsed += dt
        fc.pilot.fly_to(fc.nav, dt, self.point)

    @property
    def done(self) -> bool:
        return self.duration is not None and self.elapsed >= self.duration


class Land:
    """Optionally fly to ``point`` (horizontal), then descend and touch down.

    The descent is ``LAND_SPEED_HIGH`` above ``LAND_ALT_LOW`` and ``LAND_SPEED``
    below; the land detector ends it.
    """

    def __init__(self, fc: "FlightController", point=None):
        self.fc = fc
        self.point = point
        self._p = BoundParams(fc.params, LandParams, "LAND_")
        self._approach: Waypoint | None = None
        self.xy = (0.0, 0.0)

    def start(self) -> None:
        fc = self.fc
        p = fc.nav.position_ned
        if self.point is not None and math.hypot(self.point[0] - p[0], self.point[1] - p[1]) > 2.0:
            self._approach = Waypoint(fc, (self.point[0], self.point[1], p[2]))
            self._approach.start()
            self.xy = (self.point[0], self.point[1])
        else:
            stop = stopping_point(p, fc.nav.velocity_ned, fc.params.get("WPNAV_ACCEL"))
            self.xy = (stop[0], stop[1]) if self.point is None else (self.point[0], self.point[1])

    @property
    def descending(self) -> bool:
        return self._approach is None

    @property
    def destination(self) -> tuple[float, float, float]:
        """The touch-down point (height: home's)."""
        return (self.xy[0], self.xy[1], self.fc.home_ned[2])

    def run(self, dt: float) -> None:
        fc = self.fc
        if fc.landed:
            fc.pilot.idle(fc.nav)
            return
        if self._approach is not None:
            self._approach.run(dt)
            if self._approach.done:
                self._approach = None
            return
        p = self._p.value
        height = fc.home_ned[2] - fc.nav.position_ned[2]
        rate = p.speed if height < p.alt_low else max(p.speed, p.speed_high)
        fc.pilot.fly_to(fc.nav, dt, (self.xy[0], self.xy[1], fc.nav.position_ned[2]),
                        climb_rate=-rate)

    @property
    def done(self) -> bool:
        return self.fc.landed


class ReturnToLaunch:
    """Climb to ``RTL_ALT``, fly home, hover ``RTL_LOIT_TIME``, then land or hold."""

    def __init__(self, fc: "FlightController"):
        self.fc = fc
        self._p = BoundParams(fc.params, RtlParams, "RTL_")
        self.stage = "climb"
        self._step = None

    def start(self) -> None:
        fc = self.fc
        p = fc.nav.position_ned
        self.rtl_down = min(p[2], fc.home_ned[2] - self._p.value.alt)
        self.stage = "climb"
        stop = stopping_point(p, fc.nav.velocity_ned, fc.params.get("WPNAV_ACCEL"))
        self._step = Waypoint(fc, (stop[0], stop[1], self.rtl_down), radius=1.0)
        self._step.start(origin=(stop[0], stop[1], p[2]))

    def _next(self) -> None:
        fc = self.fc
        rp = self._p.value
        home = fc.home_ned
        if self.stage == "climb":
            self.stage = "return"
            self._step = Waypoint(fc, (home[0], home[1], self.rtl_down), radius=2.0,
                                  speed=rp.speed or None)
            self._step.start(origin=self._step_destination())
        elif self.stage == "return":
            self.stage = "loiter"
            self._step = Hold(fc, (home[0], home[1], self.rtl_down), duration=rp.loit_time)
            self._step.start()
        elif self.stage == "loiter":
            if rp.alt_final > 0.0:
                self.stage = "final"
                self._step = Waypoint(fc, (home[0], home[1], home[2] - rp.alt_final), radius=1.0)
                self._step.start(origin=(home[0], home[1], self.rtl_down))
            else:
                self.stage = "land"
                self._step = Land(fc, (home[0], home[1]))
                self._step.start()
        elif self.stage == "final":
            self.stage = "hold"
            self._step = Hold(fc, self._step_destination())
            self._step.start()

    def _step_destination(self):
        return getattr(self._step, "destination", self.fc.nav.position_ned)

    def run(self, dt: float) -> None:
        if self._step.done and self.stage not in ("land", "hold"):
            self._next()
        self._step.run(dt)

    @property
    def target(self):
        step = self._step
        return getattr(step, "destination", None) or getattr(step, "point", None)

    @property
    def done(self) -> bool:
        return self.stage == "land" and self.fc.landed
