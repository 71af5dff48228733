"""Parameter client, stepped one message at a time with a fake clock."""

import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.services.param import (ParamClient, ParamDownload, ParamEncoding, ParamNotFound, ParamRead,
                                ParamSet, ParamSetRejected, ParamTimeout, ParamValueError,
                                decode_param_value, detect_param_encoding, diff_params,
                                encode_param_value)
from tests.gcs.helpers import RttEstimator, Wire, from_vehicle

INT32, REAL32, INT8 = (mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_REAL32,
                       mavlink.MAV_PARAM_TYPE_INT8)
C_CAST = ParamEncoding.C_CAST


def value_msg(name, value, ptype, count, index):
    return from_vehicle(mavlink.MAVLink_param_value_message(name.encode(), value, ptype, count, index))


def test_download_requests_list_then_finishes_with_every_index():
    wire = Wire()
    seen = []
    op = ParamDownload(wire, (1, 1), RttEstimator(), C_CAST, progress=lambda a, b: seen.append((a, b)))
    op.start(0.0)
    assert wire.types() == ["PARAM_REQUEST_LIST"] * ParamDownload.COPIES
    for i in (2, 0, 1, 1):  # reordered, duplicated
        op.handle_message(value_msg(f"P{i}", float(i), INT32, 3, i), 0.01)
    assert op.done and [p.name for p in op.result] == ["P0", "P1", "P2"]
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_download_rerequests_missing_indices_by_index():
    wire = Wire()
    op = ParamDownload(wire, (1, 1), RttEstimator(), C_CAST, timeout=0.5)
    op.start(0.0)
    wire.take()
    for i in (0, 3, 4):
        op.handle_message(value_msg(f"P{i}", 0.0, REAL32, 5, i), 0.01)
    op.handle_timeout(op.deadline)
    requests = wire.take()
    copies = ParamDownload.COPIES
    assert sorted(m.param_index for m in requests) == [1] * copies + [2] * copies
    assert all(m.get_type() == "PARAM_REQUEST_READ" for m in requests)
    # index 1 answered, index 2 lost again: only 2 is asked for once more
    op.handle_message(value_msg("P1", 0.0, REAL32, 5, 1), op.deadline - 0.01)
    op.handle_timeout(op.deadline)
    assert [m.param_index for m in wire.take()] == [2] * copies
    op.handle_message(value_msg("P2", 0.0, REAL32, 5, 2), op.deadline - 0.01)
    assert op.done and len(op.result) == 5


def test_download_resends_list_request_when_nothing_arrives():
    wire = Wire()
    op = ParamDownload(wire, (1, 1), RttEstimator(), C_CAST, timeout=0.2, retries=2)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    op.handle_timeout(op.deadline)
    assert wire.types() == ["PARAM_REQUEST_LIST"] * 3 * ParamDownload.COPIES
    op.handle_timeout(op.deadline)
    assert isinstance(op.error, ParamTimeout)


@pytest.mark.timeout(10)
def test_download_times_repairs_by_the_round_trip_measured_after_they_were_sent():
    # the list request was repeated, so no round trip is known (Karn's rule)
    wire = Wire()
    op = ParamDownload(wire, (1, 1), RttEstimator(), C_CAST, timeout=1.0)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    for i, t in ((0, 1.01), (3, 1.03), (6, 1.05)):  # a stream paced 20 ms apart, holes between
        op.handle_message(value_msg(f"P{i}", 0.0, REAL32, 8, i), t)
    assert op.deadline == pytest.approx(1.11)  # paused: 3 x its longest gap, not the 1 s ceiling
    wire.take()
    op.handle_timeout(op.deadline)  # repairs 1, 2, 4, 5, 7 with no round trip known
    assert sorted({m.param_index for m in wire.take()}) == [1, 2, 4, 5, 7]
    op.handle_message(value_msg("P1", 0.0, REAL32, 8, 1), 1.13)  # 20 ms: the first sample
    # the others are now due one measured timeout after they went out, not at the ceiling
    assert op.deadline == pytest.approx(1.11 + 0.02 + 4 * 0.01)


def test_download_gives_up_on_an_index_after_bounded_retries():
    wire = Wire()
    op = ParamDownload(wire, (1, 1), RttEstimator(), C_CAST, timeout=0.1, retries=3)
    op.start(0.0)
    op.handle_message(value_msg("P0", 0.0, REAL32, 2, 0), 0.01)
    for _ in range(10):
        if op.done:
            break
        op.handle_timeout(op.deadline)
    assert isinstance(op.error, ParamTimeout) and "index 1" in str(op.error)


def test_unsolicited_value_does_not_count_as_list_item():
    op = ParamDownload(Wire(), (1, 1), RttEstimator(), C_CAST)
    op.start(0.0)
    op.handle_message(value_msg("X", 1.0, REAL32, 1, 65535), 0.01)
    assert not op.done


