"""Telemetry messages built from a :class:`~autopilot.interface.VehicleStatus` snapshot.

Pure functions, one per message: SI in, MAVLink scaling (1e7 degrees, mm, cm/s,
centidegrees, mV, cA) out. Values that do not fit a field are clamped rather than
letting ``struct`` raise in the middle of a telemetry tick.
"""

from __future__ import annotations

import math

from autopilot.interface import VehicleStatus
from autopilot.mavlink.wire import Message, deg_to_e7, mavlink

__all__ = [
    "FIRMWARE_VERSION",
    "DEFAULT_SENSOR_BITS",
    "MAV_TYPES",
    "AUTO_MODES",
    "time_boot_ms",
    "build_sys_status",
    "build_attitude",
    "build_global_position_int",
    "build_local_position_ned",
    "build_gps_raw_int",
    "build_vfr_hud",
    "build_home_position",
    "build_extended_sys_state",
    "build_battery_status",
    "build_nav_controller_output",
    "build_servo_output_raw",
    "build_rc_channels",
    "build_system_time",
    "build_mission_current",
    "build_mission_item_reached",
    "build_autopilot_version",
    "build_ekf_status_report",
    "encode_version",
]

FIRMWARE_VERSION = (4, 5, 0)   # reported as ArduPilot 4.x so QGC picks its ArduPilot metadata
_FIRMWARE_TYPE_OFFICIAL = 255  # FIRMWARE_VERSION_TYPE_OFFICIAL

MAV_TYPES = {"heli": mavlink.MAV_TYPE_HELICOPTER, "plane": mavlink.MAV_TYPE_FIXED_WING}
AUTO_MODES = {"heli": 3, "plane": 10}  # ArduPilot AUTO mode numbers

_S = mavlink
# What SYS_STATUS reports when the flight code leaves the sensor words at 0: an
# ArduPilot-like healthy set, including PREARM_CHECK (MAVSDK's "armable").
DEFAULT_SENSOR_BITS = (
    _S.MAV_SYS_STATUS_SENSOR_3D_GYRO | _S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | _S.MAV_SYS_STATUS_SENSOR_3D_MAG | _S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | _S.MAV_SYS_STATUS_SENSOR_GPS | _S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | _S.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | _S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | _S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | _S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | _S.MAV_SYS_STATUS_SENSOR_BATTERY
    | _S.MAV_SYS_STATUS_PREARM_CHECK
)
_UINT16_MAX = 65535
_INT16 = (-32768, 32767)


def time_boot_ms(status: VehicleStatus) -> int:
    return int(status.time_boot * 1000.0) & 0xFFFFFFFF


def _time_usec(status: VehicleStatus) -> int:
    return max(0, int(status.time_boot * 1e6))


def build_sys_status(status: VehicleStatus, errors_comm: int = 0) -> Message:
    present = status.sensors_present or DEFAULT_SENSOR_BITS
    enabled = status.sensors_enabled or present
    health = status.sensors_healthy
    if not status.sensors_healthy and not status.sensors_present:
        health = present if status.gps_fix_type >= 3 else present & ~_S.MAV_SYS_STATUS_SENSOR_GPS
    return mavlink.MAVLink_sys_status_message(
        present, enabled, health,
        _clamp(status.load * 1000.0, 0, _UINT16_MAX),
        _millivolts(status.battery_voltage),
        _centiamps(status.battery_current),
        _percent(status.battery_remaining),
        0, _clamp(errors_comm, 0, _UINT16_MAX), 0, 0, 0, 0,
    )


def build_attitude(status: VehicleStatus) -> Message:
    p, q, r = status.rates
    return mavlink.MAVLink_attitude_message(
        time_boot_ms(status), status.roll, status.pitch, _wrap_pi(status.yaw), p, q, r)


def build_global_position_int(status: VehicleStatus) -> Message:
    vn, ve, vd = status.velocity_ned
    return mavlink.MAVLink_global_position_int_message(
        time_boot_ms(status), deg_to_e7(status.lat_deg), deg_to_e7(status.lon_deg),
        _clamp(status.alt_amsl * 1000.0, -2 ** 31, 2 ** 31 - 1),
        _clamp(status.alt_rel * 1000.0, -2 ** 31, 2 ** 31 - 1),
        _cm_s(vn), _cm_s(ve), _cm_s(vd), _centidegrees(status.heading))


