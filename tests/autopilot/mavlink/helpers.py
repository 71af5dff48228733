"""Shared test tools: fake clock, in-memory sender and link, GCS-side message making."""

from __future__ import annotations

import socket
import time
from typing import Callable

from autopilot.mavlink.link import Link
from autopilot.mavlink.wire import mavlink
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

__all__ = ["FakeClock", "Outbox", "MemoryLink", "from_gcs", "packet", "make_store",
           "free_udp_port", "wait_for", "GCS_SYSID", "GCS_COMPID"]

GCS_SYSID, GCS_COMPID = 255, 190


class FakeClock:
    """A clock that moves only when told."""

    def __init__(self, t: float = 100.0):
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


class Outbox(list):
    """An in-memory sender: ``send = outbox.append``."""

    def of(self, kind: str) -> list:
        return [m for m in self if m.get_type() == kind]

    def last(self, kind: str):
        found = self.of(kind)
        assert found, f"no {kind} sent; sent: {[m.get_type() for m in self]}"
        return found[-1]

    def texts(self) -> list[str]:
        return [m.text for m in self.of("STATUSTEXT")]


def _gcs_encoder(sysid: int = GCS_SYSID, compid: int = GCS_COMPID):
    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def packet(msg, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> bytes:
    """Wire bytes of ``msg`` as a ground station would send it (MAVLink 2)."""
    return msg.pack(_gcs_encoder(sysid, compid))


def from_gcs(msg, sysid: int = GCS_SYSID, compid: int = GCS_COMPID):
    """``msg`` as the vehicle receives it: encoded by a GCS and decoded again."""
    return mavlink.MAVLink(None).decode(bytearray(packet(msg, sysid, compid)))


class MemoryLink(Link):
    """A link whose far end is the test: ``inject`` bytes in, read ``sent`` out."""

    def __init__(self, sysid: int = 1, datagram: bool = True):
        super().__init__("memory", sysid, datagram=datagram)
        self.incoming: list[bytes] = []
        self.sent = Outbox()
        self.closed = False
        self._decoder = mavlink.MAVLink(None)

    def inject(self, data: bytes) -> None:
        self.incoming.append(bytes(data))

    def _read_chunks(self, now):
        chunks, self.incoming = self.incoming, []
        return chunks

    def _write_bytes(self, data, now):
        self.sent.append(self._decoder.decode(bytearray(data)))
        return True

    def close(self):
        self.closed = True


def make_store(extra: int = 0) -> ParamStore:
    """A small parameter set with each type, plus ``extra`` REAL32 fillers."""
    group = param_group(
        "TST_",
        ParamSpec("GAIN", 0.5, range=(0.0, 1.0)),
        ParamSpec("MODE", 1, type=ParamType.INT8, values={0: "Off", 1: "On", 2: "Auto"}),
        ParamSpec("COUNT", 10, type=ParamType.INT16, range=(0, 1000)),
        ParamSpec("BIG", 100000, type=ParamType.INT32),
    )
    fillers = param_group("FIL_", *(ParamSpec(f"P{i:03d}", float(i)) for i in range(extra)))
    return ParamStore([group, fillers])


def free_udp_port() -> int:
    """A UDP port nobody uses right now (bind port 0, read it back)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_for(condition: Callable[[], object], timeout: float = 5.0, what: str = "condition"):
    """Poll ``condition`` until it is truthy; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.002)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
