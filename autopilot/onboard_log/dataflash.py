"""ArduPilot DataFlash (``.bin``) records: formats, units, multipliers, and the writer.

Every record is ``0xA3 0x95 <msgid>`` followed by the fields packed little-endian
without padding. FMT (id 128, ``BBnNZ``: Type, Length, Name, Format, Columns)
defines each message; UNIT and MULT map one-character ids to unit names and
multipliers; FMTU gives each message's unit and multiplier ids, one per field.
Format characters are ArduPilot's (``libraries/AP_Logger/LogStructure.h``): ``b B h
H i I f d q Q`` as in C, ``n N Z`` char[4]/[16]/[64], ``c C e E`` int16/uint16/int32/
uint32 holding hundredths, ``L`` int32 degrees·1e7, ``M`` uint8 flight mode. The
writer packs raw values: a ``c`` field is given in hundredths, an ``L`` field in
1e-7 degrees. Plain :mod:`struct` packing, no I/O beyond the stream it is given.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import BinaryIO, Iterable, Sequence

__all__ = [
    "HEAD", "FORMAT_CHARS", "LOG_UNITS", "LOG_MULTIPLIERS", "LogFormat", "FMT", "UNIT", "FMTU",
    "MULT", "DataFlashWriter",
]

HEAD = b"\xa3\x95"
FORMAT_CHARS = {
    "b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d",
    "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "L": "i",
    "M": "B", "q": "q", "Q": "Q",
}

# ArduPilot's log_Units and log_Multipliers (LogStructure.h).
LOG_UNITS = (
    ("-", ""), ("?", "UNKNOWN"), ("A", "A"), ("a", "Ah"), ("d", "deg"), ("b", "B"),
    ("k", "deg/s"), ("D", "deglatitude"), ("e", "deg/s/s"), ("E", "rad/s"), ("G", "Gauss"),
    ("h", "degheading"), ("i", "A.s"), ("J", "W.s"), ("l", "l"), ("L", "rad/s/s"), ("m", "m"),
    ("n", "m/s"), ("o", "m/s/s"), ("O", "degC"), ("%", "%"), ("S", "satellites"), ("s", "s"),
    ("q", "rpm"), ("r", "rad"), ("U", "deglongitude"), ("u", "ppm"), ("v", "V"), ("P", "Pa"),
    ("w", "Ohm"), ("W", "Watt"), ("X", "W.h"), ("y", "l/s"), ("Y", "us"), ("z", "Hz"),
    ("#", "instance"),
)
LOG_MULTIPLIERS = (
    ("-", 0.0), ("?", 1.0), ("2", 1e2), ("1", 1e1), ("0", 1e0), ("A", 1e-1), ("B", 1e-2),
    ("C", 1e-3), ("D", 1e-4), ("E", 1e-5), ("F", 1e-6), ("G", 1e-7), ("I", 1e-9),
    ("!", 3.6), ("/", 3600.0),
)


@dataclass(frozen=True)
class LogFormat:
    """One message definition, as an entry of ArduPilot's ``LogStructure``.

    Attributes
    ----------
    type : int
        Message id (0–255; 128 is FMT).
    name : str
        Up to four characters.
    format : str
        Format characters, one per field.
    labels : str
        Comma-separated field names.
    units, multipliers : str
        One UNIT / MULT id per field (``-`` for none).
    """

    type: int
    name: str
    format: str
    labels: str
    units: str
    multipliers: str

    def __post_init__(self):
        columns = self.labels.split(",")
        if not (len(self.format) == len(columns) == len(self.units) == len(self.multipliers)):
            raise ValueError(f"{self.name}: format, labels, units and multipliers differ in length")
        if len(self.name) > 4 or len(self.format) > 16 or len(self.labels) > 64:
            raise ValueError(f"{self.name}: name, format or labels too long for FMT")
        unknown = set(self.format) - set(FORMAT_CHARS)
        if unknown:
            raise ValueError(f"{self.name}: unknown format characters {sorted(unknown)}")

    @property
    def struct(self) -> struct.Struct:
        """The record's packing, header included."""
        return struct.Struct("<2sB" + "".join(FORMAT_CHARS[c] for c in self.format))

    @property
    def length(self) -> int:
        """Record length in bytes, the 3-byte header included (FMT's ``Length``)."""
        return self.struct.size

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self.labels.split(","))


FMT = LogFormat(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns", "-b---", "-----")
UNIT = LogFormat(177, "UNIT", "QbZ", "TimeUS,Id,Label", "s--", "F--")
FMTU = LogFormat(178, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds", "s---", "F---")
MULT = LogFormat(179, "MULT", "Qbd", "TimeUS,Id,Mult", "s--", "F--")


class DataFlashWriter:
    """Writes DataFlash records to a binary stream.

    Parameters
    ----------
    stream : binary file
    formats : sequence of LogFormat
        Every message that will be written (FMT, UNIT, FMTU and MULT are added).

    Examples
    --------
    >>> import io
    >>> from autopilot.onboard_log.dataflash import LogFormat
    >>> MSG = LogFormat(35, "MSG", "QZ", "TimeUS,Message", "s-", "F-")
    >>> buf = io.BytesIO()
    >>> w = DataFlashWriter(buf, [MSG])
    >>> w.write_header(0)
    >>> w.write("MSG", 10, b"hello")
    >>> buf.getvalue()[:3] == b"\\xa3\\x95\\x80"
    True
    """

    def __init__(self, stream: BinaryIO, formats: Sequence[LogFormat]):
        self.stream = stream
        self.formats: dict[str, LogFormat] = {}
        for fmt in (FMT, UNIT, FMTU, MULT, *formats):
            if fmt.name in self.formats:
                raise ValueError(f"message {fmt.name} defined twice")
            if any(f.type == fmt.type for f in self.formats.values()):
                raise ValueError(f"message id {fmt.type} used twice")
            self.formats[fmt.name] = fmt
        self._packers = {name: (f.struct.pack, bytes(HEAD), f.type) for name, f in self.formats.items()}
        self.bytes_written = 0

    def write_header(self, time_us: int) -> None:
        """FMT of every message, then UNIT, MULT and FMTU, in ArduPilot's order."""
        for fmt in self.formats.values():
            self.write("FMT", fmt.type, fmt.length, fmt.name.encode(), fmt.format.encode(),
                       fmt.labels.encode())
        for ident, label in LOG_UNITS:
            self.write("UNIT", time_us, ord(ident), label.encode())
        for ident, mult in LOG_MULTIPLIERS:
            self.write("MULT", time_us, ord(ident), mult)
        for fmt in self.formats.values():
            if fmt.name != "FMT":
                self.write("FMTU", time_us, fmt.type, fmt.units.encode(), fmt.multipliers.encode())

    def write(self, name: str, *values) -> None:
        """Append one record of message ``name`` with raw field ``values``."""
        pack, head, msgid = self._packers[name]
        data = pack(head, msgid, *values)
        self.stream.write(data)
        self.bytes_written += len(data)

    def write_many(self, records: Iterable[tuple]) -> None:
        """Append ``(name, *values)`` records."""
        for name, *values in records:
            self.write(name, *values)
