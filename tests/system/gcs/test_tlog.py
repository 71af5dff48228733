"""The ``.tlog`` the ground station writes during a real flight is complete and readable.

* ``gcs mission fly --tlog FILE`` on the real heli: pymavlink's own ``mavlogdump.py``
  (from the venv) reads every record, the same records in the same order (type and
  timestamp each) as `gcs.files.tlog`, no bad data; every message the vehicle sent
  during the session is in it, one for one: the vehicle sends each message on every
  link with the same sequence number, so its messages in the log, as (type, sequence
  number), are exactly an unbroken run of what the monitor link received; and what the
  GCS sent is in it too.
* The same command killed with SIGKILL mid-flight leaves a .tlog that both readers
  parse to the end, whose last record is stamped within 1.5 s of the kill (the writer
  flushes every 0.5 s).
"""

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gcs.files.plan import Plan, write_plan
from gcs.files.tlog import iter_tlog_packets, read_tlog
from tests.system.gcs.support import heli_mission, home_of, run_gcs

MAVLOGDUMP = Path(sys.executable).with_name("mavlogdump.py")


def mavlogdump(path):
    """Every message of a tlog as mavlogdump.py parses it: list of (type, timestamp, source)."""
    result = subprocess.run([sys.executable, str(MAVLOGDUMP), "--format", "json", "--show-source",
                             str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    out = []
    for line in result.stdout.splitlines():
        if line.startswith("{"):
            doc = json.loads(line)
            meta = doc["meta"]
            out.append((meta["type"], meta["timestamp"], meta.get("srcSystem")))
    return out


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_flight_tlog_is_read_by_mavlogdump_with_every_type(autopilot, gcs_port, tmp_path):
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    plan = tmp_path / "small.plan"
    write_plan(plan, Plan(items=heli_mission(home), home=home))
    tlog = tmp_path / "flight.tlog"

    result = run_gcs("mission", "fly", plan, "--connect", f"udpin:127.0.0.1:{gcs_port}",
                     "--sysid", 1, "--tlog", tlog, "--timeout", 90, timeout=110)
    assert result.returncode == 0, result.stderr

    ours = read_tlog(tlog)
    records = list(iter_tlog_packets(tlog))
    assert len(ours) == len(records) > 500
    dumped = mavlogdump(tlog)
    assert "BAD_DATA" not in {t for t, _, _ in dumped}
    assert len(dumped) == len(records)
    assert [t for t, _, _ in dumped] == [m.get_type() for _, m in ours]
    assert [round(ts, 3) for _, ts, _ in dumped] == [round(ts, 3) for ts, _ in ours]

    # every message the vehicle sent while the GCS was logging, one for one
    def vehicle_stream(messages):
        return [(m.get_type(), m.get_seq()) for m in messages
                if (m.get_srcSystem(), m.get_srcComponent()) == (1, 1)]

    logged = vehicle_stream(m for _, m in ours)
    heard = vehicle_stream(ap.monitor.messages())
    starts = [i for i, key in enumerate(heard) if key == logged[0]
              and heard[i:i + len(logged)] == logged]
    assert starts, (f"the vehicle's {len(logged)} messages in the tlog are not an unbroken run of "
                    f"the {len(heard)} the monitor received")
    first = starts[0]
    assert len(logged) > 500 and first + len(logged) < len(heard)  # the vehicle went on sending
    logged_from_vehicle = {t for t, _, src in dumped if src == 1}
    assert logged_from_vehicle == {t for t, _ in logged}
    for kind in ("HEARTBEAT", "GLOBAL_POSITION_INT", "ATTITUDE", "MISSION_REQUEST_INT",
                 "MISSION_ACK", "COMMAND_ACK", "MISSION_CURRENT", "MISSION_ITEM_REACHED",
                 "STATUSTEXT", "HOME_POSITION"):
        assert kind in logged_from_vehicle, kind
    from_gcs = {t for t, _, src in dumped if src == 255}
    assert {"HEARTBEAT", "MISSION_COUNT", "MISSION_ITEM_INT", "COMMAND_LONG"} <= from_gcs
    print(f"{len(records)} records: {len(logged)} from the vehicle (monitor's messages "
          f"{first}..{first + len(logged) - 1} of {len(heard)}), {len(logged_from_vehicle)} vehicle "
          f"types, {len(from_gcs)} GCS types")


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_sigkill_mid_flight_leaves_a_readable_tlog(autopilot, gcs_port, tmp_path):
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    plan = tmp_path / "small.plan"
    write_plan(plan, Plan(items=heli_mission(home), home=home))
    tlog = tmp_path / "killed.tlog"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "mission", "fly", str(plan), "--connect",
         f"udpin:127.0.0.1:{gcs_port}", "--sysid", "1", "--tlog", str(tlog), "--timeout", "90"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    lines = []
    mid_flight = threading.Event()

    def read_stderr():
        for line in proc.stderr:
            lines.append(line)
            if line.startswith("item 2/"):
                mid_flight.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert mid_flight.wait(60), "the flight did not reach item 2:\n" + "".join(lines)
        # flying: armed, in AUTO, between waypoints
        hb = ap.monitor.heartbeat(1)
        assert hb.custom_mode == 3 and hb.base_mode & 128
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        reader.join(5)
        proc.stdout.close()
        proc.stderr.close()

    size = tlog.stat().st_size
    records = list(iter_tlog_packets(tlog))  # a cut-short last record is tolerated
    used = sum(8 + len(p) for _, p in records)
    assert size - used < 8 + 280, "more than one record's worth of bytes unreadable"
    ours = read_tlog(tlog)
    assert len(ours) == len(records) > 100
    dumped = mavlogdump(tlog)
    assert len(dumped) == len(records)
    assert "BAD_DATA" not in {t for t, _, _ in dumped}
    last = ours[-1][0]
    print(f"killed at {killed_at:.3f}, last record {last:.3f} ({killed_at - last:.3f} s before), "
          f"{len(records)} records, {size - used} trailing bytes")
    assert killed_at - 1.5 < last <= killed_at + 0.05
    # the log shows the flight it was cut from: armed, in AUTO
    assert any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1 and m.custom_mode == 3
               and m.base_mode & 128 for _, m in ours)
