"""Telemetry logs: written by the GCS, read by pymavlink's mavlogdump, replayed as a link."""

import datetime
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.api import connect
from gcs.errors import FileFormatError
from gcs.files.tlog import TlogWriter, iter_tlog_packets, read_tlog, session_tlog_path
from gcs.link.codec import Encoder
from tests.gcs.conftest import free_udp_port
from tests.gcs.fake_vehicle import FakeVehicle

MAVLOGDUMP = Path(sys.executable).parent / "mavlogdump.py"


def test_gcs_tlog_has_sent_and_received_and_mavlogdump_reads_it(tmp_path, gcs_port):
    with connect(f"udpin:127.0.0.1:{gcs_port}", tlog=tmp_path) as gs:
        with FakeVehicle(("127.0.0.1", gcs_port)) as peer:
            v = gs.vehicle(1, timeout=5)
            v.params.download()
            v.commands.arm()
            path = gs.tlog_path
    assert path.parent == tmp_path
    assert re.fullmatch(r"\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d(_\d+)?\.tlog", path.name), path.name
    records = read_tlog(path)
    ours = [m for _, m in records]
    kinds = {(m.get_srcSystem(), m.get_type()) for m in ours}
    for expected in [(255, "HEARTBEAT"), (255, "PARAM_REQUEST_LIST"), (255, "COMMAND_LONG"),
                     (1, "HEARTBEAT"), (1, "PARAM_VALUE"), (1, "COMMAND_ACK")]:
        assert expected in kinds
    stamps = [t for t, _ in records]
    assert stamps == sorted(stamps)
    # mavlogdump reads the tlog as a tlog (8-byte timestamp before each frame); its JSON
    # output carries each record's timestamp, so the stamps are checked as well as counts.
    out = subprocess.run([sys.executable, str(MAVLOGDUMP), "--format", "json", str(path)],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    dumped = [json.loads(line)["meta"] for line in out.splitlines() if line.startswith("{")]
    assert [d["type"] for d in dumped] == [m.get_type() for m in ours]
    assert [d["timestamp"] for d in dumped] == pytest.approx(stamps, abs=1e-5)


@pytest.mark.timeout(10)
def test_session_file_is_named_by_its_start_time(tmp_path):
    start = datetime.datetime(2026, 12, 14, 9, 5, 7)  # local time, as the names are
    assert session_tlog_path(tmp_path, start) == tmp_path / "2026-12-14_09-05-07.tlog"
    t0 = start.timestamp() + 0.75
    first = TlogWriter(tmp_path, clock=lambda: t0)  # a directory: a session file in it
    again = TlogWriter(tmp_path, clock=lambda: t0 + 0.1)  # the same second: a file of its own
    later = TlogWriter(tmp_path, clock=datetime.datetime(2027, 1, 2, 23, 59, 59).timestamp)
    pkt = Encoder(1, 1).pack(mavlink.MAVLink_heartbeat_message(4, 3, 0, 0, 3, 3))
    for writer in (first, again, later):
        writer.write(pkt)
        writer.close()
    assert [w.path.name for w in (first, again, later)] == [
        "2026-12-14_09-05-07.tlog", "2026-12-14_09-05-07_1.tlog", "2027-01-02_23-59-59.tlog"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [w.path.name for w in (first, again, later)]
    assert [t for t, _ in read_tlog(first.path)] == pytest.approx([t0])


def test_writer_flushes_within_a_second(tmp_path):
    clock = [1000.0]
    writer = TlogWriter(tmp_path / "a.tlog", clock=lambda: clock[0])
    pkt = Encoder(1, 1).pack(mavlink.MAVLink_heartbeat_message(4, 3, 0, 0, 3, 3))
    writer.write(pkt)
    writer.flush()  # what the hub's 0.5 s flush task does
    # readable by another reader without closing: the data is in the OS, a SIGKILL keeps it
    assert len(list(iter_tlog_packets(tmp_path / "a.tlog"))) == 1
    writer.close()


def test_truncated_last_record_is_tolerated_and_garbage_is_named(tmp_path):
    pkt = Encoder(1, 1).pack(mavlink.MAVLink_heartbeat_message(4, 3, 0, 0, 3, 3))
    good = (123).to_bytes(8, "big") + pkt
    (tmp_path / "cut.tlog").write_bytes(good * 3 + good[:15])
    assert len(read_tlog(tmp_path / "cut.tlog")) == 3
    (tmp_path / "bad.tlog").write_bytes(good + (5).to_bytes(8, "big") + b"\x00" * 30)
    with pytest.raises(FileFormatError, match="offset"):
        read_tlog(tmp_path / "bad.tlog")


def test_replay_link_feeds_a_tlog_as_if_live(tmp_path, gcs_port):
    path = tmp_path / "flight.tlog"
    with connect(f"udpin:127.0.0.1:{gcs_port}", tlog=path) as gs:
        with FakeVehicle(("127.0.0.1", gcs_port)) as peer:
            v = gs.vehicle(1, timeout=5)
            v.wait_for(lambda s: s.latitude_deg is not None and s.armed is False, 5)
    with connect(f"tlog:{path}@0", heartbeat_period=None) as replay:
        v = replay.vehicle(1, timeout=5)
        s = v.wait_for(lambda s: s.latitude_deg is not None, 5)
        assert s.mode == "STABILIZE" and abs(s.latitude_deg + 35.36) < 1e-6


def test_sigkill_loses_at_most_about_a_second(tmp_path, gcs_port):
    import os
    import signal
    import time

    script = ("import sys, threading; from gcs.api import connect; "
              f"gs = connect('udpin:127.0.0.1:{gcs_port}', tlog=sys.argv[1]); "
              "print('up', flush=True); threading.Event().wait()")
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.PIPE,
                            text=True, cwd=Path(__file__).resolve().parents[2])
    try:
        assert proc.stdout.readline().strip() == "up"
        with FakeVehicle(("127.0.0.1", gcs_port)) as peer:
            # wait (with a deadline) until the log holds at least 2 s of traffic
            deadline = time.monotonic() + 10
            while True:
                files = list(tmp_path.glob("*.tlog"))
                records = list(iter_tlog_packets(files[0])) if files else []
                if records and records[-1][0] - records[0][0] > 2.0:
                    break
                assert time.monotonic() < deadline, "tlog not growing"
                peer._stop.wait(0.1)
            killed_at = time.time()
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(5)
    finally:
        if proc.poll() is None:
            proc.kill()
    records = list(iter_tlog_packets(files[0]))
    assert killed_at - records[-1][0] < 1.1
