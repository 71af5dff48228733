"""What every estimator provides: a :class:`NavState` per sensor frame and its health."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from autopilot.flight.geo import GeoReference
from autopilot.hal import SensorFrame

__all__ = ["NavState", "Estimator", "Health", "EstimatorReport", "EKF_FLAGS", "flags_from_health"]

# EKF_STATUS_FLAGS bits (MAVLink common; the flight code does not import pymavlink).
EKF_FLAGS = {
    "attitude": 1, "velocity_horiz": 2, "velocity_vert": 4, "pos_horiz_rel": 8,
    "pos_horiz_abs": 16, "pos_vert_abs": 32, "pos_vert_agl": 64, "const_pos_mode": 128,
    "pred_pos_horiz_rel": 256, "pred_pos_horiz_abs": 512, "uninitialized": 1024,
    "gps_glitching": 32768,
}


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
class EstimatorReport:
    """What EKF_STATUS_REPORT carries, plus the filter's own standard deviations.

    The ``*_ratio`` fields are innovation test ratios as ArduPilot reports them:
    the normalised innovation over its gate, √(y² / (gate² S)); below 0.5 is
    good, above 1 the measurement was rejected. The ``*_sd`` fields are the
    filter's 1σ (m, m/s, rad) from its covariance (0 for filters without one).
    """

    kind: str
    flags: int
    velocity_ratio: float = 0.0
    pos_horiz_ratio: float = 0.0
    pos_vert_ratio: float = 0.0
    compass_ratio: float = 0.0
    position_sd: float = 0.0
    velocity_sd: float = 0.0
    height_sd: float = 0.0
    attitude_sd: float = 0.0
    dead_reckoning: bool = False
    update_us: float = 0.0


def flags_from_health(health: Health, initialised: bool, origin_set: bool, glitching: bool) -> int:
    """EKF_STATUS_FLAGS of a filter that knows only its :class:`Health` (no covariance)."""
    if not initialised:
        return EKF_FLAGS["uninitialized"]
    flags = 0
    if health.attitude:
        flags |= EKF_FLAGS["attitude"]
        if origin_set:
            flags |= (EKF_FLAGS["velocity_horiz"] | EKF_FLAGS["velocity_vert"]
                      | EKF_FLAGS["pos_vert_abs"] | EKF_FLAGS["pred_pos_horiz_rel"])
        else:
            flags |= EKF_FLAGS["const_pos_mode"]
    if health.position:
        flags |= EKF_FLAGS["pos_horiz_rel"] | EKF_FLAGS["pos_horiz_abs"] | EKF_FLAGS["pred_pos_horiz_abs"]
    if glitching:
        flags |= EKF_FLAGS["gps_glitching"]
    return flags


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