def build_local_position_ned(status: VehicleStatus) -> Message:
    x, y, z = status.position_ned
    vx, vy, vz = status.velocity_ned
    return mavlink.MAVLink_local_position_ned_message(time_boot_ms(status), x, y, z, vx, vy, vz)


def build_gps_raw_int(status: VehicleStatus) -> Message:
    vn, ve, _ = status.velocity_ned
    speed = math.hypot(vn, ve)
    cog = _centidegrees(math.atan2(ve, vn)) if speed > 0.1 else _UINT16_MAX
    lat = status.gps_lat_deg if status.gps_fix_type >= 2 else 0.0
    lon = status.gps_lon_deg if status.gps_fix_type >= 2 else 0.0
    return mavlink.MAVLink_gps_raw_int_message(
        _time_usec(status), _clamp(status.gps_fix_type, 0, 8), deg_to_e7(lat), deg_to_e7(lon),
        _clamp(status.gps_alt_amsl * 1000.0, -2 ** 31, 2 ** 31 - 1),
        _clamp(status.gps_hdop * 100.0, 0, _UINT16_MAX), _UINT16_MAX,
        _clamp(speed * 100.0, 0, _UINT16_MAX), cog,
        _clamp(status.gps_satellites, 0, 255))


def build_vfr_hud(status: VehicleStatus) -> Message:
    heading = _clamp(math.degrees(status.heading), -3600, 3600) % 360
    return mavlink.MAVLink_vfr_hud_message(
        status.airspeed, status.groundspeed, heading,
        _clamp(status.throttle * 100.0, 0, 100), status.alt_amsl, status.climb_rate)


def build_home_position(status: VehicleStatus) -> Message | None:
    """HOME_POSITION, or None while home is not set (MAVSDK keeps asking until it is)."""
    if not status.home_set:
        return None
    return mavlink.MAVLink_home_position_message(
        deg_to_e7(status.home_lat_deg), deg_to_e7(status.home_lon_deg),
        _clamp(status.home_alt_amsl * 1000.0, -2 ** 31, 2 ** 31 - 1),
        0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, _time_usec(status))


def build_extended_sys_state(status: VehicleStatus) -> Message:
    return mavlink.MAVLink_extended_sys_state_message(
        mavlink.MAV_VTOL_STATE_UNDEFINED, _clamp(status.landed_state, 0, 4))


def build_battery_status(status: VehicleStatus) -> Message:
    voltages = [_millivolts(status.battery_voltage)] + [_UINT16_MAX] * 9
    return mavlink.MAVLink_battery_status_message(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
        _centiamps(status.battery_current), -1, -1, _percent(status.battery_remaining))


def build_nav_controller_output(status: VehicleStatus) -> Message:
    return mavlink.MAVLink_nav_controller_output_message(
        math.degrees(status.nav_roll), math.degrees(status.nav_pitch),
        _clamp(math.degrees(status.nav_bearing), *_INT16),
        _clamp(math.degrees(status.target_bearing), *_INT16),
        _clamp(status.wp_distance, 0, _UINT16_MAX), status.alt_error, 0.0,
        status.xtrack_error)


def build_servo_output_raw(status: VehicleStatus) -> Message:
    pwm = [_clamp(v, 0, _UINT16_MAX) for v in status.servo_pwm[:16]]
    pwm += [0] * (16 - len(pwm))
    return mavlink.MAVLink_servo_output_raw_message(_time_usec(status) & 0xFFFFFFFF, 0, *pwm)


def build_rc_channels(status: VehicleStatus) -> Message:
    pwm = [_clamp(v, 0, _UINT16_MAX) for v in status.rc_pwm[:18]]
    count = len(pwm)
    pwm += [_UINT16_MAX] * (18 - count)  # UINT16_MAX marks an unused channel
    return mavlink.MAVLink_rc_channels_message(time_boot_ms(status), count, *pwm, 255)


