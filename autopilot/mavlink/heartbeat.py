"""HEARTBEAT: the vehicle's 1 Hz identity as an ArduPilot vehicle, and GCS liveness.

What ground stations key on (see mavlink-interop.md): component 1, type
HELICOPTER or FIXED_WING, autopilot ARDUPILOTMEGA, CUSTOM_MODE_ENABLED with the
ArduPilot mode number in ``custom_mode`` (pymavlink maps it to a mode name by
MAV_TYPE), GUIDED_ENABLED in position-controlled modes, SAFETY_ARMED when armed.
"""

from __future__ import annotations

from typing import Callable

from autopilot.interface import VehicleStatus
from autopilot.mavlink.messages import MAV_TYPES
from autopilot.mavlink.wire import Clock, Message, Sender, mavlink

__all__ = ["build_heartbeat", "base_mode_of", "HeartbeatServer", "GcsTracker"]

_BASE_FLAGS = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
               | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED)


def base_mode_of(status: VehicleStatus) -> int:
    """The HEARTBEAT ``base_mode`` flags for a snapshot."""
    mode = _BASE_FLAGS
    if status.guided_enabled:
        mode |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    if status.armed:
        mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    return mode


def build_heartbeat(status: VehicleStatus) -> Message:
    """HEARTBEAT as ArduPilot sends it (STANDBY on the ground, ACTIVE when flying,
    CRITICAL while armed with a failsafe in force)."""
    try:
        mav_type = MAV_TYPES[status.vehicle_type]
    except KeyError:
        raise ValueError(f"vehicle_type must be one of {sorted(MAV_TYPES)}, "
                         f"got {status.vehicle_type!r}") from None
    system_status = mavlink.MAV_STATE_ACTIVE if status.flying else mavlink.MAV_STATE_STANDBY
    if status.failsafe and status.armed:
        system_status = mavlink.MAV_STATE_CRITICAL  # as ArduPilot while a failsafe acts
    return mavlink.MAVLink_heartbeat_message(
        mav_type, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base_mode_of(status),
        max(0, int(status.mode_number)), system_status, 3)


class HeartbeatServer:
    """Sends HEARTBEAT every ``interval`` seconds of the injected clock.

    Parameters
    ----------
    send : callable(message)
    clock : callable() -> float, seconds
    interval : float, s (1 Hz: MAVSDK drops a link after 3 s without one)
    """

    def __init__(self, send: Sender, clock: Clock, interval: float = 1.0):
        self._send = send
        self._clock = clock
        self.interval = interval
        self._next = float("-inf")

    def update(self, status: Callable[[], VehicleStatus]) -> None:
        """Send a heartbeat if one is due; ``status`` is called only then."""
        now = self._clock()
        if now < self._next:
            return
        self._send(build_heartbeat(status()))
        # keep the cadence without drift, but never burst to catch up after a stall
        late = now - self._next
        self._next = self._next + self.interval if late < self.interval else now + self.interval

    def reset(self) -> None:
        """Send on the next update (after a reboot request)."""
        self._next = float("-inf")


class GcsTracker:
    """Remembers when each ground station (HEARTBEAT type GCS) was last heard."""

    def __init__(self, clock: Clock):
        self._clock = clock
        self._heard: dict[int, float] = {}

    def handle_heartbeat(self, msg: Message) -> None:
        if msg.type == mavlink.MAV_TYPE_GCS:
            self._heard[msg.get_srcSystem()] = self._clock()

    def last_heard(self, sysid: int | None = None) -> float | None:
        """Clock time of the last GCS heartbeat (from ``sysid``, or from any GCS)."""
        if sysid is not None:
            return self._heard.get(sysid)
        return max(self._heard.values(), default=None)

    @property
    def systems(self) -> list[int]:
        """System ids of every ground station heard so far."""
        return sorted(self._heard)
