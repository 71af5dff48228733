"""Commands: one COMMAND_ACK per command, retries without re-execution, guided targets."""

import math

import pytest

from autopilot.interface import CommandOutcome, Outcome
from autopilot.mavlink.command_server import CommandServer
from autopilot.mavlink.messages import FIRMWARE_VERSION, encode_version
from autopilot.mavlink.telemetry_server import TelemetryServer
from autopilot.mavlink.wire import mavlink

from .fake_flight import FakeFlight
from .helpers import FakeClock, Outbox, from_gcs

pytestmark = pytest.mark.timeout(120)

M = mavlink
NAN = math.nan
HOME = dict(home_set=True, home_lat_deg=47.4, home_lon_deg=8.5, home_alt_amsl=400.0)


@pytest.fixture
def rig():
    clock, out, texts = FakeClock(), Outbox(), []
    flight = FakeFlight(**HOME)
    telemetry = TelemetryServer(out.append, clock, flight.status, 1, 12345, lambda: 0.0)
    reboots = []
    server = CommandServer(flight, telemetry, out.append, clock, lambda sev, t: texts.append(t),
                           flight.status, on_reboot=lambda: reboots.append(clock()))
    return server, flight, clock, out, texts, reboots


def long(command, *params, confirmation=0, sysid=255):
    p = list(params) + [0.0] * (7 - len(params))
    return from_gcs(M.MAVLink_command_long_message(1, 1, command, confirmation, *p), sysid)


def cint(command, frame, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0):
    return from_gcs(M.MAVLink_command_int_message(1, 1, frame, command, 0, 0, p1, p2, p3, p4, x, y, z))


def ack(out):
    return out.last("COMMAND_ACK")


def test_unknown_command_is_acked_unsupported(rig):
    server, _, _, out, texts, _ = rig
    server.handle_command_long(long(31337))
    assert (ack(out).command, ack(out).result) == (31337, M.MAV_RESULT_UNSUPPORTED)
    assert (ack(out).target_system, ack(out).target_component) == (255, 190)
    assert texts == []


def test_request_protocol_version_is_unsupported_as_ardupilot(rig):
    server, _, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1))
    assert ack(out).result == M.MAV_RESULT_UNSUPPORTED


@pytest.mark.parametrize("p2, force", [(0.0, False), (21196.0, True)])
def test_arm_passes_force(rig, p2, force):
    server, flight, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, p2))
    assert flight.called("arm") == [(force,)] and ack(out).result == M.MAV_RESULT_ACCEPTED
    server.handle_command_long(long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, p2))
    assert flight.called("disarm") == [(force,)]


def test_refusal_is_acked_and_explained(rig):
    server, flight, _, out, texts, _ = rig
    flight.outcomes["arm"] = CommandOutcome(Outcome.FAILED, "PreArm: GPS not healthy")
    server.handle_command_long(long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    assert ack(out).result == M.MAV_RESULT_FAILED and texts == ["PreArm: GPS not healthy"]


def test_retry_gets_the_same_result_without_running_again(rig):
    server, flight, clock, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0))
    clock.advance(0.5)
    server.handle_command_long(long(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0, confirmation=1))
    server.handle_command_long(long(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0, confirmation=2))
    assert flight.called("takeoff") == [(10.0,)]
    assert [a.result for a in out.of("COMMAND_ACK")] == [M.MAV_RESULT_ACCEPTED] * 3


def test_fresh_command_after_retry_window_runs_again(rig):
    server, flight, clock, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_NAV_LAND))
    clock.advance(5.0)
    server.handle_command_long(long(M.MAV_CMD_NAV_LAND, confirmation=1))
    server.handle_command_long(long(M.MAV_CMD_NAV_LAND))
    assert len(flight.called("land")) == 3


def test_retry_from_another_station_is_a_new_command(rig):
    server, flight, _, _, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_NAV_LAND))
    server.handle_command_long(long(M.MAV_CMD_NAV_LAND, confirmation=1, sysid=254))
    assert len(flight.called("land")) == 2


def test_do_set_mode_uses_the_custom_mode(rig):
    server, flight, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4))
    assert flight.called("set_mode") == [(4,)] and ack(out).result == M.MAV_RESULT_ACCEPTED
    server.handle_command_long(long(M.MAV_CMD_DO_SET_MODE, 0, 4))
    assert ack(out).result == M.MAV_RESULT_UNSUPPORTED and len(flight.called("set_mode")) == 1


def test_legacy_set_mode_is_acked_with_its_message_id(rig):
    server, flight, _, out, _, _ = rig
    server.handle_set_mode(from_gcs(M.MAVLink_set_mode_message(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)))
    assert flight.called("set_mode") == [(6,)]
    assert (ack(out).command, ack(out).result) == (11, M.MAV_RESULT_ACCEPTED)


