"""Small log files written for the reader tests (reader-side fixtures, not product code).

* DataFlash ``.bin``: `DataFlashWriter` writes FMT/UNIT/MULT/FMTU records and data records
  exactly as ArduPilot's AP_Logger lays them out (``A3 95 id`` + packed little-endian body).
* ULog ``.ulg``: `write_ulog` hand-builds the header, flag-bits, format, add-logged and
  data messages of the ULog spec (pyulog can only write back a ULog it has read, which the
  test uses as a round trip).
* ``.tlog``: pymavlink encodes the messages; each record is the 8-byte big-endian µs time
  stamp plus the packet, written through ``mavutil.mavlogfile(path, write=True)`` (``mavlink_connection`` would open a new path as a serial port).
"""

import struct

from pymavlink import mavutil

__all__ = ["DataFlashWriter", "write_ulog", "write_tlog"]

_STRUCT = {"a": "64s", "b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d",
           "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "L": "i", "M": "b",
           "q": "q", "Q": "Q"}


def _pad(s, n):
    return s.encode()[:n].ljust(n, b"\0")


class DataFlashWriter:
    """Build a DataFlash log in memory; `save` writes it."""

    def __init__(self):
        self.buf = bytearray()
        self.types = {}
        self._next = 130
        self._define(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
        self._define(self._take(), "UNIT", "QbZ", "TimeUS,Id,Label")
        self._define(self._take(), "MULT", "Qbd", "TimeUS,Id,Mult")
        self._define(self._take(), "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds")
        for uid, label in (("s", "s"), ("d", "deg"), ("k", "deg/s"), ("E", "rad/s"), ("z", "Hz"),
                           ("-", ""), ("Y", "us"), ("#", "instance")):
            self.write("UNIT", 0, ord(uid), label)
        for mid, mult in (("-", 0.0), ("0", 1.0), ("F", 1e-6), ("C", 1e-2)):
            self.write("MULT", 0, ord(mid), mult)

    def _take(self):
        self._next += 1
        return self._next

    def _define(self, type_id, name, fmt, columns):
        body = struct.Struct("<" + "".join(_STRUCT[c] for c in fmt))
        self.types[name] = (type_id, fmt, body)
        length = 3 + body.size
        self._record(128, [type_id, length, _pad(name, 4), _pad(fmt, 16), _pad(columns, 64)])

    def define(self, name, fmt, columns, units=None, mults=None):
        """Declare a message type (and its FMTU units/multipliers)."""
        type_id = self._take()
        self._define(type_id, name, fmt, columns)
        if units is not None:
            self.write("FMTU", 0, type_id, units, mults or "0" * len(units))

    def _record(self, type_id, values):
        body = self.types["FMT"][2] if type_id == 128 else next(t[2] for t in self.types.values() if t[0] == type_id)
        self.buf += bytes([0xA3, 0x95, type_id]) + body.pack(*values)

    def write(self, name, *values):
        """Append one record of ``name``."""
        type_id, fmt, body = self.types[name]
        vals = [_pad(v, struct.calcsize(_STRUCT[c])) if isinstance(v, str) else v for v, c in zip(values, fmt)]
        self.buf += bytes([0xA3, 0x95, type_id]) + body.pack(*vals)

    def save(self, path):
        """Write the log to ``path``."""
        with open(path, "wb") as fh:
            fh.write(bytes(self.buf))


def write_ulog(path, topic, fields, rows, start_us=0):
    """A minimal ULog: one topic with float fields, rows of (timestamp_us, *values)."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", start_us))

    def msg(kind, payload):
        out.extend(struct.pack("<HB", len(payload), ord(kind)) + payload)

    msg("B", bytes(8) + bytes(8) + bytes(24))  # flag bits: no compat/incompat flags, no appended data
    fmt = f"{topic}:uint64_t timestamp;" + "".join(f"float {f};" for f in fields)
    msg("F", fmt.encode())
    msg("A", struct.pack("<BH", 0, 0) + topic.encode())
    for row in rows:
        msg("D", struct.pack("<HQ", 0, int(row[0])) + struct.pack("<" + "f" * len(fields), *row[1:]))
    with open(path, "wb") as fh:
        fh.write(bytes(out))


def write_tlog(path, records):
    """``records``: (unix_time_s, encode(mav) -> message) pairs, written as a .tlog."""
    conn = mavutil.mavlogfile(str(path), write=True)
    try:
        for stamp, make in records:
            msg = make(conn.mav)
            buf = msg.pack(conn.mav)
            conn.write(struct.pack(">Q", int(stamp * 1e6) & ~3) + buf)
    finally:
        conn.close()
