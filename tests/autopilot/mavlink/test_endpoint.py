"""The composed endpoint over an in-memory link: routing, robustness, wiring."""

import os

import pytest

from autopilot.mavlink import MavlinkEndpoint, Severity
from autopilot.mavlink.wire import mavlink

from .fake_flight import FakeFlight
from .helpers import FakeClock, MemoryLink, make_store, packet

pytestmark = pytest.mark.timeout(120)

M = mavlink


@pytest.fixture
def rig():
    clock, link = FakeClock(), MemoryLink()
    flight = FakeFlight(mode_number=5, home_set=True, home_lat_deg=47.4, home_lon_deg=8.5)
    endpoint = MavlinkEndpoint(flight, make_store(), 1, [link], clock, unix_clock=lambda: 1.7e9)
    yield endpoint, flight, clock, link
    endpoint.close()


def command(cmd, *params, target=1, component=1):
    p = list(params) + [0.0] * (7 - len(params))
    return packet(M.MAVLink_command_long_message(target, component, cmd, 0, *p))


def test_first_poll_sends_heartbeat_and_default_telemetry(rig):
    endpoint, _, _, link = rig
    endpoint.poll()
    kinds = [m.get_type() for m in link.sent]
    assert kinds[0] == "HEARTBEAT"
    assert {"SYS_STATUS", "ATTITUDE", "GLOBAL_POSITION_INT", "HOME_POSITION"} <= set(kinds)
    assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in link.sent)


def test_one_snapshot_per_poll(rig):
    endpoint, flight, clock, link = rig
    endpoint.poll()
    assert flight.snapshots == 1
    clock.advance(0.001)
    endpoint.poll()  # nothing due, nothing asked: no snapshot
    assert flight.snapshots == 1


def test_messages_for_other_systems_or_components_are_ignored(rig):
    endpoint, flight, _, link = rig
    link.inject(command(M.MAV_CMD_NAV_LAND, target=2))
    link.inject(command(M.MAV_CMD_NAV_LAND, component=154))
    endpoint.poll()
    assert flight.called("land") == [] and endpoint.foreign == 2
    link.inject(command(M.MAV_CMD_NAV_LAND, target=0, component=0))  # broadcast
    endpoint.poll()
    assert flight.called("land") == [()]


def test_own_packets_looped_back_are_ignored(rig):
    endpoint, flight, _, link = rig
    link.inject(packet(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0), 1, 1))
    endpoint.poll()
    assert flight.called("land") == []


def test_garbage_is_survived_and_counted(rig):
    endpoint, flight, _, link = rig
    for _ in range(50):
        link.inject(os.urandom(64))
    link.inject(command(M.MAV_CMD_NAV_LAND))
    endpoint.poll()
    assert flight.called("land") == [()] and endpoint.handler_errors == 0


def test_handler_bug_is_contained(rig):
    endpoint, flight, _, link = rig
    flight.set_mission_current = None  # calling it raises TypeError inside the handler
    link.inject(packet(M.MAVLink_mission_set_current_message(1, 1, 2)))
    link.inject(command(M.MAV_CMD_NAV_LAND))
    endpoint.poll()
    assert endpoint.handler_errors == 1 and flight.called("land") == [()]


def test_statustext_is_sent_on_the_next_poll(rig):
    endpoint, _, _, link = rig
    endpoint.statustext(Severity.CRITICAL, "Battery failsafe")
    endpoint.poll()
    (text,) = link.sent.of("STATUSTEXT")
    assert (text.severity, text.text) == (2, "Battery failsafe")


def test_reached_items_are_sent_with_the_snapshot(rig):
    endpoint, flight, _, link = rig
    flight.reach(3)
    endpoint.poll()
    assert [m.seq for m in link.sent.of("MISSION_ITEM_REACHED")] == [3]


def test_gcs_heartbeat_is_tracked_on_the_injected_clock(rig):
    endpoint, _, clock, link = rig
    link.inject(packet(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)))
    endpoint.poll(now=123.0)
    assert endpoint.last_gcs_heartbeat() == 123.0


def test_subscribers_see_unhandled_messages(rig):
    endpoint, _, _, link = rig
    seen = []
    endpoint.subscribe("GLOBAL_POSITION_INT", seen.append)
    link.inject(packet(M.MAVLink_global_position_int_message(0, 1, 2, 3, 4, 0, 0, 0, 0), 2, 1))
    endpoint.poll()
    assert seen[0].get_srcSystem() == 2


def test_reboot_resets_telemetry_rates(rig):
    endpoint, _, _, link = rig
    link.inject(command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1))
    endpoint.poll()
    assert endpoint.telemetry.interval(M.MAVLINK_MSG_ID_ATTITUDE) is None
    link.inject(command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1))
    endpoint.poll()
    assert link.sent.last("COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
    assert endpoint.telemetry.interval(M.MAVLINK_MSG_ID_ATTITUDE) == pytest.approx(0.1)


def test_every_link_gets_every_message():
    a, b = MemoryLink(), MemoryLink()
    with MavlinkEndpoint(FakeFlight(), make_store(), 7, [a, b], FakeClock()) as endpoint:
        endpoint.poll()
    assert [m.get_type() for m in a.sent] == [m.get_type() for m in b.sent] and a.closed and b.closed


def test_bad_system_id_is_refused():
    with pytest.raises(ValueError, match="1..255"):
        MavlinkEndpoint(FakeFlight(), make_store(), 0, [], FakeClock())