def test_takeoff_altitude_comes_from_param7(rig):
    server, flight, _, out, texts, _ = rig
    server.handle_command_long(long(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 15.0))
    assert flight.called("takeoff") == [(15.0,)]
    server.handle_command_long(long(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, NAN))
    assert ack(out).result == M.MAV_RESULT_DENIED and "altitude" in texts[-1]


def test_takeoff_int_in_amsl_frame_is_converted_to_height(rig):
    server, flight, _, _, _, _ = rig
    server.handle_command_int(cint(M.MAV_CMD_NAV_TAKEOFF, M.MAV_FRAME_GLOBAL_INT, z=420.0))
    assert flight.called("takeoff") == [(20.0,)]


def test_rtl_land_mission_start_and_current(rig):
    server, flight, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_NAV_RETURN_TO_LAUNCH))
    server.handle_command_long(long(M.MAV_CMD_MISSION_START, 2, 0))
    server.handle_command_long(long(M.MAV_CMD_MISSION_START, 1, 4))
    server.handle_command_long(long(M.MAV_CMD_DO_SET_MISSION_CURRENT, 3))
    assert flight.called("return_to_launch") == [()]
    assert flight.called("mission_start") == [(2, -1), (1, 4)]
    assert flight.called("set_mission_current") == [(3,)]
    assert len(out.of("COMMAND_ACK")) == 4


def test_change_speed(rig):
    server, flight, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_DO_CHANGE_SPEED, 1, 12.0))
    server.handle_command_long(long(M.MAV_CMD_DO_CHANGE_SPEED, 1, -1))
    assert flight.called("change_speed") == [(12.0,)]
    server.handle_command_long(long(M.MAV_CMD_DO_CHANGE_SPEED, 2, 3.0))
    assert ack(out).result == M.MAV_RESULT_UNSUPPORTED


def test_set_home_current_or_given(rig):
    server, flight, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_DO_SET_HOME, 1))
    server.handle_command_long(long(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 47.5, 8.6, 410.0))
    server.handle_command_int(cint(M.MAV_CMD_DO_SET_HOME, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                   x=475000000, y=86000000, z=5.0))
    # COMMAND_LONG carries float32: degrees lose precision there (hence COMMAND_INT)
    assert flight.called("set_home") == [(None, None, None), pytest.approx((47.5, 8.6, 410.0)),
                                         pytest.approx((47.5, 8.6, 405.0))]
    server.handle_command_long(long(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 91.0, 8.6, 410.0))
    assert ack(out).result == M.MAV_RESULT_DENIED


def test_request_message_sends_autopilot_version_before_the_ack(rig):
    server, _, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_REQUEST_MESSAGE, 148))
    assert [m.get_type() for m in out] == ["AUTOPILOT_VERSION", "COMMAND_ACK"]
    version = out[0]
    assert version.flight_sw_version == encode_version(*FIRMWARE_VERSION)
    assert version.flight_sw_version >> 24 == 4 and version.capabilities == 12345
    server.handle_command_long(long(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1))
    assert out[-2].get_type() == "AUTOPILOT_VERSION" and ack(out).result == M.MAV_RESULT_ACCEPTED


def test_request_message_is_answered_again_on_retry(rig):
    server, _, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION))
    server.handle_command_long(long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION,
                                    confirmation=1))
    assert len(out.of("HOME_POSITION")) == 2


def test_home_position_before_home_is_set_fails_quietly(rig):
    server, flight, _, out, texts, _ = rig
    flight.update(home_set=False)
    server.handle_command_long(long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION))
    assert ack(out).result == M.MAV_RESULT_FAILED and texts == []


def test_message_interval_set_and_get(rig):
    server, _, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50000))
    assert ack(out).result == M.MAV_RESULT_ACCEPTED
    server.handle_command_long(long(M.MAV_CMD_GET_MESSAGE_INTERVAL, 30))
    assert out.last("MESSAGE_INTERVAL").interval_us == 50000
    server.handle_command_long(long(M.MAV_CMD_SET_MESSAGE_INTERVAL, 31, 50000))
    assert ack(out).result == M.MAV_RESULT_UNSUPPORTED


def test_reboot_refused_when_armed_accepted_when_disarmed(rig):
    server, flight, clock, out, texts, reboots = rig
    flight.update(armed=True)
    server.handle_command_long(long(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1))
    assert ack(out).result == M.MAV_RESULT_DENIED and reboots == []
    flight.update(armed=False)
    server.handle_command_long(long(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1))
    assert ack(out).result == M.MAV_RESULT_ACCEPTED and reboots == [clock()]
    server.handle_command_long(long(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 2))
    assert ack(out).result == M.MAV_RESULT_UNSUPPORTED


