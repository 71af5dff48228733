"""Telemetry: the live state of one vehicle, updated from its messages (SI units)."""

import math
from collections import deque
from dataclasses import dataclass, field

from gcs.link.codec import mavlink
from gcs.modes import mode_name
from gcs.services.channel import ServiceClient

__all__ = ["VehicleState", "StatusText", "TelemetryClient", "LandedState"]


class LandedState:
    """MAV_LANDED_STATE values."""

    UNDEFINED = mavlink.MAV_LANDED_STATE_UNDEFINED
    ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
    LANDING = mavlink.MAV_LANDED_STATE_LANDING


@dataclass(frozen=True)
class StatusText:
    """One STATUSTEXT (chunks joined).

    Attributes
    ----------
    time : float
        Monotonic arrival time, s.
    severity : int
        MAV_SEVERITY (0 emergency … 7 debug).
    text : str
    """

    time: float
    severity: int
    text: str


@dataclass
class VehicleState:
    """Everything the ground station knows about a vehicle right now.

    Angles in radians, positions in degrees and metres, speeds in m/s, battery in
    volts/amperes and a 0..1 fraction. Unknown values are None.
    """

    system_id: int = 0
    component_id: int = 1
    mav_type: int = 0
    autopilot: int = 0
    base_mode: int = 0
    custom_mode: int = 0
    mode: str = ""
    armed: bool = False
    system_status: int = 0
    last_heartbeat: float = float("-inf")
    time_boot: float = None  # the vehicle's own clock (s since boot): simulated time on an emulator
    latitude_deg: float = None
    longitude_deg: float = None
    altitude_msl: float = None
    altitude_relative: float = None
    velocity_ned: tuple = None
    heading: float = None
    roll: float = None
    pitch: float = None
    yaw: float = None
    roll_rate: float = None
    pitch_rate: float = None
    yaw_rate: float = None
    airspeed: float = None
    groundspeed: float = None
    climb_rate: float = None
    throttle: float = None
    battery_voltage: float = None
    battery_current: float = None
    battery_remaining: float = None
    gps_fix_type: int = None
    gps_satellites: int = None
    gps_hdop: float = None
    home_latitude_deg: float = None
    home_longitude_deg: float = None
    home_altitude_msl: float = None
    landed_state: int = LandedState.UNDEFINED
    mission_current: int = None
    mission_total: int = None
    mission_state: int = None
    mission_reached: list = field(default_factory=list)
    status_texts: deque = field(default_factory=lambda: deque(maxlen=200))
    capabilities: int = None
    flight_sw_version: int = None
    # "off" (unsigned heartbeats), "signed" (signed, no key here to check them) or
    # "verified" (signed and checked with our key): from the last HEARTBEAT
    signing: str = "off"
    sensors_enabled: int = None          # SYS_STATUS MAV_SYS_STATUS_SENSOR bits
    sensors_healthy: int = None

    @property
    def in_failsafe(self):
        """True while the vehicle reports MAV_STATE_CRITICAL or EMERGENCY (a failsafe acts)."""
        return self.system_status in (mavlink.MAV_STATE_CRITICAL, mavlink.MAV_STATE_EMERGENCY)

    @property
    def fence_breached(self):
        """True while SYS_STATUS has the geofence enabled and unhealthy (outside the fence)."""
        bit = mavlink.MAV_SYS_STATUS_GEOFENCE
        return bool(self.sensors_enabled is not None and self.sensors_enabled & bit
                    and not self.sensors_healthy & bit)

    @property
    def has_home(self):
        """True once HOME_POSITION has arrived."""
        return self.home_latitude_deg is not None

    @property
    def last_reached(self):
        """Seq of the last MISSION_ITEM_REACHED, or None."""
        return self.mission_reached[-1] if self.mission_reached else None


