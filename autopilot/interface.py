"""The contract between the MAVLink servers and the flight code.

``autopilot.mavlink`` speaks the protocol; ``autopilot.flight`` flies. They meet
only here: the servers read a :class:`VehicleStatus` snapshot and call the
:class:`FlightInterface` methods, which answer with a :class:`CommandOutcome`.
Everything is SI and radians; MAVLink scaling (1e7 degrees, centi-units) is
applied only inside ``autopilot.mavlink``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol, Sequence

__all__ = [
    "Outcome",
    "CommandOutcome",
    "MissionItem",
    "VehicleStatus",
    "FlightInterface",
]


class Outcome(IntEnum):
    """Result of a request to the flight code; values equal MAV_RESULT."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


@dataclass(frozen=True)
class CommandOutcome:
    """What the flight code says to a request, with the reason shown to the pilot."""

    outcome: Outcome
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.outcome == Outcome.ACCEPTED


@dataclass(frozen=True)
class MissionItem:
    """One mission item in SI units (the MAVLink servers convert from MISSION_ITEM_INT).

    ``command`` and ``frame`` are MAV_CMD and MAV_FRAME numbers; ``lat_deg`` and
    ``lon_deg`` are degrees (the only non-SI fields, as users think of them);
    ``alt`` is metres in ``frame``.
    """

    command: int
    frame: int = 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt: float = 0.0
    autocontinue: bool = True


@dataclass(frozen=True)
class VehicleStatus:
    """A snapshot of everything telemetry reports, taken once per telemetry tick."""

    time_boot: float = 0.0               # s since start
    vehicle_type: str = "heli"           # "heli" | "plane"
    mode_number: int = 0                 # ArduPilot custom_mode
    armed: bool = False
    flying: bool = False
    guided_enabled: bool = False         # position-controlled mode (sets GUIDED_ENABLED)
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_amsl: float = 0.0                # m
    alt_rel: float = 0.0                 # m above home
    position_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0)
    airspeed: float = 0.0
    groundspeed: float = 0.0
    climb_rate: float = 0.0
    heading: float = 0.0                 # rad, 0..2π
    throttle: float = 0.0                # 0..1
    battery_voltage: float = 0.0         # V
    battery_current: float = 0.0         # A
    battery_remaining: float = 1.0       # 0..1
    gps_fix_type: int = 3
    gps_satellites: int = 12
    gps_hdop: float = 0.8
    gps_lat_deg: float = 0.0
    gps_lon_deg: float = 0.0
    gps_alt_amsl: float = 0.0
    home_lat_deg: float = 0.0
    home_lon_deg: float = 0.0
    home_alt_amsl: float = 0.0
    home_set: bool = False
    mission_current: int = 0
    mission_count: int = 0
    mission_finished: bool = False
    wp_distance: float = 0.0             # m
    nav_bearing: float = 0.0             # rad
    target_bearing: float = 0.0          # rad
    nav_roll: float = 0.0                # rad, desired
    nav_pitch: float = 0.0               # rad, desired
    alt_error: float = 0.0               # m
    xtrack_error: float = 0.0            # m
    servo_pwm: tuple[int, ...] = ()      # µs per output channel
    rc_pwm: tuple[int, ...] = ()         # µs per RC channel
    sensors_present: int = 0             # MAV_SYS_STATUS_SENSOR bits
    sensors_enabled: int = 0
    sensors_healthy: int = 0
    landed_state: int = 1                # MAV_LANDED_STATE
    load: float = 0.0                    # 0..1 of the loop budget
    failsafe: int = 0                    # failsafes in force: 1 GCS, 2 battery, 4 geofence
    reached: Sequence[int] = field(default_factory=tuple)  # items reached since last snapshot
    ekf_flags: int = -1                  # EKF_STATUS_FLAGS; −1 = the estimator has no report
    ekf_ratios: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # vel, pos, hgt, mag test ratios


class FlightInterface(Protocol):
    """What the MAVLink servers may ask of the flight code."""

    def status(self) -> VehicleStatus: ...

    def arm(self, force: bool = False) -> CommandOutcome: ...

    def disarm(self, force: bool = False) -> CommandOutcome: ...

    def set_mode(self, mode_number: int) -> CommandOutcome: ...

    def takeoff(self, altitude: float) -> CommandOutcome: ...

    def land(self) -> CommandOutcome: ...

    def return_to_launch(self) -> CommandOutcome: ...

    def mission_start(self, first: int = 0, last: int = -1) -> CommandOutcome: ...

    def set_mission(self, items: Sequence[MissionItem]) -> CommandOutcome:
        """Replace the mission (item 0 is home); called only after a complete upload."""
        ...

    def mission(self) -> Sequence[MissionItem]: ...

    def set_mission_current(self, seq: int) -> CommandOutcome: ...

    def change_speed(self, speed: float) -> CommandOutcome: ...

    def set_home(self, lat_deg: float | None, lon_deg: float | None, alt_amsl: float | None) -> CommandOutcome:
        """Set home; ``None`` values mean 'use the current position'."""
        ...

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl: float | None, speed: float | None) -> CommandOutcome: ...

    def set_position_target(self, north: float | None, east: float | None, down: float | None,
                            vn: float | None, ve: float | None, vd: float | None,
                            yaw: float | None) -> CommandOutcome:
        """Guided-mode target in the local NED frame about home (``None`` = not set)."""
        ...

    def gcs_heartbeat(self, t: float) -> None:
        """Optional: a ground station's HEARTBEAT arrived at clock time ``t`` (GCS failsafe)."""
        ...

    def aux_function(self, function: int, position: int) -> CommandOutcome:
        """Optional: switch an ArduPilot aux function (RCx_OPTION number, e.g. 184 SystemID)
        to ``position`` 0 low, 1 middle, 2 high (MAV_CMD_DO_AUX_FUNCTION). Flight code
        without this method makes the command server answer MAV_RESULT_UNSUPPORTED."""
        ...