def test_reposition_relative_altitude_becomes_amsl(rig):
    server, flight, _, out, _, _ = rig
    server.handle_command_int(cint(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                   p1=-1, x=474100000, y=85100000, z=50.0))
    server.handle_command_int(cint(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, p1=5.0,
                                   x=474100000, y=85100000, z=430.0))
    (lat, lon, alt, speed), second = flight.called("reposition")
    assert (lat, lon, alt, speed) == (pytest.approx(47.41), pytest.approx(8.51), 450.0, None)
    assert second[2:] == (430.0, 5.0)


def test_aux_function_is_routed_to_the_flight_code(rig):
    server, flight, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_DO_AUX_FUNCTION, 184, 2))
    assert flight.called("aux_function") == [(184, 2)] and ack(out).result == M.MAV_RESULT_ACCEPTED
    server.handle_command_long(long(M.MAV_CMD_DO_AUX_FUNCTION, 184, 5))
    assert ack(out).result == M.MAV_RESULT_DENIED


def test_flight_code_exception_still_gets_a_failed_ack(rig):
    server, flight, _, out, texts, _ = rig
    flight.land = lambda: 1 / 0
    server.handle_command_long(long(M.MAV_CMD_NAV_LAND))
    assert ack(out).result == M.MAV_RESULT_FAILED and "ZeroDivisionError" in texts[-1]


def test_nan_parameter_is_denied_not_crashing(rig):
    server, _, _, out, _, _ = rig
    server.handle_command_long(long(M.MAV_CMD_COMPONENT_ARM_DISARM, NAN))
    assert ack(out).result == M.MAV_RESULT_DENIED


def _target_local(frame, mask, x=0.0, y=0.0, z=0.0, vx=0.0, vy=0.0, vz=0.0, yaw=0.0):
    return from_gcs(M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, x, y, z, vx, vy, vz, 0, 0, 0, yaw, 0))


def test_local_position_target_respects_the_type_mask(rig):
    server, flight, _, out, _, _ = rig
    velocity_only = 0b110111000111  # ignore position, accel, yaw, yaw rate
    server.handle_set_position_target_local_ned(_target_local(M.MAV_FRAME_LOCAL_NED, velocity_only,
                                                              vx=1.0, vy=2.0, vz=-0.5))
    server.handle_set_position_target_local_ned(_target_local(M.MAV_FRAME_LOCAL_NED, 0b101111111000,
                                                              x=10, y=20, z=-5, yaw=1.0))
    assert flight.called("set_position_target") == [
        (None, None, None, 1.0, 2.0, -0.5, None), (10.0, 20.0, -5.0, None, None, None, 1.0)]
    assert out.of("COMMAND_ACK") == []  # MAVLink has no ACK for targets


def test_body_offset_target_is_rotated_and_offset(rig):
    server, flight, _, _, _, _ = rig
    flight.update(position_ned=(100.0, 50.0, -10.0), yaw=math.pi / 2)
    server.handle_set_position_target_local_ned(_target_local(
        M.MAV_FRAME_BODY_OFFSET_NED, 0b110111111000, x=10.0))
    (north, east, down, *_), = flight.called("set_position_target")
    assert (north, east, down) == (pytest.approx(100.0), pytest.approx(60.0), pytest.approx(-10.0))


def test_global_target_is_converted_about_home(rig):
    server, flight, _, _, _, _ = rig
    server.handle_set_position_target_global_int(from_gcs(M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111111000, 474010000, 85000000, 25.0,
        0, 0, 0, 0, 0, 0, 0, 0)))
    (north, east, down, *_), = flight.called("set_position_target")
    assert north == pytest.approx(111.3, abs=0.1) and east == pytest.approx(0.0, abs=1e-6)
    assert down == -25.0


def test_refused_targets_are_reported_rate_limited(rig):
    server, flight, clock, _, texts, _ = rig
    flight.outcomes["set_position_target"] = CommandOutcome(Outcome.DENIED, "not in GUIDED")
    for _ in range(10):
        server.handle_set_position_target_local_ned(_target_local(M.MAV_FRAME_LOCAL_NED, 0b110111111000))
        clock.advance(0.1)
    assert texts == ["position target refused: not in GUIDED"]
    clock.advance(2.0)
    server.handle_set_position_target_local_ned(_target_local(M.MAV_FRAME_LOCAL_NED, 0b110111111000))
    assert len(texts) == 2
