"""On-board log files: list, download with progress and repair of losses, integrity check.

The MAVLink log protocol (mavlink.io/en/services/log.html): LOG_REQUEST_LIST →
LOG_ENTRY per log (ids from 1 on ArduPilot); LOG_REQUEST_DATA(id, ofs, count) →
LOG_DATA of up to 90 bytes each; LOG_REQUEST_END; LOG_ERASE.

Download (`LogDownloadOp`): one request for the whole log as LOG_ENTRY sized it,
every LOG_DATA written at its offset, then, each time the stream goes quiet, the
missing byte ranges are asked for again (merged into at most `max_requests`
LOG_REQUEST_DATA per round) until nothing is missing. It fails after `retries`
rounds in a row that brought no new byte.

Integrity, as defined here:

1. size: exactly the LOG_ENTRY size, every byte covered by some LOG_DATA;
2. consistency: bytes received twice (repairs overlap) must agree;
3. checksum: the CRC-32 (IEEE 802.3, zlib's) of the file against the CRC-32 the
   vehicle reports for its first ``size`` bytes through MAVLink FTP's
   CalcFileCRC32 on ``@LOGS/NNNNNNNN.BIN`` (skyloop's autopilot; the FTP header's
   offset field carries the length so a log still being written can be checked).
   A vehicle that NAKs or ignores it leaves `LogDownload.verified` None: the file is
   then checked by 1 and 2 only (each LOG_DATA is itself CRC-16 checked by MAVLink).
"""

import asyncio
import struct
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

from gcs.errors import GcsError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.services.channel import Operation, RetryTimer, run_operation, ServiceClient

__all__ = [
    "LogEntry", "LogDownload", "LogTransferError", "LogNotFound", "LogIntegrityError",
    "LogListOp", "LogDownloadOp", "LogCrcOp", "LogClient", "LOG_DATA_LEN", "log_file_name",
    "missing_ranges", "STALL_SECONDS",
]

LOG_DATA_LEN = 90
_LAST_ID = 0xFFFF
STALL_SECONDS = 5.0  # a log download fails only after this long without a new byte (and its retries)
_FTP_HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst, pad, offset
_FTP_CALC_CRC32, _FTP_ACK, _FTP_NAK = 14, 128, 129
_FTP_PAYLOAD = 251


class LogTransferError(GcsError):
    """A log could not be listed or downloaded."""


class LogNotFound(LogTransferError, KeyError):
    """The vehicle has no log with this id."""

    def __str__(self):
        return str(self.args[0]) if self.args else "log not found"


class LogIntegrityError(LogTransferError):
    """The downloaded bytes disagree with themselves or with the vehicle's CRC-32."""


@dataclass(frozen=True)
class LogEntry:
    """One LOG_ENTRY: ``id``, ``size`` (bytes) and ``time_utc`` (Unix s, 0 if unknown)."""

    id: int
    size: int
    time_utc: int


@dataclass(frozen=True)
class LogDownload:
    """A downloaded log.

    Attributes
    ----------
    log_id, size : int
    data : bytes
    crc32 : int
        CRC-32 of `data`.
    vehicle_crc32 : int or None
        What the vehicle reported (None: it reported none).
    verified : bool or None
        True when the CRCs match; None when the vehicle reported none.
    requests : int
        LOG_REQUEST_DATA messages sent (1 on a loss-free link).
    rounds : int
        Repair rounds.
    conflicts : int
        Bytes received twice with different values (must be 0).
    elapsed : float
        s, first request to last byte.
    """

    log_id: int
    size: int
    data: bytes
    crc32: int
    vehicle_crc32: int | None
    verified: bool | None
    requests: int
    rounds: int
    conflicts: int
    elapsed: float

    @property
    def rate(self):
        """Bytes per second over the transfer."""
        return self.size / self.elapsed if self.elapsed > 0 else float("inf")


def log_file_name(system_id, log_id):
    """The name a download is saved under: ``sysid1-log0003.bin``."""
    return f"sysid{system_id}-log{log_id:04d}.bin"


