"""Connection strings, transports on loopback, and robust decoding."""

import os
import socket

import pytest

from autopilot.mavlink.errors import LinkConfigError, LinkOpenError
from autopilot.mavlink.link import (TcpClientLink, TcpServerLink, UdpInLink, UdpOutLink, open_link)
from autopilot.mavlink.wire import mavlink

from .helpers import MemoryLink, free_udp_port, packet, wait_for

pytestmark = pytest.mark.timeout(120)

M = mavlink
HB = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


@pytest.mark.parametrize("text, match", [
    ("udpout:127.0.0.1", "HOST:PORT"),
    ("udpout:127.0.0.1:abc", "not a number"),
    ("tcp:127.0.0.1:0", "outside 1..65535"),
    ("carrier-pigeon", "cannot understand"),
    ("/dev/ttyUSB0,fast", "baud rate"),
])
def test_malformed_connection_strings_are_explained(text, match):
    with pytest.raises(LinkConfigError, match=match):
        open_link(text, 1)


def test_missing_serial_device_is_a_clear_error():
    with pytest.raises(LinkOpenError, match="cannot open serial port /dev/skyloop-none"):
        open_link("/dev/skyloop-none,57600", 1)


def test_busy_udp_port_is_a_clear_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        # the holder did not set SO_REUSEADDR, so the port cannot be shared
        with pytest.raises(LinkOpenError, match="cannot listen"):
            open_link(f"udpin:127.0.0.1:{port}", 1)


def test_udpin_without_host_listens_on_loopback_only():
    link = open_link("udpin::0", 1)
    try:
        assert isinstance(link, UdpInLink) and link.local_address[0] == "127.0.0.1"
    finally:
        link.close()


def test_udpout_and_udpin_exchange_messages():
    server = open_link("udpin:127.0.0.1:0", 255)
    client = open_link(f"udpout:127.0.0.1:{server.local_address[1]}", 1)
    try:
        assert isinstance(client, UdpOutLink) and client.local_address[0] == "127.0.0.1"
        client.send(HB, 0.0)
        got = wait_for(lambda: server.receive(0.0), what="heartbeat at udpin")
        assert got[0].get_srcSystem() == 1 and got[0].get_msgbuf()[0] == 253  # MAVLink 2
        server.send(HB, 0.0)  # answered to the peer it heard
        assert wait_for(lambda: client.receive(0.0), what="reply at udpout")[0].get_srcSystem() == 255
        assert client.stats.tx_packets == 1 and server.stats.rx_packets == 1
    finally:
        server.close()
        client.close()


def test_udpin_with_no_peer_counts_a_send_error():
    link = open_link("udpin:127.0.0.1:0", 1)
    try:
        link.send(HB, 0.0)
        assert link.stats.tx_errors == 1
    finally:
        link.close()


def test_sequence_numbers_increase_per_link():
    link = MemoryLink()
    for _ in range(3):
        link.send(HB, 0.0)
    assert [m.get_seq() for m in link.sent] == [0, 1, 2]


def test_tcp_server_serves_several_clients_and_client_reconnects():
    server = TcpServerLink("tcpin", "127.0.0.1", 0, 1)
    port = server.local_address[1]
    a = TcpClientLink("tcp", "127.0.0.1", port, 200, retry_interval=0.0)
    b = TcpClientLink("tcp", "127.0.0.1", port, 201, retry_interval=0.0)
    try:
        def connected():
            a.receive(0.0), b.receive(0.0), server.receive(0.0)
            return a.connected and b.connected and server.client_count == 2
        wait_for(connected, what="two TCP clients")
        server.send(HB, 0.0)
        assert wait_for(lambda: a.receive(0.0)) and wait_for(lambda: b.receive(0.0))
        a.send(HB, 0.0)
        b.send(HB, 0.0)
        seen = []
        wait_for(lambda: seen.extend(server.receive(0.0)) or len(seen) == 2, what="both clients' heartbeats")
        assert sorted(m.get_srcSystem() for m in seen) == [200, 201]
        a.close()
        wait_for(lambda: server.receive(0.0) == [] and server.client_count == 1, what="drop of closed client")
    finally:
        for link in (server, a, b):
            link.close()


def test_tcp_client_without_server_does_not_block_or_raise():
    port = free_udp_port()  # most likely nothing listens on TCP there either
    link = TcpClientLink("tcp", "127.0.0.1", port, 1, retry_interval=0.0)
    try:
        for _ in range(5):
            assert link.receive(0.0) == []
            link.send(HB, 0.0)
        assert not link.connected and link.stats.tx_errors == 5
    finally:
        link.close()


def test_garbage_and_corrupt_frames_are_counted_not_raised():
    link = MemoryLink()
    good = packet(HB)
    corrupt = bytearray(good)
    corrupt[12] ^= 0xFF  # payload byte: CRC no longer matches
    link.inject(os.urandom(300).replace(b"\xfd", b"\x00").replace(b"\xfe", b"\x00"))
    link.inject(bytes(corrupt))
    link.inject(good[:7])  # truncated datagram
    link.inject(b"\xfd\xff\x00" + b"\x00" * 20)  # a header promising 255 bytes
    link.inject(good)
    messages = link.receive(0.0)
    assert [m.get_type() for m in messages] == ["HEARTBEAT"]
    assert link.stats.rx_bad >= 4 and link.stats.rx_packets == 1


def test_stream_links_reassemble_frames_split_across_reads():
    link = MemoryLink(datagram=False)
    data = packet(HB) * 2
    link.inject(data[:5])
    assert link.receive(0.0) == []
    link.inject(data[5:])
    assert [m.get_type() for m in link.receive(0.0)] == ["HEARTBEAT"] * 2


def test_mavlink1_frames_are_accepted():
    link = MemoryLink()
    link.inject(HB.pack(M.MAVLink(None, 255, 190), force_mavlink1=True))
    assert [m.get_type() for m in link.receive(0.0)] == ["HEARTBEAT"]


def test_unknown_message_ids_are_counted_separately():
    link = MemoryLink()
    frame = bytearray(packet(HB))
    frame[7:10] = (60000).to_bytes(3, "little")  # an id no dialect has; CRC is not checked for it
    link.inject(bytes(frame))
    assert link.receive(0.0) == [] and link.stats.rx_unknown == 1