def test_set_waits_for_matching_echo():
    wire = Wire()
    op = ParamSet(wire, (1, 1), RttEstimator(), C_CAST, "RATE_P", 0.15, REAL32)
    op.start(0.0)
    msg = wire.sent[0]
    assert msg.get_type() == "PARAM_SET" and msg.param_id == "RATE_P"
    op.handle_message(value_msg("RATE_P", 0.15, REAL32, 10, 3), 0.05)
    assert op.done and op.result.value == pytest.approx(0.15)


def test_set_retries_without_echo_then_times_out():
    wire = Wire()
    op = ParamSet(wire, (1, 1), RttEstimator(), C_CAST, "A", 1, INT32, timeout=0.1, retries=2)
    op.start(0.0)
    for _ in range(3):
        op.handle_timeout(op.deadline)
    assert wire.types() == ["PARAM_SET"] * 3
    assert isinstance(op.error, ParamTimeout)


def test_set_rejected_after_repeated_unchanged_echo():
    wire = Wire()
    op = ParamSet(wire, (1, 1), RttEstimator(), C_CAST, "A", 5, INT32, mismatches=2)
    op.start(0.0)
    op.handle_message(value_msg("A", 3.0, INT32, 1, 0), 0.01)  # maybe stale: set again
    assert not op.done and wire.types() == ["PARAM_SET", "PARAM_SET"]
    op.handle_message(value_msg("A", 3.0, INT32, 1, 0), 0.02)
    assert isinstance(op.error, ParamSetRejected)
    assert op.error.actual == 3 and op.error.requested == 5


def test_set_ignores_answers_still_due_to_earlier_requests():
    # a read retried twice leaves two late answers with the old value in flight
    wire = Wire()
    op = ParamSet(wire, (1, 1), RttEstimator(), C_CAST, "A", 5, INT32, mismatches=2, stale=2)
    op.start(0.0)
    for t in (0.01, 0.02):
        op.handle_message(value_msg("A", 3.0, INT32, 1, 0), t)
    assert not op.done and wire.types() == ["PARAM_SET"]  # not counted, nothing resent
    op.handle_message(value_msg("A", 3.0, INT32, 1, 0), 0.03)  # this one answers our set
    assert not op.done and wire.types() == ["PARAM_SET", "PARAM_SET"]
    op.handle_message(value_msg("A", 5.0, INT32, 1, 0), 0.04)
    assert op.done and op.result.value == 5


def test_client_counts_answers_due_per_name():
    class Channel:
        system_id, component_id = 1, 1
        sent = []

        def send(self, msg):
            self.sent.append(msg)

    client = ParamClient(Channel())
    send = client._sender("A")
    for _ in range(3):  # a read and its two retries
        send(mavlink.MAVLink_param_request_read_message(1, 1, b"A", -1))
    client.handle_message(value_msg("A", 3.0, INT32, 1, 0))
    client.handle_message(value_msg("B", 1.0, INT32, 1, 1))
    assert client._due == {"A": 2}
    client.handle_message(value_msg("A", 3.0, INT32, 1, 0))
    client.handle_message(value_msg("A", 3.0, INT32, 1, 0))
    client.handle_message(value_msg("A", 3.0, INT32, 1, 0))  # a broadcast: never below zero
    assert client._due == {}


def test_read_unknown_name_is_not_found():
    op = ParamRead(Wire(), (1, 1), RttEstimator(), C_CAST, "NOPE", timeout=0.1, retries=1)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    op.handle_timeout(op.deadline)
    assert isinstance(op.error, ParamNotFound)


def test_c_cast_and_bytewise_integer_encoding():
    assert encode_param_value(1234, INT32, ParamEncoding.C_CAST) == 1234.0
    raw = encode_param_value(1234, INT32, ParamEncoding.BYTEWISE)
    assert struct.pack("<f", raw) == struct.pack("<i", 1234)
    assert decode_param_value(raw, INT32, ParamEncoding.BYTEWISE) == 1234
    assert decode_param_value(-7.0, INT8, ParamEncoding.C_CAST) == -7
    assert decode_param_value(encode_param_value(-7, INT8, ParamEncoding.BYTEWISE), INT8,
                              ParamEncoding.BYTEWISE) == -7


def test_value_checks():
    with pytest.raises(ParamValueError):
        encode_param_value(1.5, INT32, C_CAST)
    with pytest.raises(ParamValueError):
        encode_param_value(300, INT8, C_CAST)


def test_encoding_detection():
    assert detect_param_encoding(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) is ParamEncoding.C_CAST
    assert detect_param_encoding(mavlink.MAV_AUTOPILOT_PX4) is ParamEncoding.BYTEWISE
    assert detect_param_encoding(0, mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST) is C_CAST


def test_diff_compares_at_float32_precision():
    d = diff_params({"A": 0.1, "B": 1, "C": 2.0}, {"A": 0.10000000149, "B": 2, "D": 1})
    assert [(x.name, x.left, x.right) for x in d] == [("B", 1, 2), ("C", 2.0, None), ("D", None, 1)]
