"""Log list/download/CRC operations stepped one message at a time with a fake clock.

The vehicle here is a small in-test model of the log protocol: it streams a range in
90-byte LOG_DATA, ending a range that reaches the end of the log with a short packet,
and either queues further ranges of the same log (skyloop's autopilot) or lets each
request replace the last (ArduPilot). Loss is drawn per message from a seeded
generator in both directions.
"""

import random
import struct
import zlib
from collections import deque

import pytest

from gcs.errors import OperationTimeout
from gcs.link.codec import mavlink
from gcs.services.channel import RttEstimator
from gcs.services.log_files import (LOG_DATA_LEN, STALL_SECONDS, LogClient, LogCrcOp, LogDownload, LogDownloadOp, LogEntry,
                                    LogListOp, log_file_name, missing_ranges)

pytestmark = pytest.mark.timeout(60)

FTP = struct.Struct("<HBBBBBBI")


class ModelVehicle:
    """Serves `logs` (id → bytes) at `rate` LOG_DATA per second."""

    def __init__(self, logs, rate=2000.0, queue=True):
        self.logs = logs
        self.rate = rate
        self.queue = queue
        self.ranges = deque()
        self.log_id = None
        self.inbox = []
        self.outbox = []
        self.served_bytes = 0
        self._tokens = 0.0

    def receive(self, msg):
        self.inbox.append(msg)

    def step(self, dt):
        for msg in self.inbox:
            kind = msg.get_type()
            if kind == "LOG_REQUEST_DATA":
                blob = self.logs.get(msg.id)
                if blob is None or msg.ofs >= len(blob):
                    self.outbox.append(mavlink.MAVLink_log_data_message(msg.id, msg.ofs, 0, [0] * 90))
                    continue
                end = min(len(blob), msg.ofs + msg.count)
                rng = [msg.ofs, end, end >= len(blob)]
                if self.queue and self.ranges and self.log_id == msg.id:
                    self.ranges.append(rng)
                else:
                    self.log_id, self.ranges = msg.id, deque([rng])
            elif kind == "LOG_REQUEST_END":
                self.ranges.clear()
            elif kind == "LOG_REQUEST_LIST":
                ids = sorted(self.logs)
                chosen = [i for i in ids if msg.start <= i <= (ids[-1] if msg.end == 0xFFFF else msg.end)]
                if not ids:
                    self.outbox.append(mavlink.MAVLink_log_entry_message(0, 0, 0, 0, 0))
                for i in chosen:
                    self.outbox.append(mavlink.MAVLink_log_entry_message(i, len(ids), ids[-1], 1700000000,
                                                                         len(self.logs[i])))
        self.inbox = []
        self._tokens += self.rate * dt
        while self._tokens >= 1 and self.ranges:
            self._tokens -= 1
            rng = self.ranges[0]
            blob = self.logs[self.log_id]
            data = blob[rng[0]:min(rng[1], rng[0] + LOG_DATA_LEN)]
            self.outbox.append(mavlink.MAVLink_log_data_message(
                self.log_id, rng[0], len(data), list(data) + [0] * (LOG_DATA_LEN - len(data))))
            self.served_bytes += len(data)
            rng[0] += len(data)
            if rng[0] >= rng[1] and (not rng[2] or len(data) < LOG_DATA_LEN):
                self.ranges.popleft()
        if not self.ranges:
            self._tokens = 0.0
        out, self.outbox = self.outbox, []
        return out


def drive(make_op, vehicle, loss=0.0, seed=0, dt=0.005, latency=0.01, max_time=600.0):
    """Run an operation against `vehicle` on a fake clock; returns (op, elapsed)."""
    rng = random.Random(seed)
    up, down = [], []  # (arrival time, message)
    now = [0.0]

    def send(msg):
        if rng.random() >= loss:
            up.append((now[0] + latency, msg))

    op = make_op(send)
    op.start(now[0])
    while not op.done and now[0] < max_time:
        now[0] += dt
        for item in [u for u in up if u[0] <= now[0]]:
            up.remove(item)
            vehicle.receive(item[1])
        for msg in vehicle.step(dt):
            if rng.random() >= loss:
                down.append((now[0] + latency, msg))
        for item in [d for d in down if d[0] <= now[0]]:
            down.remove(item)
            op.handle_message(item[1], now[0])
            if op.done:
                break
        if not op.done and op.deadline is not None and now[0] >= op.deadline:
            op.handle_timeout(now[0])
    assert op.done, "operation did not finish"
    return op, now[0]


def _blob(size, seed=1):
    r = random.Random(seed)
    return bytes(r.randrange(256) for _ in range(size))


@pytest.mark.parametrize("size", [0, 1, 90, 1000, 90 * 333])
def test_lossless_download_is_one_request_and_exact(size):
    blob = _blob(size)
    vehicle = ModelVehicle({1: blob})
    op, elapsed = drive(lambda send: LogDownloadOp(send, (1, 1), RttEstimator(), LogEntry(1, size, 0)), vehicle)
    assert op.error is None and op.result == blob
    assert op.requests == (1 if size else 0) and op.rounds == 0 and op.conflicts == 0


