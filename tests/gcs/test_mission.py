"""Mission client, stepped one message at a time with a fake clock."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.mission_item import MissionItem
from gcs.services.mission import (MissionClear, MissionDownload, MissionProtocolError,
                                  MissionRejected, MissionResult, MissionTimeout, MissionUpload,
                                  STEADY_FLOOR, STEADY_REPEATS, item_from_message,
                                  item_to_message)
from tests.gcs.helpers import RttEstimator, Wire, from_vehicle


def items(n):
    return [MissionItem(seq=i, x=47.3977419 + i * 1e-4, y=8.5455938, z=10.0 + i) for i in range(n)]


def request(seq, mission_type=0):
    return from_vehicle(mavlink.MAVLink_mission_request_int_message(255, 190, seq, mission_type))


def ack(result, mission_type=0):
    return from_vehicle(mavlink.MAVLink_mission_ack_message(255, 190, result, mission_type))


def test_upload_resends_count_after_timeout():
    wire = Wire()
    op = MissionUpload(wire, (1, 1), RttEstimator(), items(2), timeout=0.5, retries=3)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    assert wire.types() == ["MISSION_COUNT", "MISSION_COUNT"]


def test_upload_answers_requests_and_rerequests_then_accepts():
    wire = Wire()
    progress = []
    op = MissionUpload(wire, (1, 1), RttEstimator(), items(3), progress=lambda a, b: progress.append(a))
    op.start(0.0)
    for seq in (0, 1, 1, 2):  # item 1 requested twice: the vehicle lost it
        op.handle_message(request(seq), 0.01)
    sent = wire.take()[1:]
    assert [m.seq for m in sent] == [0, 1, 1, 2]
    assert all(m.get_type() == "MISSION_ITEM_INT" for m in sent)
    assert progress == [1, 2, 3]
    op.handle_message(ack(mavlink.MAV_MISSION_ACCEPTED), 0.02)
    assert op.done and op.error is None and op.result == 3


def test_upload_repeats_last_item_when_ack_is_missing():
    wire = Wire()
    op = MissionUpload(wire, (1, 1), RttEstimator(), items(1), timeout=0.3)
    op.start(0.0)
    op.handle_message(request(0), 0.01)
    wire.take()
    op.handle_timeout(op.deadline)
    assert [(m.get_type(), m.seq) for m in wire.take()] == [("MISSION_ITEM_INT", 0)]
    op.handle_timeout(op.deadline)
    # then two copies: one more than the vehicle's requests for it, so a vehicle holding it answers
    assert [(m.get_type(), m.seq) for m in wire.take()] == [("MISSION_ITEM_INT", 0)] * 2


@pytest.mark.timeout(10)
@pytest.mark.parametrize("samples", [[0.02], [0.02] * 40], ids=["one sample", "collapsed spread"])
def test_upload_repeats_an_item_at_the_round_trip_timeout_before_backing_off(samples):
    rtt = RttEstimator()
    for sample in samples:
        rtt.sample(sample)
    op = MissionUpload(Wire(), (1, 1), rtt, items(3), timeout=1.0)
    op.start(0.0)
    op.handle_message(request(0), 0.0)
    # the measured timeout, but not inside the ordinary spread of round trips
    rto = max(rtt.timeout(1.0), STEADY_FLOOR * rtt.srtt)
    waits = []
    for _ in range(STEADY_REPEATS + 2):
        now = op.deadline
        op.handle_timeout(now)
        waits.append(op.deadline - now)
    steady = STEADY_REPEATS
    assert waits[:steady] == pytest.approx([rto] * steady)
    assert waits[steady] > 1.4 * waits[0] and waits[steady + 1] > waits[steady]  # then backs off


def test_upload_error_ack_names_the_result():
    op = MissionUpload(Wire(), (1, 1), RttEstimator(), items(5))
    op.start(0.0)
    op.handle_message(ack(mavlink.MAV_MISSION_NO_SPACE), 0.01)
    assert isinstance(op.error, MissionRejected)
    assert op.error.result is MissionResult.MAV_MISSION_NO_SPACE
    assert "MAV_MISSION_NO_SPACE" in str(op.error)


def test_upload_rejects_request_beyond_count():
    op = MissionUpload(Wire(), (1, 1), RttEstimator(), items(2))
    op.start(0.0)
    op.handle_message(request(5), 0.01)
    assert isinstance(op.error, MissionProtocolError)


def test_upload_times_out_after_bounded_retries():
    op = MissionUpload(Wire(), (1, 1), RttEstimator(), items(2), timeout=0.1, retries=2)
    op.start(0.0)
    for _ in range(3):
        op.handle_timeout(op.deadline)
    assert isinstance(op.error, MissionTimeout)


def test_upload_ignores_other_mission_types():
    op = MissionUpload(Wire(), (1, 1), RttEstimator(), items(2), mission_type=1)
    op.start(0.0)
    op.handle_message(ack(mavlink.MAV_MISSION_ERROR, mission_type=0), 0.01)
    assert not op.done


def test_download_requests_each_item_and_acks():
    wire = Wire()
    src = items(2)
    op = MissionDownload(wire, (1, 1), RttEstimator(), timeout=0.2)
    op.start(0.0)
    op.handle_message(from_vehicle(mavlink.MAVLink_mission_count_message(255, 190, 2, 0)), 0.01)
    op.handle_timeout(op.deadline)  # item 0 lost: asked again
    op.handle_timeout(op.deadline)  # and again, twice now (the vehicle answers each copy)
    op.handle_message(from_vehicle(item_to_message(src[0], (255, 190))), 0.3)
    op.handle_message(from_vehicle(item_to_message(src[0], (255, 190))), 0.3)  # duplicate
    op.handle_message(from_vehicle(item_to_message(src[1], (255, 190))), 0.31)
    assert wire.types() == ["MISSION_REQUEST_LIST"] + ["MISSION_REQUEST_INT"] * 5 + ["MISSION_ACK"]
    assert [m.seq for m in wire.sent[1:6]] == [0, 0, 0, 0, 1]
    assert op.done and op.result == src


def test_download_of_empty_mission_acks_count():
    wire = Wire()
    op = MissionDownload(wire, (1, 1), RttEstimator())
    op.start(0.0)
    op.handle_message(from_vehicle(mavlink.MAVLink_mission_count_message(255, 190, 0, 0)), 0.01)
    assert op.done and op.result == [] and wire.types()[-1] == "MISSION_ACK"


def test_clear_waits_for_ack():
    wire = Wire()
    op = MissionClear(wire, (1, 1), RttEstimator(), timeout=0.1)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    op.handle_message(ack(mavlink.MAV_MISSION_ACCEPTED), 0.2)
    assert wire.types() == ["MISSION_CLEAR_ALL"] * 2 and op.done and op.error is None


def test_int_scaling_round_trips_seven_decimals():
    it = MissionItem(x=-35.3632621, y=149.1652374, z=584.25)
    msg = item_to_message(it, (1, 1))
    assert (msg.x, msg.y) == (-353632621, 1491652374)
    assert item_from_message(from_vehicle(msg)) == it


def test_local_frame_uses_1e4_scaling():
    it = MissionItem(frame=mavlink.MAV_FRAME_LOCAL_NED, x=12.3456, y=-1.5, z=-10.0)
    msg = item_to_message(it, (1, 1))
    assert (msg.x, msg.y) == (123456, -15000)


def _uploading(n=4, **options):
    """An upload that has answered requests 0..n-2; returns (op, wire)."""
    wire = Wire()
    op = MissionUpload(wire, (1, 1), RttEstimator(), items(n), timeout=0.5, **options)
    op.start(0.0)
    for seq in range(n - 1):
        op.handle_message(request(seq), 0.1 * (seq + 1))
    wire.take()
    return op, wire


@pytest.mark.timeout(10)
def test_upload_answers_a_stale_request_but_keeps_its_step():
    progress = []
    op, wire = _uploading(4, progress=lambda a, b: progress.append(a))
    deadline = op.deadline
    op.handle_message(request(1), 0.35)  # delayed on the link, or duplicated
    assert [(m.get_type(), m.seq) for m in wire.take()] == [("MISSION_ITEM_INT", 1)]
    assert op.deadline == deadline and progress == [1, 2, 3] and not op.done
    op.handle_timeout(op.deadline)  # what a timeout repeats is still the newest item
    assert [m.seq for m in wire.take()] == [2]


@pytest.mark.timeout(10)
def test_upload_ignores_an_invalid_sequence_ack_mid_upload():
    op, wire = _uploading(3)
    op.handle_message(ack(mavlink.MAV_MISSION_INVALID_SEQUENCE), 0.3)  # ArduPilot: carries on
    assert not op.done
    op.handle_message(request(2), 0.4)
    op.handle_message(ack(mavlink.MAV_MISSION_ACCEPTED), 0.5)
    assert op.done and op.error is None and op.result == 3


@pytest.mark.timeout(10)
def test_vehicle_rerequests_spend_none_of_the_retries():
    op, wire = _uploading(3, retries=2)
    for k in range(10):  # the vehicle keeps losing our item 1 and asking again
        op.handle_message(request(1), 1.0 + k)
    assert not op.done and [m.seq for m in wire.take()] == [1] * 10
    for _ in range(3):  # then falls silent: our own retries are still bounded
        op.handle_timeout(op.deadline)
    assert wire.types() == ["MISSION_ITEM_INT"] * 3 + ["MISSION_COUNT"]  # repeats: 1, then 2 copies
    for _ in range(3):  # and a vehicle gone for good ends the upload
        op.handle_timeout(op.deadline)
    assert isinstance(op.error, MissionTimeout) and "after MISSION_COUNT" in str(op.error)


@pytest.mark.timeout(10)
def test_cancel_after_the_last_item_was_requested_starts_over():
    op, wire = _uploading(3)
    op.handle_message(request(2), 0.4)  # the last item: the vehicle never got it
    wire.take()
    op.handle_message(ack(mavlink.MAV_MISSION_OPERATION_CANCELLED), 9.0)
    assert not op.done and wire.types() == ["MISSION_COUNT"]
    wire.take()
    op.handle_message(request(2), 9.1)  # left over from the attempt just replaced: ignored
    assert wire.sent == []
    for seq in range(3):
        op.handle_message(request(seq), 9.2 + 0.1 * seq)
    op.handle_message(ack(mavlink.MAV_MISSION_ACCEPTED), 9.6)
    assert [m.seq for m in wire.sent] == [0, 1, 2] and op.done and op.result == 3


@pytest.mark.timeout(10)
def test_silent_vehicle_gets_the_upload_started_over():
    """The vehicle cancelled and its ACK was lost: it ignores our items from then on."""
    op, wire = _uploading(3, retries=40)
    started = 0.3  # the last request (item 2)
    while wire.types()[-1:] != ["MISSION_COUNT"]:
        assert not op.done
        now = op.deadline
        op.handle_timeout(now)
    assert MissionUpload.RESTART_AFTER < now - started <= MissionUpload.RESTART_AFTER + 0.5
    assert set(wire.types()[:-1]) == {"MISSION_ITEM_INT"}
    wire.take()
    for seq in range(3):
        op.handle_message(request(seq), now + 0.1 * (seq + 1))
    op.handle_message(ack(mavlink.MAV_MISSION_ACCEPTED), now + 0.5)
    assert [m.seq for m in wire.sent] == [0, 1, 2] and op.done and op.result == 3


@pytest.mark.timeout(10)
def test_late_cancel_of_the_attempt_replaced_after_a_cut_is_stale():
    op, wire = _uploading(3)
    op.link_resumed(5.0)  # the link came back: start over
    assert wire.types()[-1] == "MISSION_COUNT"
    op.handle_message(ack(mavlink.MAV_MISSION_OPERATION_CANCELLED), 5.1)  # sent during the cut
    assert not op.done
    for seq in range(3):
        op.handle_message(request(seq), 5.2 + 0.1 * seq)
    op.handle_message(ack(mavlink.MAV_MISSION_ACCEPTED), 5.6)
    assert op.done and op.error is None and op.result == 3
