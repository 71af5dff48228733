"""The endpoint over real UDP sockets on 127.0.0.1, driven by a pymavlink client.

The endpoint runs in a background thread on the wall clock (``udpout:`` to the
client's ``udpin:`` port, as the default connection to a ground station). Every
wait has a deadline; nothing sleeps to synchronise.
"""

import os
import socket
import threading
import time

import pytest
from pymavlink import mavutil
from pymavlink.mavftp import MAVFTP, FtpError, MAVFTPSettings

from autopilot.mavlink import MavlinkEndpoint
from autopilot.mavlink.wire import mavlink

from .fake_flight import FakeFlight
from .helpers import free_udp_port, make_store, packet

pytestmark = pytest.mark.timeout(120)

M = mavlink
SYSID = 1
HOME = dict(home_set=True, home_lat_deg=47.4, home_lon_deg=8.5, home_alt_amsl=400.0)


class Vehicle:
    """An endpoint polled in a thread, and the pymavlink client talking to it."""

    def __init__(self, flight, store, **options):
        port = free_udp_port()
        self.client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                                 source_component=190, dialect="ardupilotmega")
        self.flight = flight
        self.endpoint = MavlinkEndpoint(flight, store, SYSID, [f"udpout:127.0.0.1:{port}"],
                                        time.monotonic, **options)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        assert self.client.wait_heartbeat(timeout=5) is not None, "no heartbeat from the endpoint"

    def _run(self):
        while not self._stop.is_set():
            self.endpoint.poll()
            self._stop.wait(0.001)

    @property
    def alive(self):
        return self._thread.is_alive()

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self.endpoint.close()
        self.client.close()

    def recv(self, kind, condition=lambda m: True, timeout=5.0):
        """The next ``kind`` message satisfying ``condition``, or fail at the deadline."""
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise AssertionError(f"no {kind} within {timeout} s")
            msg = self.client.recv_match(type=kind, blocking=True, timeout=remaining)
            if msg is not None and condition(msg):
                return msg


@pytest.fixture
def vehicle_factory(monkeypatch):
    monkeypatch.setenv("MAVLINK20", "1")  # the client speaks MAVLink 2 from its first packet
    made = []

    def make(vehicle_type="heli", extra_params=0, status=(), **options):
        flight = FakeFlight(vehicle_type, **HOME, **dict(status))
        made.append(Vehicle(flight, make_store(extra_params), **options))
        return made[-1]

    yield make
    for vehicle in made:
        vehicle.close()


@pytest.mark.parametrize("vehicle_type, mode, mav_type, name", [
    ("heli", 5, M.MAV_TYPE_HELICOPTER, "LOITER"),
    ("plane", 10, M.MAV_TYPE_FIXED_WING, "AUTO"),
])
def test_heartbeat_content_and_pymavlink_mode_name(vehicle_factory, vehicle_type, mode, mav_type, name):
    v = vehicle_factory(vehicle_type, status={"mode_number": mode, "armed": True, "guided_enabled": True})
    hb = v.client.messages["HEARTBEAT"]
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (SYSID, 1)
    assert (hb.type, hb.autopilot) == (mav_type, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert hb.base_mode & (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED) == 9
    assert hb.get_msgbuf()[0] == 253  # MAVLink 2 framing
    assert v.client.flightmode == name and v.client.motors_armed()


def test_full_parameter_download(vehicle_factory):
    v = vehicle_factory(extra_params=400)
    total = len(v.endpoint.params)
    v.client.mav.param_request_list_send(SYSID, 1)
    seen = {}
    deadline = time.monotonic() + 10.0
    while len(seen) < total and time.monotonic() < deadline:
        msg = v.client.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if msg is not None:
            seen[msg.param_index] = msg
    assert sorted(seen) == list(range(total))
    assert {m.param_count for m in seen.values()} == {total}
    assert seen[v.endpoint.params.index_of("TST_BIG")].param_value == 100000.0


def test_param_set_echo_and_rejections(vehicle_factory):
    v = vehicle_factory()
    v.client.mav.param_set_send(SYSID, 1, b"TST_GAIN", 0.25, M.MAV_PARAM_TYPE_REAL32)
    echo = v.recv("PARAM_VALUE", lambda m: m.param_id == "TST_GAIN")
    assert echo.param_value == 0.25
    v.client.mav.param_set_send(SYSID, 1, b"TST_GAIN", 9.0, M.MAV_PARAM_TYPE_REAL32)
    assert v.recv("PARAM_VALUE", lambda m: m.param_id == "TST_GAIN").param_value == 0.25
    assert "outside range" in v.recv("STATUSTEXT").text
    v.client.mav.param_set_send(SYSID, 1, b"TST_COUNT", 1.5, M.MAV_PARAM_TYPE_REAL32)
    echo = v.recv("PARAM_VALUE", lambda m: m.param_id == "TST_COUNT")
    assert (echo.param_value, echo.param_type) == (10.0, M.MAV_PARAM_TYPE_INT16)
    assert "integer parameter" in v.recv("STATUSTEXT").text


def _items(n, mission_type=0, command=M.MAV_CMD_NAV_WAYPOINT):
    return [M.MAVLink_mission_item_int_message(
        SYSID, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0, 0, 0, 0,
        round((47.4 + 0.001 * seq) * 1e7), 85000000, 20.0 + seq, mission_type) for seq in range(n)]


def _upload(v, items, mission_type=0, answer=None):
    """Client side of an upload; answers requests up to ``answer`` items. Returns the ACK type."""
    v.client.mav.mission_count_send(SYSID, 1, len(items), mission_type)
    answer = len(items) if answer is None else answer
    while True:
        msg = v.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout=5.0)
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        if msg.seq < answer:
            v.client.mav.send(items[msg.seq])


