"""Telemetry logs (.tlog): [8-byte big-endian µs Unix time][raw MAVLink packet]...

`TlogWriter` records every packet sent and received and flushes at least every
`FLUSH_PERIOD` seconds, so a killed process loses at most about that much. The reader
tolerates a record cut short at the end of the file (the normal state after a kill).
"""

import datetime
import os
import struct
import time
from pathlib import Path

from gcs.errors import FileFormatError
from gcs.link.codec import Framer

__all__ = ["TlogWriter", "read_tlog", "iter_tlog_packets", "session_tlog_path", "FLUSH_PERIOD"]

FLUSH_PERIOD = 0.5
_STAMP = struct.Struct(">Q")


def session_tlog_path(directory, now=None):
    """A new file name in `directory` for a session starting now (``YYYY-MM-DD_HH-MM-SS.tlog``)."""
    stamp = (now or datetime.datetime.now()).strftime("%Y-%m-%d_%H-%M-%S")
    directory = Path(directory)
    path = directory / f"{stamp}.tlog"
    n = 1
    while path.exists():
        path = directory / f"{stamp}_{n}.tlog"
        n += 1
    return path


class TlogWriter:
    """Append packets with timestamps to a .tlog.

    Parameters
    ----------
    path : str or Path
        The file, or a directory to create a session-named file in.
    clock : callable
        Wall-clock time source, s since the epoch: the records' timestamps and, for a
        directory, the session file's name (local time).
    """

    def __init__(self, path, clock=time.time):
        path = Path(path)
        if path.is_dir():
            path = session_tlog_path(path, datetime.datetime.fromtimestamp(clock()))
        self.path = path
        self._clock = clock
        self._file = open(path, "ab")
        self._last_flush = time.monotonic()
        self.records = 0

    def write(self, packet):
        """Record one raw packet, stamped now."""
        if self._file is None:
            return
        usec = int(self._clock() * 1e6) & ~3  # pymavlink keeps the low two bits clear
        self._file.write(_STAMP.pack(usec) + bytes(packet))
        self.records += 1
        if time.monotonic() - self._last_flush >= FLUSH_PERIOD:
            self.flush()

    def flush(self):
        """Push buffered records to the operating system."""
        if self._file is not None:
            self._file.flush()
            self._last_flush = time.monotonic()

    def close(self):
        """Flush and close."""
        if self._file is not None:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self._file = None


def iter_tlog_packets(path):
    """Yield ``(unix_time_s, packet_bytes)`` for every record of a .tlog.

    Raises
    ------
    FileFormatError
        If a record does not start with a MAVLink start byte (names the byte offset).
    """
    with open(path, "rb") as f:
        data = f.read()
    pos, n = 0, len(data)
    while pos + 8 < n:
        (usec,) = _STAMP.unpack_from(data, pos)
        start = pos + 8
        marker = data[start]
        if marker == 0xFD:
            if start + 3 > n:
                return
            size = 12 + data[start + 1] + (13 if data[start + 2] & 1 else 0)
        elif marker == 0xFE:
            if start + 2 > n:
                return
            size = 8 + data[start + 1]
        else:
            raise FileFormatError(path, start, "packet",
                                  f"byte 0x{marker:02x} at offset {start} is not a MAVLink start byte")
        if start + size > n:
            return  # the last record was cut short
        yield usec * 1e-6, data[start:start + size]
        pos = start + size


def read_tlog(path):
    """Read a .tlog into ``(unix_time_s, message)`` pairs (CRC-checked messages only)."""
    framer = Framer()
    out = []
    for stamp, packet in iter_tlog_packets(path):
        for msg in framer.feed(packet, datagram=True):
            out.append((stamp, msg))
    return out
