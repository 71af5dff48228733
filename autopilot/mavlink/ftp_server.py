"""MAVLink FTP, refused politely: every request gets an immediate NAK.

This vehicle has no file system to offer. Answering at once (rather than staying
silent) lets MAVProxy fall back to PARAM_REQUEST_LIST without waiting for its FTP
timeout. The reply follows the FTP payload header (mavlink.io/en/services/ftp):
``seq`` = request seq + 1, the request's ``session``, opcode 129 (NAK),
``req_opcode`` = the request's opcode, ``size`` 1 and the error code in data[0].
ResetSessions is ACKed (there is nothing to reset, so it succeeds), which is what
pymavlink's MAVFTP sends first. AUTOPILOT_VERSION does not advertise FTP.

One read-only service is offered: CalcFileCRC32 on an on-board log
(``@LOGS/00000001.BIN``, also ``/APM/LOGS/...`` or ``logs/...``) answers ACK with the
CRC-32 (IEEE, as zlib) in data[0:4], little-endian. A non-zero header ``offset``
asks for the CRC of the first ``offset`` bytes only (a skyloop extension, so a log
that is still growing can be checked against a download of its first bytes).
"""

from __future__ import annotations

import struct
from enum import IntEnum

from autopilot.mavlink.wire import Message, Sender, mavlink

__all__ = ["FtpOpcode", "FtpError", "FtpNakServer", "parse_header", "build_reply"]

_HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst_complete, pad, offset
_PAYLOAD_LEN = 251


class FtpOpcode(IntEnum):
    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class FtpError(IntEnum):
    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


_O = FtpOpcode
# The error that describes "no file system" best for each request.
_ERRORS = {
    _O.LIST_DIRECTORY: FtpError.FILE_NOT_FOUND, _O.OPEN_FILE_RO: FtpError.FILE_NOT_FOUND,
    _O.REMOVE_FILE: FtpError.FILE_NOT_FOUND, _O.REMOVE_DIRECTORY: FtpError.FILE_NOT_FOUND,
    _O.TRUNCATE_FILE: FtpError.FILE_NOT_FOUND, _O.RENAME: FtpError.FILE_NOT_FOUND,
    _O.CALC_FILE_CRC32: FtpError.FILE_NOT_FOUND, _O.READ_FILE: FtpError.INVALID_SESSION,
    _O.BURST_READ_FILE: FtpError.INVALID_SESSION, _O.WRITE_FILE: FtpError.INVALID_SESSION,
    _O.TERMINATE_SESSION: FtpError.INVALID_SESSION, _O.CREATE_FILE: FtpError.FILE_PROTECTED,
    _O.OPEN_FILE_WO: FtpError.FILE_PROTECTED, _O.CREATE_DIRECTORY: FtpError.FILE_PROTECTED,
}


def parse_header(payload) -> tuple[int, int, int]:
    """``(seq, session, opcode)`` of an FTP request payload."""
    seq, session, opcode, *_ = _HEADER.unpack(bytes(payload[:_HEADER.size]))
    return seq, session, opcode


def build_reply(request: Message, opcode: int, error: int | None, data: bytes = b"") -> Message:
    """FILE_TRANSFER_PROTOCOL answering ``request`` with ACK (error None, ``data``) or NAK(error)."""
    seq, session, req_opcode = parse_header(request.payload)
    data = data if error is None else bytes([error])
    header = _HEADER.pack((seq + 1) & 0xFFFF, session, opcode, len(data), req_opcode, 0, 0, 0)
    payload = list(header + data) + [0] * (_PAYLOAD_LEN - _HEADER.size - len(data))
    return mavlink.MAVLink_file_transfer_protocol_message(
        0, request.get_srcSystem(), request.get_srcComponent(), payload)


class FtpNakServer:
    """Answers FILE_TRANSFER_PROTOCOL requests: ACK ResetSessions, NAK everything else.

    Parameters
    ----------
    send : callable(message)
    crc32 : callable(path, length) -> int or None, optional
        CRC-32 of the file at ``path`` (first ``length`` bytes, 0 = all), None when
        there is no such file; enables CalcFileCRC32.
    """

    def __init__(self, send: Sender, crc32=None):
        self._send = send
        self._crc32 = crc32

    def handle_file_transfer_protocol(self, msg: Message) -> None:
        if len(msg.payload) < _HEADER.size:
            return  # not an FTP header at all
        _, _, opcode = parse_header(msg.payload)
        if opcode in (FtpOpcode.ACK, FtpOpcode.NAK):
            return  # a reply, not a request: never answer those
        if opcode == FtpOpcode.RESET_SESSIONS:
            self._send(build_reply(msg, FtpOpcode.ACK, None))
            return
        if opcode == FtpOpcode.CALC_FILE_CRC32 and self._crc32 is not None:
            payload = bytes(msg.payload)
            _, _, _, size, _, _, _, offset = _HEADER.unpack(payload[:_HEADER.size])
            path = payload[_HEADER.size:_HEADER.size + size].split(b"\0")[0].decode("utf-8", "replace")
            crc = self._crc32(path, offset)
            if crc is not None:
                self._send(build_reply(msg, FtpOpcode.ACK, None, struct.pack("<I", crc & 0xFFFFFFFF)))
                return
        error = _ERRORS.get(opcode, FtpError.UNKNOWN_COMMAND)
        self._send(build_reply(msg, FtpOpcode.NAK, int(error)))