class TelemetryClient(ServiceClient):
    """Keeps a `VehicleState` current from the vehicle's messages.

    Parameters
    ----------
    channel : Channel
    state : VehicleState
    on_update : callable, optional
        ``on_update(state, msg)`` after each message that changed the state.
    """

    def __init__(self, channel, state, on_update=None):
        super().__init__(channel)
        self.state = state
        self.on_update = on_update
        self._chunks = {}
        self._handlers = {
            "HEARTBEAT": self._heartbeat, "GLOBAL_POSITION_INT": self._global_position,
            "ATTITUDE": self._attitude, "VFR_HUD": self._vfr_hud, "SYS_STATUS": self._sys_status,
            "BATTERY_STATUS": self._battery, "GPS_RAW_INT": self._gps,
            "MISSION_CURRENT": self._mission_current,
            "MISSION_ITEM_REACHED": self._mission_reached, "STATUSTEXT": self._statustext,
            "HOME_POSITION": self._home, "EXTENDED_SYS_STATE": self._extended_sys_state,
            "AUTOPILOT_VERSION": self._autopilot_version,
        }

    def handle_message(self, msg):
        """Update the state from one message."""
        handler = self._handlers.get(msg.get_type())
        if handler is None:
            return
        if handler(msg) is not False and self.on_update is not None:
            self.on_update(self.state, msg)

    def _heartbeat(self, msg):
        s = self.state
        if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID or msg.get_srcComponent() != s.component_id:
            return False  # armed state and mode come from the autopilot only (as MAVSDK)
        s.mav_type, s.autopilot = msg.type, msg.autopilot
        s.base_mode, s.custom_mode = msg.base_mode, msg.custom_mode
        s.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        s.system_status = msg.system_status
        s.last_heartbeat = self.channel.now()
        buf = msg.get_msgbuf()
        if len(buf) >= 25 and buf[0] == 0xFD and buf[2] & mavlink.MAVLINK_IFLAG_SIGNED:
            signing = getattr(getattr(self.channel, "hub", None), "signing", None)
            # with a key loaded, only verified frames get this far (the framer checks)
            s.signing = "verified" if signing is not None and signing.enabled else "signed"
        else:
            s.signing = "off"
        if msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            s.mode = mode_name(msg.type, msg.custom_mode)
        else:
            s.mode = f"Mode(0x{msg.base_mode:02x})"

    def _global_position(self, msg):
        s = self.state
        s.latitude_deg, s.longitude_deg = msg.lat * 1e-7, msg.lon * 1e-7
        s.altitude_msl, s.altitude_relative = msg.alt * 1e-3, msg.relative_alt * 1e-3
        s.velocity_ned = (msg.vx * 1e-2, msg.vy * 1e-2, msg.vz * 1e-2)
        if msg.hdg != 65535:
            s.heading = math.radians(msg.hdg * 1e-2)

    def _attitude(self, msg):
        s = self.state
        s.time_boot = msg.time_boot_ms * 1e-3
        s.roll, s.pitch, s.yaw = msg.roll, msg.pitch, msg.yaw
        s.roll_rate, s.pitch_rate, s.yaw_rate = msg.rollspeed, msg.pitchspeed, msg.yawspeed

    def _vfr_hud(self, msg):
        s = self.state
        s.airspeed, s.groundspeed, s.climb_rate = msg.airspeed, msg.groundspeed, msg.climb
        s.throttle = msg.throttle / 100.0

    def _sys_status(self, msg):
        s = self.state
        s.sensors_enabled, s.sensors_healthy = msg.onboard_control_sensors_enabled, \
            msg.onboard_control_sensors_health
        if msg.voltage_battery != 65535:
            s.battery_voltage = msg.voltage_battery * 1e-3
        if msg.current_battery >= 0:
            s.battery_current = msg.current_battery * 1e-2
        if msg.battery_remaining >= 0:
            s.battery_remaining = msg.battery_remaining / 100.0

    def _battery(self, msg):
        s = self.state
        if msg.id != 0:
            return False
        if msg.current_battery >= 0:
            s.battery_current = msg.current_battery * 1e-2
        if msg.battery_remaining >= 0:
            s.battery_remaining = msg.battery_remaining / 100.0

    def _gps(self, msg):
        s = self.state
        s.gps_fix_type = msg.fix_type
        s.gps_satellites = msg.satellites_visible if msg.satellites_visible != 255 else None
        s.gps_hdop = msg.eph * 1e-2 if msg.eph != 65535 else None

    def _mission_current(self, msg):
        s = self.state
        s.mission_current = msg.seq
        total = getattr(msg, "total", 0)
        if total and total != 65535:
            s.mission_total = total
        state = getattr(msg, "mission_state", 0)
        s.mission_state = state or s.mission_state

    def _mission_reached(self, msg):
        reached = self.state.mission_reached
        if not reached or reached[-1] != msg.seq:
            reached.append(msg.seq)
        else:
            return False

    def _statustext(self, msg):
        # MAVLink 2 splits long texts into chunks sharing a nonzero id
        text_id, chunk = getattr(msg, "id", 0), getattr(msg, "chunk_seq", 0)
        text = msg.text
        if text_id:
            parts = self._chunks.setdefault(text_id, {})
            parts[chunk] = text
            if len(text) == 50:
                return False  # more to come
            text = "".join(parts[k] for k in sorted(parts))
            del self._chunks[text_id]
        self.state.status_texts.append(StatusText(self.channel.now(), msg.severity, text))

    def _home(self, msg):
        s = self.state
        s.home_latitude_deg, s.home_longitude_deg = msg.latitude * 1e-7, msg.longitude * 1e-7
        s.home_altitude_msl = msg.altitude * 1e-3

    def _extended_sys_state(self, msg):
        self.state.landed_state = msg.landed_state

    def _autopilot_version(self, msg):
        self.state.capabilities = msg.capabilities
        self.state.flight_sw_version = msg.flight_sw_version