def missing_ranges(mask, max_ranges=None):
    """Byte ranges ``(start, end)`` where ``mask`` (bytearray of 0/1 per byte) is 0.

    With `max_ranges`, the closest gaps are merged (re-fetching the few received bytes
    between them) until at most that many remain.
    """
    gaps = []
    pos, n = 0, len(mask)
    while pos < n:
        start = mask.find(b"\x00", pos)
        if start < 0:
            break
        end = mask.find(b"\x01", start)
        end = n if end < 0 else end
        gaps.append((start, end))
        pos = end
    if max_ranges is not None and len(gaps) > max_ranges:
        # merge across the smallest received stretches first
        joins = sorted(range(len(gaps) - 1), key=lambda i: gaps[i + 1][0] - gaps[i][1])
        keep = set(joins[len(gaps) - max_ranges:])  # joins not made
        merged = [list(gaps[0])]
        for i in range(1, len(gaps)):
            if (i - 1) in keep:
                merged.append(list(gaps[i]))
            else:
                merged[-1][1] = gaps[i][1]
        gaps = [tuple(g) for g in merged]
    return gaps


class LogListOp(Operation):
    """LOG_REQUEST_LIST until every LOG_ENTRY announced has arrived.

    Missing entries (ArduPilot numbers logs ``last - num + 1 … last``) are asked for
    one id at a time.
    """

    def __init__(self, send, target, rtt, timeout=1.0, retries=5):
        super().__init__()
        self._send, self._target = send, target
        self._timer = RetryTimer(rtt, timeout, retries)
        self.entries = {}
        self.num_logs = None
        self.last_log = None

    def start(self, now):
        self._request(now, 0, _LAST_ID, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() != "LOG_ENTRY":
            return
        self._timer.answered(now)
        self.num_logs, self.last_log = msg.num_logs, msg.last_log_num
        if msg.num_logs == 0:
            self.finish([])
            return
        if msg.id:
            self.entries[msg.id] = LogEntry(msg.id, msg.size, msg.time_utc)
        self._maybe_finish(now)

    def handle_timeout(self, now):
        if self._timer.exhausted:
            self.fail(OperationTimeout(f"log list incomplete after {self._timer.attempts + 1} requests "
                                       f"({len(self.entries)} of {self.num_logs or '?'} entries)"))
            return
        missing = self._missing()
        if missing:
            self._request(now, missing[0], missing[-1], first=False)
        else:
            self._request(now, 0, _LAST_ID, first=False)

    def _missing(self):
        if self.num_logs is None:
            return []
        first = self.last_log - self.num_logs + 1
        return [i for i in range(first, self.last_log + 1) if i not in self.entries]

    def _maybe_finish(self, now):
        if self.num_logs is not None and len(self.entries) >= self.num_logs:
            self.finish([self.entries[i] for i in sorted(self.entries)])
        else:
            self.deadline = now + max(0.2, self._timer.rtt.timeout(self._timer.ceiling))

    def _request(self, now, start, end, first):
        self._send(mavlink.MAVLink_log_request_list_message(*self._target, start, end))
        self.deadline = self._timer.sent(now, first)


class LogDownloadOp(Operation):
    """Download one log of known size, repairing losses.

    Parameters
    ----------
    send, target, rtt
        As every operation.
    entry : LogEntry
    progress : callable, optional
        ``progress(received_bytes, size)`` as bytes arrive.
    quiet : float
        Longest wait without LOG_DATA before a stream counts as finished (or lost), s.
        The wait used is shorter once the link is measured: three times the largest
        recent gap between LOG_DATA, or twice the round-trip time, at least 50 ms.
    retries : int
        Repair rounds in a row without a new byte before giving up.
    max_requests : int
        LOG_REQUEST_DATA per repair round.
    """

    def __init__(self, send, target, rtt, entry, progress=None, quiet=0.25, retries=10,
                 max_requests=256):
        super().__init__()
        self._send, self._target, self._rtt = send, target, rtt
        self.entry = entry
        self.size = entry.size
        self.buffer = bytearray(self.size)
        self.mask = bytearray(self.size)
        self.received = 0
        self.conflicts = 0
        self.requests = 0
        self.rounds = 0
        self._progress = progress
        self._quiet = quiet
        self._retries = retries
        self._max_requests = max_requests
        self._stale_rounds = 0
        self._round_start_bytes = 0
        self._first_sent = None
        self._first_reply = None
        self._last_data = None
        self._max_gap = 0.0
        self.started = self.finished_at = None

    def start(self, now):
        self.started = now
        self._last_progress = now
        if self.size == 0:
            self._complete(now)
            return
        self._request(now, 0, self.size)
        self._first_sent = now
        self.deadline = now + max(self._quiet, self._rtt.timeout(1.0))

    def handle_message(self, msg, now):
        if msg.get_type() != "LOG_DATA" or msg.id != self.entry.id:
            return
        if self._first_reply is None:
            self._first_reply = now
            if self.requests == 1:
                self._rtt.sample(now - self._first_sent)
        if self._last_data is not None:
            # decaying maximum: the stream's longest pauses (the vehicle's loop period)
            self._max_gap = max(now - self._last_data, 0.99 * self._max_gap)
        self._last_data = now
        ofs, count = msg.ofs, min(msg.count, LOG_DATA_LEN)
        if count and ofs < self.size:
            count = min(count, self.size - ofs)
            data = bytes(msg.data[:count])
            seen = self.mask[ofs:ofs + count]
            if seen.count(1):
                old = self.buffer[ofs:ofs + count]
                self.conflicts += sum(1 for a, b, s in zip(old, data, seen) if s and a != b)
            new = count - seen.count(1)
            self.buffer[ofs:ofs + count] = data
            self.mask[ofs:ofs + count] = b"\x01" * count
            if new:
                self.received += new
                self._last_progress = now
                if self._progress is not None:
                    self._progress(self.received, self.size)
        if self.received >= self.size:
            self._complete(now)
            return
        self.deadline = now + self._quiet_time()

    def _quiet_time(self):
        srtt = self._rtt.srtt
        if srtt is None:
            return self._quiet
        return min(self._quiet, max(0.05, 2.0 * srtt, 3.0 * self._max_gap))

    def handle_timeout(self, now):
        gaps = missing_ranges(self.mask, self._max_requests)
        if not gaps:
            self._complete(now)
            return
        if self.received > self._round_start_bytes:
            self._stale_rounds = 0
        else:
            self._stale_rounds += 1
            # rounds can be short (a few round trips); a vehicle busy for a moment must not
            # end the download, so also ask for STALL_SECONDS without a new byte
            if self._stale_rounds > self._retries and now - self._last_progress >= STALL_SECONDS:
                self.fail(OperationTimeout(
                    f"log {self.entry.id}: {self.size - self.received} of {self.size} bytes still "
                    f"missing after {self.rounds} repair rounds ({self._retries} without progress)"))
                return
        self._round_start_bytes = self.received
        self.rounds += 1
        for start, end in gaps:
            self._request(now, start, end - start)
        # the answers need a round trip before the quiet timer can mean anything
        self._last_data = None
        self.deadline = now + max(self._quiet_time(), self._rtt.timeout(1.0))

    def _request(self, now, ofs, count):
        self.requests += 1
        self._send(mavlink.MAVLink_log_request_data_message(*self._target, self.entry.id, ofs, count))

    def _complete(self, now):
        self.finished_at = now
        self._send(mavlink.MAVLink_log_request_end_message(*self._target))
        self.finish(bytes(self.buffer))


class LogCrcOp(Operation):
    """Ask the vehicle for the CRC-32 of a log's first `length` bytes (MAVLink FTP).

    Result: the CRC (int), or None when the vehicle NAKs (no such file, no support).
    """

    def __init__(self, send, target, rtt, log_id, length, timeout=1.0, retries=5, seq=0):
        super().__init__()
        self._send, self._target = send, target
        self._timer = RetryTimer(rtt, timeout, retries)
        self.path = f"@LOGS/{log_id:08d}.BIN".encode()
        self.length = length
        self.seq = seq & 0xFFFF

    def start(self, now):
        self._transmit(now, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() != "FILE_TRANSFER_PROTOCOL":
            return
        payload = bytes(msg.payload)
        if len(payload) < _FTP_HEADER.size:
            return
        seq, _, opcode, size, req_opcode, _, _, _ = _FTP_HEADER.unpack(payload[:_FTP_HEADER.size])
        if req_opcode != _FTP_CALC_CRC32 or seq != (self.seq + 1) & 0xFFFF:
            return
        self._timer.answered(now)
        if opcode == _FTP_ACK and size >= 4:
            self.finish(struct.unpack("<I", payload[_FTP_HEADER.size:_FTP_HEADER.size + 4])[0])
        else:
            self.finish(None)

    def handle_timeout(self, now):
        if self._timer.exhausted:
            self.finish(None)  # a vehicle without MAVLink FTP stays silent
        else:
            self._transmit(now, first=False)

    def _transmit(self, now, first):
        header = _FTP_HEADER.pack(self.seq, 0, _FTP_CALC_CRC32, len(self.path), 0, 0, 0, self.length)
        payload = header + self.path
        payload += bytes(_FTP_PAYLOAD - len(payload))
        self._send(mavlink.MAVLink_file_transfer_protocol_message(0, *self._target, list(payload)))
        self.deadline = self._timer.sent(now, first)


class LogClient(ServiceClient):
    """The log service of one vehicle.

    Parameters
    ----------
    channel : Channel
    """

    def __init__(self, channel):
        super().__init__(channel)
        self._lock = asyncio.Lock()
        self._ftp_seq = 0

    async def list(self, timeout=1.0, retries=10):
        """Every log on the vehicle, by id (`LogEntry` list; empty when there are none).

        One request and its answer both cross the link, so at 30 % loss each try gets
        through about half the time: ten retries, as for parameters, not five."""
        async with self._lock:
            op = LogListOp(self.channel.send, self._target, self.channel.rtt, timeout, retries)
            return await run_operation(op, self.channel)

    async def entry(self, log_id=None):
        """The `LogEntry` of `log_id` (None: the latest log).

        Raises
        ------
        LogNotFound
        """
        entries = await self.list()
        if not entries:
            raise LogNotFound(f"vehicle {self.channel.system_id} has no logs")
        if log_id is None:
            return entries[-1]
        for e in entries:
            if e.id == log_id:
                return e
        raise LogNotFound(f"vehicle {self.channel.system_id} has no log {log_id} "
                          f"(logs {', '.join(str(e.id) for e in entries)})")

    async def download(self, log_id=None, progress=None, verify=True, quiet=0.25, retries=10,
                       max_requests=256):
        """Download a log (None: the latest) and check it.

        Returns
        -------
        LogDownload

        Raises
        ------
        LogNotFound
        LogIntegrityError
            Bytes received twice disagreed, or the vehicle's CRC-32 differs.
        OperationTimeout
            The transfer stopped making progress.
        """
        entry = await self.entry(log_id)
        async with self._lock:
            op = LogDownloadOp(self.channel.send, self._target, self.channel.rtt, entry, progress,
                               quiet, retries, max_requests)
            t0 = time.monotonic()
            data = await run_operation(op, self.channel)
            elapsed = time.monotonic() - t0
        crc = zlib.crc32(data) & 0xFFFFFFFF
        vehicle_crc = await self.vehicle_crc32(entry.id, entry.size) if verify else None
        verified = None if vehicle_crc is None else vehicle_crc == crc
        result = LogDownload(entry.id, entry.size, data, crc, vehicle_crc, verified, op.requests,
                             op.rounds, op.conflicts, elapsed)
        if op.conflicts:
            raise LogIntegrityError(f"log {entry.id}: {op.conflicts} bytes differed between "
                                    "repeated LOG_DATA")
        if verified is False:
            raise LogIntegrityError(f"log {entry.id}: CRC-32 {crc:08x} of the download differs from "
                                    f"the vehicle's {vehicle_crc:08x}")
        return result

    async def vehicle_crc32(self, log_id, length=0, timeout=1.0, retries=10):
        """The vehicle's CRC-32 of the first `length` bytes (0: all) of a log, or None."""
        self._ftp_seq = (self._ftp_seq + 2) & 0xFFFF
        op = LogCrcOp(self.channel.send, self._target, self.channel.rtt, log_id, length, timeout,
                      retries, self._ftp_seq)
        return await run_operation(op, self.channel)

    async def erase(self):
        """LOG_ERASE (no acknowledgement exists: check with `list`)."""
        self.channel.send(mavlink.MAVLink_log_erase_message(*self._target))

    @staticmethod
    def save(download, out=None, system_id=1):
        """Write `download` to `out` (a directory, a file path, or None: the current directory).

        A path that does not exist and has no suffix is taken as a directory to create.

        Returns
        -------
        Path
            The file written.
        """
        target = Path.cwd() if out is None else Path(out)
        if target.is_dir() or (not target.exists() and not target.suffix):
            target.mkdir(parents=True, exist_ok=True)
            target = target / log_file_name(system_id, download.log_id)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".part")
        tmp.write_bytes(download.data)
        tmp.replace(target)
        return target.resolve()
