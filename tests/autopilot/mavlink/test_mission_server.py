"""Mission protocol, stepped one message at a time with a fake clock."""

import pytest

from autopilot.interface import CommandOutcome, Outcome
from autopilot.mavlink.mission_server import (DEFAULT_MISSION_COMMANDS, FENCE, MISSION, RALLY,
                                              MissionServer)
from autopilot.mavlink.wire import mavlink

from .fake_flight import FakeFlight
from .helpers import FakeClock, Outbox, from_gcs

pytestmark = pytest.mark.timeout(120)

M = mavlink
HOME = dict(home_set=True, home_lat_deg=47.4, home_lon_deg=8.5, home_alt_amsl=400.0)


def wp(seq, lat=47.4, lon=8.5, alt=30.0, command=M.MAV_CMD_NAV_WAYPOINT,
       frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mission_type=MISSION, **params):
    return from_gcs(M.MAVLink_mission_item_int_message(
        1, 1, seq, frame, command, 0, 1, params.get("p1", 0.0), params.get("p2", 0.0), 0.0, 0.0,
        int(round(lat * 1e7)), int(round(lon * 1e7)), alt, mission_type))


def plan(n):
    """Home plus n-1 waypoints."""
    return [wp(i, lat=47.4 + 0.001 * i) for i in range(n)]


@pytest.fixture
def rig():
    clock, out, texts = FakeClock(), Outbox(), []
    flight = FakeFlight(**HOME)
    server = MissionServer(flight, out.append, clock, lambda sev, text: texts.append(text),
                           flight.status, item_timeout=1.0, retries=2, max_items=50)
    return server, flight, clock, out, texts


def count(n, mission_type=MISSION, sysid=255):
    return from_gcs(M.MAVLink_mission_count_message(1, 1, n, mission_type), sysid)


def upload(server, items, mission_type=MISSION):
    server.handle_mission_count(count(len(items), mission_type))
    for item in items:
        server.handle_mission_item_int(item)


def test_upload_requests_each_item_then_accepts(rig):
    server, flight, _, out, _ = rig
    items = plan(3)
    server.handle_mission_count(count(3))
    assert out.last("MISSION_REQUEST_INT").seq == 0
    assert (out[-1].target_system, out[-1].target_component) == (255, 190)
    server.handle_mission_item_int(items[0])
    assert out.last("MISSION_REQUEST_INT").seq == 1
    server.handle_mission_item_int(items[1])
    assert flight.called("set_mission") == []  # nothing applied before the last item
    server.handle_mission_item_int(items[2])
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    (applied,), = flight.called("set_mission")
    assert len(applied) == 3
    assert applied[1].lat_deg == pytest.approx(47.401) and applied[1].alt == 30.0
    assert applied[1].frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT  # the _INT frame normalised


def test_upload_resends_request_after_timeout(rig):
    server, _, clock, out, _ = rig
    server.handle_mission_count(count(2))
    clock.advance(0.9)
    server.update()
    assert len(out.of("MISSION_REQUEST_INT")) == 1
    clock.advance(0.2)
    server.update()
    assert [r.seq for r in out.of("MISSION_REQUEST_INT")] == [0, 0]


def test_upload_abandoned_keeps_previous_mission(rig):
    server, flight, clock, out, texts = rig
    upload(server, plan(3))
    old = flight.mission()
    server.handle_mission_count(count(4))
    server.handle_mission_item_int(wp(0))
    for _ in range(4):
        clock.advance(1.1)
        server.update()
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_OPERATION_CANCELLED
    assert [r.seq for r in out.of("MISSION_REQUEST_INT")][-3:] == [1, 1, 1]  # first try + 2 retries
    assert flight.mission() == old and len(flight.called("set_mission")) == 1
    assert server.upload is None
    assert "previous list kept" in texts[-1]


