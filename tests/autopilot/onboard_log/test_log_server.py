"""The MAVLink log protocol, one message at a time, against a directory of real log files."""

import struct
import zlib

import pytest

from autopilot.mavlink.ftp_server import FtpNakServer, FtpOpcode
from autopilot.mavlink.log_server import LOG_DATA_LEN, LogServer
from autopilot.mavlink.wire import mavlink
from autopilot.onboard_log import LogStore

from tests.autopilot.mavlink.helpers import FakeClock, Outbox, from_gcs

pytestmark = pytest.mark.timeout(60)

HEADER = struct.Struct("<HBBBBBBI")


def make_store(tmp_path, sizes):
    store = LogStore(tmp_path)
    blobs = []
    for i, size in enumerate(sizes):
        log_id, path = store.new_log()
        assert log_id == i + 1
        blob = bytes((7 * k + i) % 251 for k in range(size))
        path.write_bytes(blob)
        blobs.append(blob)
    return store, blobs


def server_for(store, rate=1000.0, busy=False):
    out, clock = Outbox(), FakeClock()
    server = LogServer(store, out.append, clock, lambda sev, text: out.append(("text", sev, text)),
                       busy=lambda: busy, rate=rate)
    return server, out, clock


def request_data(log_id, ofs, count):
    return from_gcs(mavlink.MAVLink_log_request_data_message(1, 1, log_id, ofs, count))


def drain(server, out, clock, steps=1000, dt=0.02):
    for _ in range(steps):
        clock.advance(dt)
        server.update()
        if not server.transferring:
            break
    return [m for m in out if not isinstance(m, tuple) and m.get_type() == "LOG_DATA"]


def test_list_with_no_logs_sends_one_empty_entry(tmp_path):
    server, out, clock = server_for(LogStore(tmp_path))
    server.handle_log_request_list(from_gcs(mavlink.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF)))
    server.update()
    (entry,) = out.of("LOG_ENTRY")
    assert (entry.id, entry.num_logs, entry.last_log_num, entry.size) == (0, 0, 0, 0)


def test_list_gives_every_log_from_id_one_with_its_size(tmp_path):
    store, blobs = make_store(tmp_path, [100, 2000, 31])
    server, out, clock = server_for(store)
    server.handle_log_request_list(from_gcs(mavlink.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF)))
    server.update()
    entries = out.of("LOG_ENTRY")
    assert [(e.id, e.num_logs, e.last_log_num, e.size) for e in entries] == [
        (1, 3, 3, 100), (2, 3, 3, 2000), (3, 3, 3, 31)]
    assert all(e.time_utc > 1_600_000_000 for e in entries)
    out.clear()
    server.handle_log_request_list(from_gcs(mavlink.MAVLink_log_request_list_message(1, 1, 2, 2)))
    server.update()
    assert [e.id for e in out.of("LOG_ENTRY")] == [2]


@pytest.mark.parametrize("size", [1, 89, 90, 91, 900, 12345])
def test_whole_log_streams_in_90_byte_chunks_ending_short(tmp_path, size):
    store, (blob,) = make_store(tmp_path, [size])
    server, out, clock = server_for(store)
    server.handle_log_request_data(request_data(1, 0, 0xFFFFFFFF))
    data = drain(server, out, clock)
    assert [m.ofs for m in data[:-1]] == list(range(0, size - size % LOG_DATA_LEN or size, LOG_DATA_LEN))[
        :len(data) - 1]
    assert b"".join(bytes(m.data[:m.count]) for m in data) == blob
    assert all(m.count == LOG_DATA_LEN for m in data[:-1])
    assert data[-1].count < LOG_DATA_LEN  # the end mark (empty when the size is a multiple of 90)
    assert (data[-1].count == 0) == (size % LOG_DATA_LEN == 0)


def test_bounded_request_sends_exactly_the_range(tmp_path):
    store, (blob,) = make_store(tmp_path, [1000])
    server, out, clock = server_for(store)
    server.handle_log_request_data(request_data(1, 90, 180))
    data = drain(server, out, clock)
    assert [(m.ofs, m.count) for m in data] == [(90, 90), (180, 90)]
    assert bytes(data[0].data) == blob[90:180]


def test_sending_is_paced_at_the_rate(tmp_path):
    store, _ = make_store(tmp_path, [90 * 1000])
    server, out, clock = server_for(store, rate=200.0)
    server.handle_log_request_data(request_data(1, 0, 0xFFFFFFFF))
    server.update()
    for _ in range(50):
        clock.advance(0.02)
        server.update()
    assert len(out.of("LOG_DATA")) == pytest.approx(200.0, abs=2)  # 1 s of the clock