def _download(v, mission_type=0):
    v.client.mav.mission_request_list_send(SYSID, 1, mission_type)
    count = v.recv("MISSION_COUNT").count
    items = []
    for seq in range(count):
        v.client.mav.mission_request_int_send(SYSID, 1, seq, mission_type)
        items.append(v.recv("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s))
    v.client.mav.mission_ack_send(SYSID, 1, M.MAV_MISSION_ACCEPTED, mission_type)
    return items


def test_mission_upload_download_clear_round_trip(vehicle_factory):
    v = vehicle_factory()
    assert _upload(v, _items(4)) == M.MAV_MISSION_ACCEPTED
    items = _download(v)
    assert [i.seq for i in items] == [0, 1, 2, 3]
    assert (items[0].x, items[0].z) == (474000000, 400.0)  # item 0 reports home
    assert [(i.x, i.z) for i in items[1:]] == [(474010000, 21.0), (474020000, 22.0), (474030000, 23.0)]
    assert _upload(v, _items(3, mission_type=M.MAV_MISSION_TYPE_RALLY, command=M.MAV_CMD_NAV_RALLY_POINT),
                   mission_type=M.MAV_MISSION_TYPE_RALLY) == M.MAV_MISSION_ACCEPTED
    assert len(_download(v, M.MAV_MISSION_TYPE_RALLY)) == 3
    v.client.mav.mission_clear_all_send(SYSID, 1, 0)
    assert v.recv("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert len(_download(v)) == 1 and v.flight.mission() == []  # home only
    assert len(_download(v, M.MAV_MISSION_TYPE_RALLY)) == 3  # other lists untouched


def test_abandoned_upload_keeps_the_old_mission(vehicle_factory):
    v = vehicle_factory(mission_item_timeout=0.05, mission_retries=2)
    assert _upload(v, _items(3)) == M.MAV_MISSION_ACCEPTED
    assert _upload(v, _items(5), answer=2) == M.MAV_MISSION_OPERATION_CANCELLED
    assert len(_download(v)) == 3 and len(v.flight.mission()) == 3


def test_unsupported_item_is_refused_and_old_mission_intact(vehicle_factory):
    v = vehicle_factory()
    assert _upload(v, _items(2)) == M.MAV_MISSION_ACCEPTED
    bad = _items(3)
    bad[2] = M.MAVLink_mission_item_int_message(SYSID, 1, 2, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_SET_SERVO,
                                                0, 1, 5, 1500, 0, 0, 0, 0, 0.0, 0)
    assert _upload(v, bad) == M.MAV_MISSION_UNSUPPORTED
    assert [i.x for i in _download(v)][1:] == [474010000]


def test_unknown_command_gets_unsupported_ack(vehicle_factory):
    v = vehicle_factory()
    v.client.mav.command_long_send(SYSID, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = v.recv("COMMAND_ACK", lambda m: m.command == 31337)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    assert (ack.target_system, ack.target_component) == (255, 190)


def test_garbage_and_corrupt_packets_are_ignored_while_valid_traffic_works(vehicle_factory):
    v = vehicle_factory()
    vehicle_port = v.endpoint.links[0].local_address
    request = packet(M.MAVLink_param_request_read_message(SYSID, 1, b"TST_GAIN", -1))
    corrupt = bytearray(request)
    corrupt[15] ^= 0x5A
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        for _ in range(200):
            raw.sendto(os.urandom(1 + os.urandom(1)[0]), vehicle_port)
        raw.sendto(bytes(corrupt), vehicle_port)
        raw.sendto(request[:9], vehicle_port)
        raw.sendto(b"\xfd\xff" + bytes(40) + request, vehicle_port)  # a bogus header glued to a packet
        raw.sendto(request, vehicle_port)
    assert v.recv("PARAM_VALUE", lambda m: m.param_id == "TST_GAIN").param_value == 0.5
    assert v.alive and v.endpoint.handler_errors == 0 and v.endpoint.rx_errors > 0
    v.client.mav.command_long_send(SYSID, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    assert v.recv("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_ACCEPTED


def test_ftp_is_nacked_so_mavftp_gives_up_at_once(vehicle_factory):
    v = vehicle_factory()
    settings = MAVFTPSettings([("debug", int, 0), ("pkt_loss_tx", int, 0), ("pkt_loss_rx", int, 0),
                               ("max_backlog", int, 5), ("burst_read_size", int, 80),
                               ("write_size", int, 80), ("write_qsize", int, 5),
                               ("idle_detection_time", float, 0.6), ("read_retry_time", float, 0.3),
                               ("retry_time", float, 0.2)])
    started = time.monotonic()
    ftp = MAVFTP(v.client, SYSID, 1, settings)  # sends ResetSessions and waits for its reply
    v.client.mav.command_long_send(SYSID, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)  # keep the link busy
    ftp.cmd_get(["@PARAM/param.pck?withdefaults=1"], callback=lambda *a: None)
    result = ftp.process_ftp_reply("OpenFileRO", timeout=3.0)
    assert result.error_code == FtpError.FileNotFound
    assert time.monotonic() - started < 3.0