def test_upload_with_unsupported_command_is_refused_and_old_mission_intact(rig):
    server, flight, _, out, texts = rig
    upload(server, plan(2))
    old = flight.mission()
    server.handle_mission_count(count(3))
    server.handle_mission_item_int(wp(0))
    server.handle_mission_item_int(wp(1, command=M.MAV_CMD_DO_SET_SERVO, frame=M.MAV_FRAME_MISSION))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_UNSUPPORTED
    assert flight.mission() == old
    assert "command 183" in texts[-1]
    server.handle_mission_item_int(wp(2))  # late items of the failed upload are ignored
    assert out[-1].get_type() == "MISSION_ACK" and flight.mission() == old


def test_upload_with_unsupported_frame_is_refused(rig):
    server, flight, _, out, _ = rig
    server.handle_mission_count(count(1))
    server.handle_mission_item_int(wp(0, frame=M.MAV_FRAME_LOCAL_NED))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_UNSUPPORTED_FRAME


def test_non_location_commands_accept_any_frame(rig):
    server, flight, _, out, _ = rig
    upload(server, [wp(0), wp(1, command=M.MAV_CMD_DO_JUMP, frame=M.MAV_FRAME_MISSION, lat=0, lon=0)])
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED


def test_upload_with_bad_latitude_is_refused(rig):
    server, _, _, out, _ = rig
    server.handle_mission_count(count(1))
    server.handle_mission_item_int(wp(0, lat=95.0))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_INVALID_PARAM5_X


def test_too_many_items_get_no_space(rig):
    server, flight, _, out, texts = rig
    server.handle_mission_count(count(51))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_NO_SPACE
    assert out.of("MISSION_REQUEST_INT") == [] and "at most 50" in texts[-1]


@pytest.mark.timeout(10)
def test_item_ahead_of_sequence_is_answered_by_requesting_the_expected_one(rig):
    server, flight, _, out, _ = rig
    items = plan(3)
    server.handle_mission_count(count(3))
    server.handle_mission_item_int(items[0])
    server.handle_mission_item_int(items[2])  # overtook item 1 on a jittery link
    assert [r.seq for r in out.of("MISSION_REQUEST_INT")] == [0, 1, 1]
    assert out.of("MISSION_ACK") == [] and flight.called("set_mission") == []
    server.handle_mission_item_int(items[1])
    server.handle_mission_item_int(items[2])
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    (applied,), = flight.called("set_mission")
    assert [it.lat_deg for it in applied] == pytest.approx([47.4, 47.401, 47.402])


@pytest.mark.timeout(10)
def test_items_of_a_replaced_attempt_do_not_end_the_new_one(rig):
    server, flight, _, out, _ = rig
    items = plan(4)
    server.handle_mission_count(count(4))
    for item in items[:3]:
        server.handle_mission_item_int(item)
    server.handle_mission_count(count(4))  # the ground station starts over
    server.handle_mission_item_int(items[3])  # still on its way from the first attempt
    assert out.of("MISSION_ACK") == [] and out.last("MISSION_REQUEST_INT").seq == 0
    upload(server, items)
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED and len(flight.mission()) == 4


@pytest.mark.timeout(10)
def test_default_upload_gives_up_eight_seconds_after_the_last_item():
    clock, out = FakeClock(), Outbox()
    flight = FakeFlight(**HOME)
    server = MissionServer(flight, out.append, clock, lambda *a: None, flight.status)
    server.handle_mission_count(count(2))
    server.handle_mission_item_int(wp(0))
    for _ in range(31):  # to 7.75 s
        clock.advance(0.25)
        server.update()
    assert out.of("MISSION_ACK") == [] and len(out.of("MISSION_REQUEST_INT")) == 1 + 1 + 7
    clock.advance(0.25)
    server.update()
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_OPERATION_CANCELLED


def test_duplicate_item_is_answered_with_the_expected_request(rig):
    server, _, _, out, _ = rig
    server.handle_mission_count(count(3))
    server.handle_mission_item_int(wp(0))
    server.handle_mission_item_int(wp(0))
    assert [r.seq for r in out.of("MISSION_REQUEST_INT")] == [0, 1, 1]
    assert out.of("MISSION_ACK") == []


