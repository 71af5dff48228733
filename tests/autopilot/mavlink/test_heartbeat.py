"""HEARTBEAT content and cadence; ground-station liveness."""

import pytest
from pymavlink import mavutil

from autopilot.interface import VehicleStatus
from autopilot.mavlink.heartbeat import GcsTracker, HeartbeatServer, build_heartbeat
from autopilot.mavlink.wire import mavlink

from .helpers import FakeClock, Outbox, from_gcs

pytestmark = pytest.mark.timeout(120)

M = mavlink


def test_heartbeat_identifies_as_ardupilot_helicopter():
    hb = build_heartbeat(VehicleStatus(vehicle_type="heli", mode_number=5))
    assert hb.type == M.MAV_TYPE_HELICOPTER
    assert hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == 5
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.base_mode & M.MAV_MODE_FLAG_STABILIZE_ENABLED
    assert hb.base_mode & M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    assert not hb.base_mode & (M.MAV_MODE_FLAG_SAFETY_ARMED | M.MAV_MODE_FLAG_GUIDED_ENABLED)
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert hb.mavlink_version == 3


def test_plane_heartbeat_has_fixed_wing_type():
    assert build_heartbeat(VehicleStatus(vehicle_type="plane")).type == M.MAV_TYPE_FIXED_WING


def test_guided_and_armed_flags_follow_the_status():
    hb = build_heartbeat(VehicleStatus(armed=True, guided_enabled=True))
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.base_mode & M.MAV_MODE_FLAG_GUIDED_ENABLED


def test_system_status_is_active_only_when_flying():
    assert build_heartbeat(VehicleStatus(armed=True)).system_status == M.MAV_STATE_STANDBY
    assert build_heartbeat(VehicleStatus(armed=True, flying=True)).system_status == M.MAV_STATE_ACTIVE


@pytest.mark.parametrize("vehicle, mode, name", [
    ("heli", 0, "STABILIZE"), ("heli", 5, "LOITER"), ("heli", 4, "GUIDED"), ("heli", 3, "AUTO"),
    ("plane", 10, "AUTO"), ("plane", 5, "FBWA"), ("plane", 15, "GUIDED"),
])
def test_pymavlink_names_the_mode(vehicle, mode, name):
    hb = from_gcs(build_heartbeat(VehicleStatus(vehicle_type=vehicle, mode_number=mode)), 1, 1)
    assert mavutil.mode_string_v10(hb) == name


def test_unknown_vehicle_type_is_a_clear_error():
    with pytest.raises(ValueError, match="vehicle_type must be one of"):
        build_heartbeat(VehicleStatus(vehicle_type="blimp"))


def test_heartbeat_is_sent_at_1_hz_without_catch_up_bursts():
    clock, out = FakeClock(0.0), Outbox()
    server = HeartbeatServer(out.append, clock)
    times = [0.0, 0.3, 0.99, 1.0, 1.5, 2.0, 7.5, 7.6, 8.5]
    sent_at = []
    for t in times:
        clock.t = t
        before = len(out)
        server.update(VehicleStatus)
        if len(out) > before:
            sent_at.append(t)
    assert sent_at == [0.0, 1.0, 2.0, 7.5, 8.5]


def test_gcs_tracker_records_only_ground_station_heartbeats():
    clock = FakeClock(10.0)
    tracker = GcsTracker(clock)
    vehicle_hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, 3, 0, 0, 0, 3)
    tracker.handle_heartbeat(from_gcs(vehicle_hb, 2, 1))
    assert tracker.last_heard() is None
    gcs_hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    tracker.handle_heartbeat(from_gcs(gcs_hb))
    clock.advance(2.0)
    tracker.handle_heartbeat(from_gcs(gcs_hb, 254))
    assert tracker.last_heard(255) == 10.0
    assert tracker.last_heard() == 12.0
    assert tracker.systems == [254, 255]
