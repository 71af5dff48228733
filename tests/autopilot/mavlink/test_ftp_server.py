"""FTP is NAKed at once, in the payload format MAVProxy/pymavlink's MAVFTP parse."""

import struct

import pytest

from autopilot.mavlink.ftp_server import FtpError, FtpNakServer, FtpOpcode
from autopilot.mavlink.wire import mavlink

from .helpers import Outbox, from_gcs

pytestmark = pytest.mark.timeout(120)

HEADER = struct.Struct("<HBBBBBBI")


def request(seq, session, opcode, data=b""):
    payload = HEADER.pack(seq, session, opcode, len(data), 0, 0, 0, 0) + data
    payload += bytes(251 - len(payload))
    return from_gcs(mavlink.MAVLink_file_transfer_protocol_message(0, 1, 1, list(payload)), 255, 0)


def reply(out):
    msg = out.last("FILE_TRANSFER_PROTOCOL")
    seq, session, opcode, size, req_opcode, burst, _, offset = HEADER.unpack(bytes(msg.payload[:12]))
    return msg, seq, session, opcode, size, req_opcode, bytes(msg.payload[12:12 + size])


def test_open_file_is_nacked_file_not_found():
    out = Outbox()
    FtpNakServer(out.append).handle_file_transfer_protocol(
        request(41, 0, FtpOpcode.OPEN_FILE_RO, b"@PARAM/param.pck?withdefaults=1"))
    msg, seq, session, opcode, size, req_opcode, data = reply(out)
    assert (msg.target_system, msg.target_component, msg.target_network) == (255, 0, 0)
    assert (seq, session, opcode, size, req_opcode) == (42, 0, FtpOpcode.NAK, 1, FtpOpcode.OPEN_FILE_RO)
    assert data == bytes([FtpError.FILE_NOT_FOUND])


def test_reset_sessions_is_acked_and_others_nacked():
    out = Outbox()
    server = FtpNakServer(out.append)
    server.handle_file_transfer_protocol(request(0, 0, FtpOpcode.RESET_SESSIONS))
    assert reply(out)[3] == FtpOpcode.ACK and reply(out)[4] == 0
    server.handle_file_transfer_protocol(request(1, 3, FtpOpcode.BURST_READ_FILE))
    _, seq, session, opcode, _, _, data = reply(out)
    assert (seq, session, opcode, data) == (2, 3, FtpOpcode.NAK, bytes([FtpError.INVALID_SESSION]))
    server.handle_file_transfer_protocol(request(65535, 0, 99))
    _, seq, _, _, _, _, data = reply(out)
    assert seq == 0 and data == bytes([FtpError.UNKNOWN_COMMAND])


def test_replies_are_never_answered():
    out = Outbox()
    FtpNakServer(out.append).handle_file_transfer_protocol(request(5, 0, FtpOpcode.NAK))
    assert out == []