def test_legacy_mission_item_is_accepted(rig):
    server, flight, _, out, _ = rig
    server.handle_mission_count(count(1))
    server.handle_mission_item(from_gcs(M.MAVLink_mission_item_message(
        1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
        47.5, 8.6, 20.0, MISSION)))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert flight.mission()[0].lat_deg == pytest.approx(47.5, abs=1e-6)


def test_ground_station_ack_during_upload_cancels_it(rig):
    server, flight, _, out, _ = rig
    server.handle_mission_count(count(3))
    server.handle_mission_ack(from_gcs(M.MAVLink_mission_ack_message(
        1, 1, M.MAV_MISSION_OPERATION_CANCELLED, MISSION)))
    assert server.upload is None and flight.called("set_mission") == []


def test_second_ground_station_cannot_interleave_an_upload(rig):
    server, _, _, out, _ = rig
    server.handle_mission_count(count(3))
    server.handle_mission_count(count(2, sysid=254))
    ack = out.last("MISSION_ACK")
    assert ack.type == M.MAV_MISSION_DENIED and ack.target_system == 254
    assert server.upload.peer.sysid == 255


def test_new_count_from_same_station_restarts_the_upload(rig):
    server, flight, _, out, _ = rig
    server.handle_mission_count(count(3))
    server.handle_mission_item_int(wp(0))
    upload(server, plan(2))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert len(flight.mission()) == 2


def test_flight_code_refusal_gives_denied_and_keeps_old_mission(rig):
    server, flight, _, out, texts = rig
    flight.outcomes["set_mission"] = CommandOutcome(Outcome.DENIED, "mission running")
    upload(server, plan(2))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_DENIED
    assert flight.mission() == [] and "mission running" in texts[-1]


def test_repeated_last_item_gets_the_ack_again(rig):
    server, flight, _, out, _ = rig
    items = plan(2)
    upload(server, items)
    server.handle_mission_item_int(items[-1])  # our ACK was lost
    assert [a.type for a in out.of("MISSION_ACK")] == [M.MAV_MISSION_ACCEPTED] * 2
    assert len(flight.called("set_mission")) == 1


def test_count_zero_clears(rig):
    server, flight, _, out, _ = rig
    upload(server, plan(3))
    server.handle_mission_count(count(0))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED and flight.mission() == []


def _download(server, out, mission_type=MISSION, legacy=False):
    server.handle_mission_request_list(from_gcs(M.MAVLink_mission_request_list_message(1, 1, mission_type)))
    n = out.last("MISSION_COUNT").count
    items = []
    for seq in range(n):
        cls = M.MAVLink_mission_request_message if legacy else M.MAVLink_mission_request_int_message
        server._handle_request(from_gcs(cls(1, 1, seq, mission_type)))
        items.append(out[-1])
    server.handle_mission_ack(from_gcs(M.MAVLink_mission_ack_message(1, 1, 0, mission_type)))
    return items


def test_download_round_trips_with_home_as_item_0(rig):
    server, flight, _, out, _ = rig
    upload(server, plan(3))
    items = _download(server, out)
    assert [i.get_type() for i in items] == ["MISSION_ITEM_INT"] * 3
    assert [i.seq for i in items] == [0, 1, 2]
    assert (items[0].x, items[0].y, items[0].z) == (474000000, 85000000, 400.0)  # home, AMSL
    assert items[0].frame == M.MAV_FRAME_GLOBAL
    assert (items[2].x, items[2].z) == (474020000, 30.0)
    assert server.download is None


def test_download_with_legacy_requests_sends_float_items(rig):
    server, _, _, out, _ = rig
    upload(server, plan(2))
    items = _download(server, out, legacy=True)
    assert items[1].get_type() == "MISSION_ITEM" and items[1].x == pytest.approx(47.401)


def test_download_of_empty_mission_reports_home_only(rig):
    server, _, _, out, _ = rig
    items = _download(server, out)
    assert len(items) == 1 and items[0].x == 474000000


