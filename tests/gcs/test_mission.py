"""Mission client, stepped one message at a time with a fake clock."""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.mission_item import MissionItem
from gcs.services.mission import (MissionClear, MissionDownload, MissionProtocolError,
                                  MissionRejected, MissionResult, MissionTimeout, MissionUpload,
                                  item_from_message, item_to_message)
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
    assert [(m.get_type(), m.seq) for m in wire.sent] == [("MISSION_ITEM_INT", 0)]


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
    op.handle_message(from_vehicle(item_to_message(src[0], (255, 190))), 0.3)
    op.handle_message(from_vehicle(item_to_message(src[0], (255, 190))), 0.3)  # duplicate
    op.handle_message(from_vehicle(item_to_message(src[1], (255, 190))), 0.31)
    assert wire.types() == ["MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST_INT",
                            "MISSION_REQUEST_INT", "MISSION_ACK"]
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