def test_gap_requests_queue_behind_the_stream_and_other_logs_replace(tmp_path):
    store, (a, b) = make_store(tmp_path, [9000, 900])
    server, out, clock = server_for(store, rate=100.0)
    server.handle_log_request_data(request_data(1, 0, 0xFFFFFFFF))
    clock.advance(0.05)
    server.update()
    server.handle_log_request_data(request_data(1, 450, 90))   # a repair: queued
    server.handle_log_request_data(request_data(1, 450, 90))   # the same again: not twice
    data = drain(server, out, clock)
    ofs = [m.ofs for m in data]
    assert ofs.count(450) == 2 and ofs[-1] == 450
    out.clear()
    server.handle_log_request_data(request_data(1, 0, 0xFFFFFFFF))
    clock.advance(0.05)
    server.update()
    server.handle_log_request_data(request_data(2, 0, 0xFFFFFFFF))  # another log: replaces
    data = drain(server, out, clock)
    assert {m.id for m in data[-10:]} == {2}
    assert b"".join(bytes(m.data[:m.count]) for m in data if m.id == 2) == b


def test_request_end_stops_and_unknown_log_gets_an_empty_answer(tmp_path):
    store, _ = make_store(tmp_path, [9000])
    server, out, clock = server_for(store, rate=100.0)
    server.handle_log_request_data(request_data(1, 0, 0xFFFFFFFF))
    clock.advance(0.05)
    server.update()
    server.handle_log_request_end(from_gcs(mavlink.MAVLink_log_request_end_message(1, 1)))
    sent = len(out.of("LOG_DATA"))
    clock.advance(1.0)
    server.update()
    assert len(out.of("LOG_DATA")) == sent and not server.transferring
    server.handle_log_request_data(request_data(7, 0, 100))
    assert (out.last("LOG_DATA").id, out.last("LOG_DATA").count) == (7, 0)
    server.handle_log_request_data(request_data(1, 9000, 100))
    assert (out.last("LOG_DATA").ofs, out.last("LOG_DATA").count) == (9000, 0)


def test_erase_refused_while_logging_then_done(tmp_path):
    store, _ = make_store(tmp_path, [100, 100])
    server, out, clock = server_for(store, busy=True)
    server.handle_log_erase(from_gcs(mavlink.MAVLink_log_erase_message(1, 1)))
    assert len(store.logs()) == 2 and "refused" in out[-1][2]
    server._busy = lambda: False
    server.handle_log_erase(from_gcs(mavlink.MAVLink_log_erase_message(1, 1)))
    assert store.logs() == [] and out[-1][2] == "Erased 2 logs"
    assert store.new_log()[0] == 1  # numbering restarts after an erase


def _crc_request(path, length=0, seq=4):
    payload = HEADER.pack(seq, 0, FtpOpcode.CALC_FILE_CRC32, len(path), 0, 0, 0, length) + path
    payload += bytes(251 - len(payload))
    return from_gcs(mavlink.MAVLink_file_transfer_protocol_message(0, 1, 1, list(payload)), 255, 0)


def test_ftp_reports_the_crc32_of_a_log_or_its_first_bytes(tmp_path):
    store, (blob,) = make_store(tmp_path, [5000])
    out = Outbox()

    def crc(path, length):
        name = path.rsplit("/", 1)[-1]
        info = store.info(int(name[:8])) if name[:8].isdigit() else None
        return None if info is None else store.crc32(info.id, length or None)

    ftp = FtpNakServer(out.append, crc32=crc)
    ftp.handle_file_transfer_protocol(_crc_request(b"@LOGS/00000001.BIN"))
    reply = bytes(out.last("FILE_TRANSFER_PROTOCOL").payload)
    seq, _, opcode, size, req_opcode, *_ = HEADER.unpack(reply[:12])
    assert (seq, opcode, size, req_opcode) == (5, FtpOpcode.ACK, 4, FtpOpcode.CALC_FILE_CRC32)
    assert struct.unpack("<I", reply[12:16])[0] == zlib.crc32(blob)
    ftp.handle_file_transfer_protocol(_crc_request(b"@LOGS/00000001.BIN", length=1234))
    assert struct.unpack("<I", bytes(out.last("FILE_TRANSFER_PROTOCOL").payload)[12:16])[0] == \
        zlib.crc32(blob[:1234])
    ftp.handle_file_transfer_protocol(_crc_request(b"@LOGS/00000009.BIN"))
    assert HEADER.unpack(bytes(out.last("FILE_TRANSFER_PROTOCOL").payload)[:12])[2] == FtpOpcode.NAK
