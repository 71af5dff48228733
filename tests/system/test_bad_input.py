"""Bad input against the real ``autopilot`` process: refused cleanly, never fatal.

The MAVLink servers have unit tests for each case against a fake flight
interface (tests/autopilot/mavlink); these prove them once end to end, through
the real UDP link, the real parameter store and the real flight code:

* random datagrams, corrupted MAVLink 1 and 2 frames (bad CRC, truncated, bad
  length, unknown message id, garbage before a good frame) are dropped and
  counted (SYS_STATUS ``errors_comm`` grows); a corrupted PARAM_SET changes
  nothing; the process keeps answering and exits cleanly (fixture);
* an unknown command gets exactly MAV_RESULT_UNSUPPORTED, as COMMAND_LONG,
  as COMMAND_INT and as a retry;
* PARAM_SET out of range, non-integer for an integer parameter, NaN, or not one of
  an enumeration's values is refused: the PARAM_VALUE echo carries the unchanged
  value and a STATUSTEXT says why; an unknown name gets a STATUSTEXT;
* an abandoned mission upload ends in MISSION_ACK(OPERATION_CANCELLED) after the
  vehicle's re-requests, an upload with an unsupported command or frame ends in
  MISSION_ACK(UNSUPPORTED / UNSUPPORTED_FRAME), an infinite parameter in
  MISSION_ACK(INVALID_PARAMn): each time the previous mission is still on board;
* NaN in param1..4 of a mission item ("not set", as QGroundControl writes a
  waypoint's yaw) is accepted and stored as 0, as ArduPilot does.
"""

from __future__ import annotations

import math
import random

import pytest
from pymavlink.dialects.v10 import ardupilotmega as M1

from .harness import HOME, AutopilotProcess, Item, M, download_mission, upload_mission

pytestmark = pytest.mark.timeout(90)

LAT, LON, ALT = HOME
MISSION_A = [
    Item(M.MAV_CMD_NAV_WAYPOINT, LAT, LON, ALT, frame=M.MAV_FRAME_GLOBAL),
    Item(M.MAV_CMD_NAV_TAKEOFF, LAT, LON, 10.0),
    Item(M.MAV_CMD_NAV_WAYPOINT, LAT + 3e-4, LON, 10.0, params=(0.0, 2.0, 0.0, 0.0)),
    Item(M.MAV_CMD_NAV_LAND, LAT + 3e-4, LON + 3e-4, 0.0),
]


@pytest.fixture(scope="module")
def heli(tmp_path_factory):
    """One helicopter process for the tests that leave it as they found it.

    Each test starts from a known state (uploads its own first mission); the
    process must still exit cleanly at the end of the module.
    """
    ap = AutopilotProcess(tmp_path_factory.mktemp("bad-input"), frame="heli", seed=5)
    try:
        yield ap
        ap.assert_answering()
        ap.stop()
    finally:
        ap.kill()


def encoder(sysid: int = 255, compid: int = 190, mavlink1: bool = False):
    """A ground station's encoder, MAVLink 2 or (``mavlink1``) MAVLink 1 framing."""
    return (M1 if mavlink1 else M).MAVLink(None, srcSystem=sysid, srcComponent=compid)


def request_version(target: int):
    return M.MAVLink_command_long_message(target, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                          M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)


def assert_mission(ap, expected: list[Item]) -> None:
    """The vehicle's mission is ``expected`` (item 0 is home and reports the current home)."""
    items = download_mission(ap.monitor, ap.sysid)
    assert len(items) == len(expected), [(i.seq, i.command) for i in items]
    for got, want in zip(items[1:], expected[1:]):
        assert got.command == want.command
        assert got.x == round(want.lat * 1e7) and got.y == round(want.lon * 1e7)
        assert got.z == pytest.approx(want.alt)
        assert [got.param1, got.param2, got.param3, got.param4] == pytest.approx(list(want.params))


def read_param(ap, name: str) -> float:
    mon = ap.monitor
    since = mon.mark()
    mon.mav.param_request_read_send(ap.sysid, 1, name.encode(), -1)
    return mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name, since=since).param_value