@pytest.mark.parametrize("queue", [True, False], ids=["queueing vehicle", "ardupilot-like vehicle"])
def test_download_through_30_percent_loss_is_byte_identical(queue):
    blob = _blob(200_000, seed=4)
    vehicle = ModelVehicle({3: blob}, rate=2000.0, queue=queue)
    op, elapsed = drive(lambda send: LogDownloadOp(send, (1, 1), RttEstimator(), LogEntry(3, len(blob), 0)),
                        vehicle, loss=0.3, seed=7)
    assert op.error is None, op.error
    assert op.result == blob and zlib.crc32(op.result) == zlib.crc32(blob)
    assert op.conflicts == 0
    lossless = len(blob) / (2000.0 * LOG_DATA_LEN)
    print(f"\n30 % loss ({'queued' if queue else 'one range at a time'}): {elapsed:.1f} s vs {lossless:.1f} s "
          f"lossless, {op.rounds} rounds, {op.requests} requests, vehicle sent "
          f"{vehicle.served_bytes / len(blob):.2f}x the log")
    assert op.rounds >= 1


def test_missing_ranges_and_merging():
    mask = bytearray(b"\x01" * 100)
    for lo, hi in ((0, 5), (10, 12), (13, 14), (50, 60), (99, 100)):
        mask[lo:hi] = bytes(hi - lo)
    assert missing_ranges(mask) == [(0, 5), (10, 12), (13, 14), (50, 60), (99, 100)]
    # the closest gaps are joined first (one received byte between 12 and 13)
    assert missing_ranges(mask, 4) == [(0, 5), (10, 14), (50, 60), (99, 100)]
    assert missing_ranges(mask, 1) == [(0, 100)]
    assert missing_ranges(bytearray(b"\x01" * 10)) == []


def test_silent_vehicle_times_out_after_the_retries():
    vehicle = ModelVehicle({})
    vehicle.step = lambda dt: []
    op, elapsed = drive(lambda send: LogDownloadOp(send, (1, 1), RttEstimator(), LogEntry(1, 1000, 0),
                                                   retries=3), vehicle, max_time=120.0)
    assert isinstance(op.error, OperationTimeout) and "1000 of 1000 bytes still missing" in str(op.error)
    # short rounds alone do not end it: a vehicle busy for a moment is given STALL_SECONDS
    assert STALL_SECONDS <= elapsed < STALL_SECONDS + 3.0


def test_list_repairs_lost_entries():
    logs = {i: _blob(100 * i) for i in range(1, 8)}
    op, _ = drive(lambda send: LogListOp(send, (1, 1), RttEstimator(), retries=20), ModelVehicle(logs),
                  loss=0.3, seed=3)
    assert op.error is None
    assert [(e.id, e.size) for e in op.result] == [(i, 100 * i) for i in range(1, 8)]


def test_list_of_no_logs_is_empty():
    op, _ = drive(lambda send: LogListOp(send, (1, 1), RttEstimator()), ModelVehicle({}))
    assert op.result == []


class FtpVehicle:
    def __init__(self, crc=None):
        self.crc = crc
        self.inbox = []
        self.paths = []

    def receive(self, msg):
        self.inbox.append(msg)

    def step(self, dt):
        out = []
        for msg in self.inbox:
            payload = bytes(msg.payload)
            seq, session, opcode, size, _, _, _, offset = FTP.unpack(payload[:12])
            self.paths.append((payload[12:12 + size].decode(), offset))
            if self.crc is None:
                reply = FTP.pack(seq + 1, session, 129, 1, opcode, 0, 0, 0) + bytes([10])
            else:
                reply = FTP.pack(seq + 1, session, 128, 4, opcode, 0, 0, 0) + struct.pack("<I", self.crc)
            out.append(mavlink.MAVLink_file_transfer_protocol_message(0, 255, 190,
                                                                      list(reply + bytes(251 - len(reply)))))
        self.inbox = []
        return out


def test_crc_request_names_the_log_and_length_and_reads_the_ack():
    vehicle = FtpVehicle(crc=0xDEADBEEF)
    op, _ = drive(lambda send: LogCrcOp(send, (1, 1), RttEstimator(), 12, 5000, seq=8), vehicle)
    assert op.result == 0xDEADBEEF
    assert vehicle.paths == [("@LOGS/00000012.BIN", 5000)]


def test_crc_nak_or_silence_gives_none():
    op, _ = drive(lambda send: LogCrcOp(send, (1, 1), RttEstimator(), 1, 10), FtpVehicle(crc=None))
    assert op.result is None
    silent = FtpVehicle()
    silent.step = lambda dt: []
    op, _ = drive(lambda send: LogCrcOp(send, (1, 1), RttEstimator(), 1, 10, retries=2), silent)
    assert op.result is None


def test_save_names_the_file_in_a_directory_or_uses_the_path(tmp_path, monkeypatch):
    dl = LogDownload(3, 4, b"abcd", zlib.crc32(b"abcd"), None, None, 1, 0, 0, 0.1)
    assert LogClient.save(dl, tmp_path, system_id=2) == (tmp_path / "sysid2-log0003.bin").resolve()
    assert LogClient.save(dl, tmp_path / "x.bin").read_bytes() == b"abcd"
    assert LogClient.save(dl, tmp_path / "newdir").name == log_file_name(1, 3)
    monkeypatch.chdir(tmp_path)
    assert LogClient.save(dl).parent == tmp_path.resolve()
