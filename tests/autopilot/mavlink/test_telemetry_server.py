"""Telemetry rates (defaults, stream groups, message intervals) and message scaling."""

import math

import pytest

from autopilot.interface import VehicleStatus
from autopilot.mavlink import messages as m
from autopilot.mavlink.telemetry_server import DEFAULT_RATES, MAX_RATE, TelemetryServer
from autopilot.mavlink.wire import mavlink

from .helpers import FakeClock, Outbox, from_gcs

pytestmark = pytest.mark.timeout(120)

M = mavlink


def run(server, clock, seconds, dt=0.01):
    steps = int(round(seconds / dt))
    for _ in range(steps):
        server.update()
        clock.advance(dt)


def counts(out):
    found = {}
    for msg in out:
        found[msg.get_type()] = found.get(msg.get_type(), 0) + 1
    return found


@pytest.fixture
def rig():
    clock, out = FakeClock(0.0), Outbox()
    status = {"value": VehicleStatus(home_set=True, home_lat_deg=47.0, home_lon_deg=8.0)}
    server = TelemetryServer(out.append, clock, lambda: status["value"], 1, 0, lambda: 1.7e9)
    return server, clock, out, status


def test_defaults_stream_without_any_request(rig):
    server, clock, out, _ = rig
    run(server, clock, 2.0)
    found = counts(out)
    for msg_id, rate in DEFAULT_RATES.items():
        name = M.mavlink_map[msg_id].msgname
        assert found.get(name) == pytest.approx(2.0 * rate, abs=1), name
    assert "RC_CHANNELS" not in found and "LOCAL_POSITION_NED" not in found


def test_home_position_only_once_home_is_set(rig):
    server, clock, out, status = rig
    status["value"] = VehicleStatus(home_set=False)
    run(server, clock, 3.0)
    assert "HOME_POSITION" not in counts(out)


def test_set_message_interval_changes_disables_and_restores(rig):
    server, clock, out, _ = rig
    assert server.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, 100_000).ok  # 10 Hz → keep
    assert server.set_interval(M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200_000).ok
    assert server.set_interval(M.MAVLINK_MSG_ID_VFR_HUD, -1).ok
    run(server, clock, 1.0)
    found = counts(out)
    assert found["LOCAL_POSITION_NED"] == 5 and "VFR_HUD" not in found
    assert server.interval_us(M.MAVLINK_MSG_ID_VFR_HUD) == -1
    assert server.set_interval(M.MAVLINK_MSG_ID_VFR_HUD, 0).ok
    assert server.interval_us(M.MAVLINK_MSG_ID_VFR_HUD) == 250_000


def test_unstreamable_message_and_fixed_heartbeat(rig):
    server, *_ = rig
    assert server.set_interval(31, 10_000).outcome == M.MAV_RESULT_UNSUPPORTED
    assert server.set_interval(M.MAVLINK_MSG_ID_HEARTBEAT, 10_000).outcome == M.MAV_RESULT_DENIED
    assert server.interval_us(31) == 0 and server.interval_us(0) == 1_000_000


def test_request_data_stream_sets_a_whole_group(rig):
    server, clock, out, _ = rig
    server.handle_request_data_stream(from_gcs(M.MAVLink_request_data_stream_message(
        1, 1, M.MAV_DATA_STREAM_POSITION, 4, 1)))
    server.handle_request_data_stream(from_gcs(M.MAVLink_request_data_stream_message(
        1, 1, M.MAV_DATA_STREAM_EXTRA1, 0, 1)))  # rate 0: off
    run(server, clock, 1.0)
    found = counts(out)
    assert found["GLOBAL_POSITION_INT"] == 4 and found["LOCAL_POSITION_NED"] == 4
    assert "ATTITUDE" not in found


def test_request_all_streams_then_stop(rig):
    server, clock, out, _ = rig
    server.handle_request_data_stream(from_gcs(M.MAVLink_request_data_stream_message(
        1, 1, M.MAV_DATA_STREAM_ALL, 2, 1)))
    run(server, clock, 1.0)
    assert counts(out)["RC_CHANNELS"] == 2 and counts(out)["ATTITUDE"] == 2
    server.handle_request_data_stream(from_gcs(M.MAVLink_request_data_stream_message(
        1, 1, M.MAV_DATA_STREAM_ALL, 2, 0)))
    out.clear()
    run(server, clock, 2.0)
    assert set(counts(out)) == {"HOME_POSITION", "EXTENDED_SYS_STATE"}  # not in any group