def test_garbage_and_corrupted_frames_are_ignored(start_autopilot):
    ap = start_autopilot("heli", seed=3)
    mon = ap.monitor
    rng = random.Random(20240611)
    before = mon.wait_for("SYS_STATUS", since=0).errors_comm
    speed = read_param(ap, "WPNAV_SPEED")

    # 1. random datagrams, some starting with a MAVLink magic byte
    for i in range(300):
        junk = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 280)))
        if i % 3 == 0:
            junk = bytes([rng.choice((0xFD, 0xFE))]) + junk
        mon.send_raw(junk)

    # 2. corrupted copies of a real PARAM_SET (MAVLink 2 and 1): a bad CRC must not apply it
    for mav, dialect in ((encoder(), M), (encoder(mavlink1=True), M1)):
        param_set = dialect.MAVLink_param_set_message(ap.sysid, 1, b"WPNAV_SPEED", 12.5,
                                                      M.MAV_PARAM_TYPE_REAL32)
        good = bytearray(param_set.pack(mav))
        assert good[0] == (0xFE if dialect is M1 else 0xFD)
        for pos in range(len(good)):
            bad = bytearray(good)
            bad[pos] ^= 0x5A
            if pos == 0:
                continue  # a different magic byte is plain garbage, covered above
            mon.send_raw(bytes(bad))
        mon.send_raw(bytes(good[: len(good) // 2]))           # truncated
        longer = bytearray(good)
        longer[1] = 200                                       # length field larger than the frame
        mon.send_raw(bytes(longer))

    # 3. a well-formed MAVLink 2 frame of a message id the dialect lacks (its CRC cannot be
    #    checked without that id's CRC_EXTRA): counted as unknown, not handled
    unknown = bytearray(b"\xfd\x04\x00\x00\x07\xff\xbe\x3f\x42\x0f\x01\x02\x03\x04")
    mon.send_raw(bytes(unknown) + b"\x12\x34")

    # the kernel may have dropped part of the flood (full receive buffer): wait until it is read
    ap.assert_answering()

    # 4. garbage and then a good request in one datagram: the parser resynchronises
    since = mon.mark()
    mon.send_raw(bytes(rng.getrandbits(7) for _ in range(40)).replace(b"\xfd", b"").replace(b"\xfe", b"")
                 + request_version(ap.sysid).pack(encoder()))
    mon.wait_for("AUTOPILOT_VERSION", since=since, what="AUTOPILOT_VERSION after garbage + request")

    # 5. a good request followed by trailing garbage in one datagram is answered too
    since = mon.mark()
    mon.send_raw(request_version(ap.sysid).pack(encoder()) + b"\x00\xfd\x09" + bytes(range(30)))
    mon.wait_for("AUTOPILOT_VERSION", since=since, what="AUTOPILOT_VERSION after request + garbage")

    ap.assert_answering()
    assert read_param(ap, "WPNAV_SPEED") == pytest.approx(speed), "a corrupted PARAM_SET was applied"
    since = mon.mark()
    after = mon.wait_for("SYS_STATUS", since=since).errors_comm
    assert after > before + 100, f"errors_comm {before} -> {after}: bad frames not counted"
    mon.wait_for("HEARTBEAT", lambda m: m.get_srcSystem() == ap.sysid, since=since, timeout=5)


def test_unknown_command_is_unsupported(heli):
    ap = heli
    mon = ap.monitor
    unknown = 31999
    assert unknown not in M.enums["MAV_CMD"]
    for confirmation in (0, 1, 2):
        ack = mon.command(ap.sysid, unknown, 1, 2, 3, confirmation=confirmation)
        assert ack.result == M.MAV_RESULT_UNSUPPORTED
        assert (ack.target_system, ack.target_component) == (mon.sysid, mon.compid)

    since = mon.mark()
    mon.mav.command_int_send(ap.sysid, 1, M.MAV_FRAME_GLOBAL_INT, unknown, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = mon.wait_for("COMMAND_ACK", lambda m: m.command == unknown, since=since)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    acks = mon.messages("COMMAND_ACK", since)
    assert len([a for a in acks if a.command == unknown]) == 1, "one COMMAND_INT, one ACK"
    ap.assert_answering()


@pytest.mark.parametrize("name, value, reason", [
    ("WPNAV_SPEED", 500.0, r"outside range"),
    ("WPNAV_SPEED", math.nan, r"finite"),
    ("DISARM_DELAY", 2.5, r"integer parameter"),
    ("DISARM_DELAY", 1000.0, r"outside range|does not fit"),
    ("ARMING_CHECK", 7.0, r"not one of"),
])
def test_bad_param_set_is_refused(heli, name, value, reason):
    ap = heli
    mon = ap.monitor
    old = read_param(ap, name)
    since = mon.mark()
    mon.mav.param_set_send(ap.sysid, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)
    echo = mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name, since=since)
    assert echo.param_value == pytest.approx(old), "the echo must carry the unchanged value"
    text = mon.wait_text(reason, since=since)
    assert name in text
    assert read_param(ap, name) == pytest.approx(old)


def test_param_set_of_unknown_name_is_reported(heli):
    ap = heli
    mon = ap.monitor
    since = mon.mark()
    mon.mav.param_set_send(ap.sysid, 1, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32)
    assert "NO_SUCH_PARAM" in mon.wait_text(r"unknown parameter", since=since)
    assert not [m for m in mon.messages("PARAM_VALUE", since) if m.param_id == "NO_SUCH_PARAM"]
    ap.assert_answering()


def test_abandoned_upload_keeps_previous_mission(heli):
    ap = heli
    mon = ap.monitor
    assert upload_mission(mon, ap.sysid, MISSION_A).type == M.MAV_MISSION_ACCEPTED

    since = mon.mark()
    mon.mav.mission_count_send(ap.sysid, 1, 6, M.MAV_MISSION_TYPE_MISSION)
    first = mon.wait_for("MISSION_REQUEST_INT", mon.for_me, since=since)
    assert first.seq == 0
    item = MISSION_A[0]
    mon.mav.mission_item_int_send(ap.sysid, 1, 0, item.frame, item.command, 1, 1, 0, 0, 0, 0,
                                  round(item.lat * 1e7), round(item.lon * 1e7), item.alt, 0)
    # ... and then the ground station goes silent
    ack = mon.wait_for("MISSION_ACK", mon.for_me, timeout=20, since=since)
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    requests = [m.seq for m in mon.messages("MISSION_REQUEST_INT", since) if mon.for_me(m)]
    assert requests.count(1) >= 2, f"item 1 was not re-requested: {requests}"
    assert mon.wait_text(r"previous list kept", since=since)
    assert_mission(ap, MISSION_A)


@pytest.mark.parametrize("bad, result", [
    (Item(M.MAV_CMD_DO_SET_SERVO, params=(5.0, 1500.0, 0.0, 0.0)), M.MAV_MISSION_UNSUPPORTED),
    (Item(M.MAV_CMD_NAV_WAYPOINT, 10.0, 20.0, 5.0, frame=M.MAV_FRAME_LOCAL_NED),
     M.MAV_MISSION_UNSUPPORTED_FRAME),
    (Item(M.MAV_CMD_NAV_WAYPOINT, LAT, LON, 5.0, params=(0.0, 0.0, 0.0, math.inf)),
     M.MAV_MISSION_INVALID_PARAM4),
])
def test_refused_item_keeps_previous_mission(heli, bad, result):
    ap = heli
    mon = ap.monitor
    assert upload_mission(mon, ap.sysid, MISSION_A).type == M.MAV_MISSION_ACCEPTED
    since = mon.mark()
    ack = upload_mission(mon, ap.sysid, MISSION_A[:2] + [bad] + MISSION_A[2:])
    assert ack.type == result
    assert mon.wait_text(r"previous list kept", since=since)
    assert_mission(ap, MISSION_A)


def test_nan_item_parameters_mean_not_set(heli):
    ap = heli
    mon = ap.monitor
    nan = math.nan
    with_nan = [
        MISSION_A[0],
        Item(M.MAV_CMD_NAV_TAKEOFF, LAT, LON, 10.0, params=(0.0, 0.0, 0.0, nan)),
        Item(M.MAV_CMD_NAV_WAYPOINT, LAT + 3e-4, LON, 10.0, params=(0.0, 2.0, 0.0, nan)),
        Item(M.MAV_CMD_NAV_LAND, LAT + 3e-4, LON + 3e-4, 0.0, params=(nan, nan, nan, nan)),
    ]
    assert upload_mission(mon, ap.sysid, with_nan).type == M.MAV_MISSION_ACCEPTED
    assert_mission(ap, [
        MISSION_A[0],
        Item(M.MAV_CMD_NAV_TAKEOFF, LAT, LON, 10.0),
        Item(M.MAV_CMD_NAV_WAYPOINT, LAT + 3e-4, LON, 10.0, params=(0.0, 2.0, 0.0, 0.0)),
        Item(M.MAV_CMD_NAV_LAND, LAT + 3e-4, LON + 3e-4, 0.0),
    ])