def test_request_beyond_the_list_is_invalid_sequence(rig):
    server, _, _, out, _ = rig
    server.handle_mission_request_list(from_gcs(M.MAVLink_mission_request_list_message(1, 1, MISSION)))
    server.handle_mission_request_int(from_gcs(M.MAVLink_mission_request_int_message(1, 1, 5, MISSION)))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_INVALID_SEQUENCE


def test_clear_all_acks_and_clears(rig):
    server, flight, _, out, _ = rig
    upload(server, plan(3))
    server.handle_mission_clear_all(from_gcs(M.MAVLink_mission_clear_all_message(1, 1, MISSION)))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED and flight.mission() == []


def test_fence_and_rally_are_stored_separately(rig):
    server, flight, _, out, _ = rig
    upload(server, plan(2))
    fence = [wp(i, command=M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mission_type=FENCE, p1=3)
             for i in range(3)]
    upload(server, fence, FENCE)
    assert out.last("MISSION_ACK").mission_type == FENCE
    upload(server, [wp(0, command=M.MAV_CMD_NAV_RALLY_POINT, mission_type=RALLY)], RALLY)
    assert len(server.stored[FENCE]) == 3 and len(server.stored[RALLY]) == 1
    assert len(flight.mission()) == 2
    assert [i.command for i in _download(server, out, FENCE)] == [5001] * 3
    server.handle_mission_clear_all(from_gcs(M.MAVLink_mission_clear_all_message(1, 1, FENCE)))
    assert server.stored[FENCE] == [] and len(flight.mission()) == 2


def test_waypoint_in_a_fence_list_is_unsupported(rig):
    server, _, _, out, _ = rig
    server.handle_mission_count(count(1, FENCE))
    server.handle_mission_item_int(wp(0, mission_type=FENCE))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_UNSUPPORTED


def test_clear_all_types_at_once(rig):
    server, flight, _, out, _ = rig
    upload(server, plan(2))
    upload(server, [wp(0, command=M.MAV_CMD_NAV_RALLY_POINT, mission_type=RALLY)], RALLY)
    server.handle_mission_clear_all(from_gcs(M.MAVLink_mission_clear_all_message(
        1, 1, M.MAV_MISSION_TYPE_ALL)))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert flight.mission() == [] and server.stored[RALLY] == []


def test_unknown_mission_type_is_unsupported(rig):
    server, _, _, out, _ = rig
    server.handle_mission_count(count(1, mission_type=7))
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_UNSUPPORTED


def test_flight_code_can_extend_the_supported_commands():
    out = Outbox()
    flight = FakeFlight(**HOME)
    server = MissionServer(flight, out.append, FakeClock(), lambda *a: None, flight.status,
                           supported_commands=DEFAULT_MISSION_COMMANDS | {M.MAV_CMD_DO_SET_SERVO})
    upload(server, [wp(0), wp(1, command=M.MAV_CMD_DO_SET_SERVO, frame=M.MAV_FRAME_MISSION, lat=0, lon=0)])
    assert out.last("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED


def test_set_current_is_answered_with_mission_current(rig):
    server, flight, _, out, _ = rig
    upload(server, plan(4))
    server.handle_mission_set_current(from_gcs(M.MAVLink_mission_set_current_message(1, 1, 2)))
    assert flight.called("set_mission_current") == [(2,)]
    current = out.last("MISSION_CURRENT")
    assert (current.seq, current.total) == (2, 3)


def test_reached_items_are_reported(rig):
    server, flight, _, out, _ = rig
    flight.reach(1)
    flight.reach(2)
    server.report_reached(flight.status())
    assert [m.seq for m in out.of("MISSION_ITEM_REACHED")] == [1, 2]


def test_download_ignores_uploaded_item_0_for_current_home(rig):
    server, flight, _, out, _ = rig
    upload(server, [wp(0, lat=10.0, lon=10.0), wp(1)])
    assert flight.mission()[0].lat_deg == pytest.approx(10.0)
    assert _download(server, out)[0].x == 474000000