def test_rates_are_clamped(rig):
    server, *_ = rig
    server.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, 10)
    assert server.interval(M.MAVLINK_MSG_ID_ATTITUDE) == pytest.approx(1 / MAX_RATE)


def test_reset_restores_defaults(rig):
    server, *_ = rig
    server.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, -1)
    server.reset()
    assert server.interval(M.MAVLINK_MSG_ID_ATTITUDE) == pytest.approx(0.1)


def test_global_position_scaling():
    s = VehicleStatus(time_boot=12.345, lat_deg=47.3977419, lon_deg=8.5455938, alt_amsl=488.2,
                      alt_rel=10.5, velocity_ned=(1.0, -2.0, 0.5), heading=math.radians(270.0))
    msg = m.build_global_position_int(s)
    assert (msg.time_boot_ms, msg.lat, msg.lon) == (12345, 473977419, 85455938)
    assert (msg.alt, msg.relative_alt, msg.vx, msg.vy, msg.vz, msg.hdg) == (488200, 10500, 100, -200, 50, 27000)


def test_sys_status_defaults_include_prearm_check_and_battery():
    msg = m.build_sys_status(VehicleStatus(battery_voltage=12.6, battery_current=3.2,
                                           battery_remaining=0.8, load=0.25))
    assert msg.onboard_control_sensors_present & M.MAV_SYS_STATUS_PREARM_CHECK
    assert msg.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS
    assert (msg.voltage_battery, msg.current_battery, msg.battery_remaining, msg.load) == (12600, 320, 80, 250)
    no_fix = m.build_sys_status(VehicleStatus(gps_fix_type=1))
    assert not no_fix.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS


def test_flight_code_sensor_bits_win():
    msg = m.build_sys_status(VehicleStatus(sensors_present=3, sensors_enabled=3, sensors_healthy=1))
    assert (msg.onboard_control_sensors_present, msg.onboard_control_sensors_health) == (3, 1)


def test_mission_current_states():
    none = m.build_mission_current(VehicleStatus(mission_count=1))
    assert none.mission_state == M.MISSION_STATE_NO_MISSION and none.total == 65535
    active = m.build_mission_current(VehicleStatus(mission_count=5, mission_current=2, mode_number=3,
                                                   armed=True))
    assert (active.seq, active.total, active.mission_state, active.mission_mode) == (2, 4, 3, 1)
    done = m.build_mission_current(VehicleStatus(vehicle_type="plane", mission_count=5, mission_finished=True))
    assert done.mission_state == M.MISSION_STATE_COMPLETE


def test_autopilot_version_encodes_4x():
    msg = m.build_autopilot_version(4 | 8, 7)
    assert msg.flight_sw_version == (4 << 24) | (5 << 16) | 255 and msg.uid & 0xFF == 7


def test_rc_and_servo_channels():
    s = VehicleStatus(rc_pwm=(1500, 1100, 1900), servo_pwm=(1000,) * 10)
    rc = m.build_rc_channels(s)
    assert (rc.chancount, rc.chan3_raw, rc.chan4_raw) == (3, 1900, 65535)
    assert m.build_servo_output_raw(s).servo10_raw == 1000


def test_nan_and_huge_values_never_break_a_message():
    s = VehicleStatus(lat_deg=math.nan, alt_amsl=math.inf, velocity_ned=(math.nan, 1e9, -1e9),
                      heading=math.nan, battery_voltage=math.nan, battery_current=math.nan,
                      battery_remaining=math.nan, wp_distance=1e12, throttle=math.nan,
                      nav_bearing=math.nan, servo_pwm=(1e9,), rc_pwm=(-5,))
    encoder = M.MAVLink(None, 1, 1)
    for builder in (m.build_global_position_int, m.build_gps_raw_int, m.build_vfr_hud, m.build_sys_status,
                    m.build_battery_status, m.build_nav_controller_output, m.build_servo_output_raw,
                    m.build_rc_channels, m.build_attitude, m.build_local_position_ned):
        assert len(builder(s).pack(encoder)) > 10  # encodes: no struct error, no overflow
