"""What every estimator provides: a :class:`NavState` per sensor frame and its health."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from autopilot.flight.geo import GeoReference
from autopilot.hal import SensorFrame

__all__ = ["NavState", "Estimator", "Health"]


@dataclass(frozen=True, slots=True)
class Health:
    """Estimator health, split the way failsafes need it.

    ``attitude`` is enough for STABILIZE/MANUAL/FBWA; ``position`` is needed by
    every mode that flies to a point. ``reason`` explains the first failure.
    """

    attitude: bool
    position: bool
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.attitude and self.position


@dataclass(frozen=True, slots=True)
class NavState:
    """The estimated vehicle state the controllers use (SI, radians).

    ``position_ned`` is about :attr:`origin` (the EKF origin: the first good GPS
    fix); ``rates`` are gyro rates with the estimated bias removed;
    ``accel_ned`` is the kinematic acceleration (gravity removed).
    """

    time: float
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    roll: float
    pitch: float
    yaw: float
    rates: tuple[float, float, float]
    accel_ned: tuple[float, float, float]
    dcm: tuple[float, ...]
    airspeed: float
    origin: GeoReference | None
    health: Health

    @property
    def alt_amsl(self) -> float:
        return (self.origin.alt_amsl if self.origin is not None else 0.0) - self.position_ned[2]

    @property
    def groundspeed(self) -> float:
        return (self.velocity_ned[0] ** 2 + self.velocity_ned[1] ** 2) ** 0.5


class Estimator(Protocol):
    """Turns sensor frames into navigation states."""

    def update(self, frame: SensorFrame, dt: float) -> NavState:
        """Fuse one frame taken ``dt`` seconds after the previous one."""
        ...

    @property
    def state(self) -> NavState:
        """The latest estimate."""
        ...

    def reset(self) -> None:
        """Forget everything (realign from the next frames)."""
        ...
