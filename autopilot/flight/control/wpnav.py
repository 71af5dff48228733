"""Straight-line track shaping for the helicopter (as ArduPilot's AC_WPNav).

A target point (the "carrot") moves along the 3-D segment from origin to
destination. Its speed rises at ``WPNAV_ACCEL`` up to ``WPNAV_SPEED`` (and the
climb/descent limits on the vertical component), falls as
``√(2·a·remaining)`` so it stops at the destination, and waits when it gets
more than a leash length ahead of the vehicle. The position controller tracks
the carrot with its velocity as feed-forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.paramsets import BoundParams
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = ["WpnavParams", "WPNAV_PARAMS", "TrackFollower", "stopping_point"]


@dataclass(frozen=True)
class WpnavParams:
    """Waypoint-navigation speeds and limits (``WPNAV_*``)."""

    speed: float
    radius: float
    speed_up: float
    speed_dn: float
    accel: float
    leash: float


WPNAV_PARAMS = param_group(
    "WPNAV_",
    ParamSpec("SPEED", 5.0, "m/s", (0.2, 20.0), increment=0.5,
              description="Horizontal speed between waypoints"),
    ParamSpec("RADIUS", 2.0, "m", (0.1, 50.0), increment=0.1,
              description="Default distance at which a waypoint counts as reached"),
    ParamSpec("SPEED_UP", 2.5, "m/s", (0.1, 10.0), increment=0.1,
              description="Climb speed between waypoints"),
    ParamSpec("SPEED_DN", 1.5, "m/s", (0.1, 10.0), increment=0.1,
              description="Descent speed between waypoints"),
    ParamSpec("ACCEL", 2.5, "m/s/s", (0.2, 10.0), increment=0.1,
              description="Acceleration of the target along the track"),
    ParamSpec("LEASH", 4.0, "m", (0.5, 50.0), increment=0.5, user="Advanced",
              description="How far the target may run ahead of the vehicle"),
)


def stopping_point(pos, vel, accel: float) -> tuple[float, float, float]:
    """Where the vehicle would stop from ``vel`` braking at ``accel`` (horizontal only)."""
    vn, ve = vel[0], vel[1]
    speed = math.hypot(vn, ve)
    if speed < 1e-3 or accel <= 0.0:
        return (pos[0], pos[1], pos[2])
    d = speed * speed / (2.0 * accel)
    return (pos[0] + vn / speed * d, pos[1] + ve / speed * d, pos[2])


class TrackFollower:
    """The moving target along one segment.

    Parameters
    ----------
    params : ParamStore
        Holding :data:`WPNAV_PARAMS`.
    """

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, WpnavParams, "WPNAV_")
        self.speed_override: float | None = None  # DO_CHANGE_SPEED / change_speed
        self.set_segment((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    @property
    def params(self) -> WpnavParams:
        return self._p.value

    def set_segment(self, origin, destination, start_speed: float = 0.0) -> None:
        """Start a new segment; ``start_speed`` carries the speed over from the last one."""
        self.origin = tuple(origin)
        self.destination = tuple(destination)
        d = [destination[i] - origin[i] for i in range(3)]
        self.length = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        self.unit = (1.0, 0.0, 0.0) if self.length < 1e-6 else tuple(x / self.length for x in d)
        self.along = 0.0
        self.speed = max(0.0, start_speed)
        self.target = self.origin
        self.target_vel = (0.0, 0.0, 0.0)

    @property
    def finished(self) -> bool:
        """The target has reached the destination."""
        return self.along >= self.length - 1e-3

    def _speed_limit(self) -> float:
        p = self._p.value
        horizontal = self.speed_override or p.speed
        uh = math.hypot(self.unit[0], self.unit[1])
        limit = horizontal / uh if uh > 1e-6 else math.inf
        uz = self.unit[2]
        if uz < -1e-6:
            limit = min(limit, p.speed_up / -uz)
        elif uz > 1e-6:
            limit = min(limit, p.speed_dn / uz)
        return limit

    def update(self, position, dt: float):
        """Advance the target; returns ``(target, target_velocity)`` in NED."""
        p = self._p.value
        remaining = max(0.0, self.length - self.along)
        wanted = min(self._speed_limit(), math.sqrt(2.0 * p.accel * remaining))
        # Wait for the vehicle when the target is a leash ahead of it.
        rel = [position[i] - self.origin[i] for i in range(3)]
        vehicle_along = rel[0] * self.unit[0] + rel[1] * self.unit[1] + rel[2] * self.unit[2]
        if self.along - vehicle_along > p.leash:
            wanted = min(wanted, self.speed * 0.5)
        step = p.accel * dt
        self.speed = min(wanted, self.speed + step) if wanted >= self.speed else max(wanted, self.speed - 2.0 * step)
        self.along = min(self.length, self.along + self.speed * dt)
        if self.along >= self.length:
            self.speed = 0.0
        u = self.unit
        self.target = tuple(self.origin[i] + u[i] * self.along for i in range(3))
        self.target_vel = tuple(u[i] * self.speed for i in range(3))
        return self.target, self.target_vel