def build_system_time(status: VehicleStatus, unix_time: float) -> Message:
    return mavlink.MAVLink_system_time_message(max(0, int(unix_time * 1e6)), time_boot_ms(status))


def build_mission_current(status: VehicleStatus) -> Message:
    in_auto = status.mode_number == AUTO_MODES.get(status.vehicle_type, -1)
    if status.mission_count <= 1:  # item 0 is home: nothing to fly
        total, state = _UINT16_MAX, mavlink.MISSION_STATE_NO_MISSION
    else:
        total = status.mission_count - 1  # home is excluded from the total
        if status.mission_finished:
            state = mavlink.MISSION_STATE_COMPLETE
        elif in_auto and status.armed:
            state = mavlink.MISSION_STATE_ACTIVE
        elif status.mission_current <= 1:
            state = mavlink.MISSION_STATE_NOT_STARTED
        else:
            state = mavlink.MISSION_STATE_PAUSED
    return mavlink.MAVLink_mission_current_message(
        _clamp(status.mission_current, 0, _UINT16_MAX), total, state, 1 if in_auto else 2)


def build_mission_item_reached(seq: int) -> Message:
    return mavlink.MAVLink_mission_item_reached_message(_clamp(seq, 0, _UINT16_MAX))


def build_ekf_status_report(status: VehicleStatus) -> Message | None:
    """EKF_STATUS_REPORT: the estimator's flags and innovation test ratios.

    The ratios are ArduPilot's: normalised innovation over its gate (< 0.5 good,
    > 1 rejected); MAVProxy and QGC colour them that way. ``None`` when the
    estimator keeps no report (the truth pass-through used in tests).
    """
    if status.ekf_flags < 0:
        return None
    vel, pos, hgt, mag = (v if math.isfinite(v) else 0.0 for v in status.ekf_ratios)
    return mavlink.MAVLink_ekf_status_report_message(
        _clamp(status.ekf_flags, 0, _UINT16_MAX), vel, pos, hgt, mag, 0.0, 0.0)


def encode_version(major: int, minor: int, patch: int, kind: int = _FIRMWARE_TYPE_OFFICIAL) -> int:
    """``flight_sw_version`` as ArduPilot packs it: major<<24 | minor<<16 | patch<<8 | type."""
    return (major & 0xFF) << 24 | (minor & 0xFF) << 16 | (patch & 0xFF) << 8 | (kind & 0xFF)


def build_autopilot_version(capabilities: int, sysid: int) -> Message:
    custom = list(b"skyloop\0")  # 8 bytes where ArduPilot puts its git hash
    uid = 0x534B594C00000000 | (sysid & 0xFF)  # "SKYL" + sysid: distinct per vehicle
    return mavlink.MAVLink_autopilot_version_message(
        capabilities, encode_version(*FIRMWARE_VERSION), 0, 0, 0, custom, [0] * 8, [0] * 8,
        0, 0, uid)


# -- helpers ------------------------------------------------------------------
def _clamp(value: float, lo: int, hi: int) -> int:
    """Round and clamp into [lo, hi]; NaN gives ``lo`` (never raises)."""
    if value != value:
        return lo
    return int(round(max(lo, min(hi, value))))


def _wrap_pi(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _centidegrees(angle: float) -> int:
    if not math.isfinite(angle):
        return _UINT16_MAX
    return int(round(math.degrees(angle) * 100.0)) % 36000


def _cm_s(speed: float) -> int:
    return _clamp(speed * 100.0, *_INT16) if math.isfinite(speed) else 0


def _millivolts(volts: float) -> int:
    return _clamp(volts * 1000.0, 0, _UINT16_MAX - 1) if volts > 0 else _UINT16_MAX


def _centiamps(amps: float) -> int:
    return _clamp(amps * 100.0, -1, 32767) if math.isfinite(amps) else -1


def _percent(fraction: float) -> int:
    return _clamp(fraction * 100.0, 0, 100) if math.isfinite(fraction) else -1
