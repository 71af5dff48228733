"""Crash safety: SIGKILL the autopilot and the ground station while they write, 50 times each.

Autopilot: started with ``--log-dir`` and ``--params``, force-armed (the DataFlash log
opens), then flooded with PARAM_SET (every accepted set rewrites the ``.param`` file)
and killed with SIGKILL at a random moment 1–2.5 s later. Afterwards the parameter file
must parse and hold every parameter with the old or the new value, and the ``.bin`` log
must read (our reader; pymavlink's DFReader too) up to within one second of the last
time the vehicle reported before the kill.

Ground station: a process running `gcs.api.connect(..., tlog=...)` receives 50 Hz of
telemetry and is killed at a random moment; the ``.tlog`` must read, CRC-checked, up to
within one second of the kill.

Five runs go in parallel to keep the wall time down. Counts are printed.
"""

import concurrent.futures
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest
from pymavlink import DFReader

from autopilot.params.store import parse_param_text
from gcs.files.tlog import iter_tlog_packets, read_tlog
from gcs.logs.readers import read_log
from tests.system.gcs.support import REPO, mavlink

pytestmark = pytest.mark.timeout(120)

RUNS = 50
PARALLEL = 5
PARAM = "ATC_RAT_RLL_P"
VALUES = (0.11, 0.22)


def _udp():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    return sock


def _autopilot_run(index, workdir):
    rng = random.Random(index)
    workdir.mkdir(parents=True, exist_ok=True)
    sock = _udp()
    params = workdir / "vehicle.param"
    logs = workdir / "logs"
    proc = subprocess.Popen(
        [sys.executable, "-m", "autopilot.cli", "--frame", "heli", "--speedup", "1",
         "--mavlink", f"udpout:127.0.0.1:{sock.getsockname()[1]}", "--params", str(params),
         "--log-dir", str(logs)],
        cwd=REPO, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parser = mavlink.MAVLink(None)
    enc = mavlink.MAVLink(None, srcSystem=250, srcComponent=191)
    peer, last_boot_ms, armed_at, sets = None, 0, None, 0
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            try:
                data, peer = sock.recvfrom(65535)
                for m in parser.parse_buffer(data) or []:
                    if m.get_type() == "ATTITUDE":
                        last_boot_ms = m.time_boot_ms
                    elif m.get_type() == "HEARTBEAT" and armed_at is None and m.base_mode & 128:
                        armed_at = time.monotonic()
                        kill_at = armed_at + rng.uniform(1.0, 2.5)
            except socket.timeout:
                pass
            if peer is None:
                continue
            if armed_at is None:
                sock.sendto(mavlink.MAVLink_command_long_message(
                    1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0).pack(enc), peer)
                continue
            sock.sendto(mavlink.MAVLink_param_set_message(
                1, 1, PARAM.encode(), VALUES[sets % 2], mavlink.MAV_PARAM_TYPE_REAL32).pack(enc), peer)
            sets += 1
            if time.monotonic() >= kill_at:
                break
        else:
            raise AssertionError(f"run {index}: the autopilot never armed")
        # drain what already arrived: the vehicle's last report before the kill
        sock.settimeout(0.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        try:
            while True:
                data, _ = sock.recvfrom(65535)
                for m in parser.parse_buffer(data) or []:
                    if m.get_type() == "ATTITUDE":
                        last_boot_ms = max(last_boot_ms, m.time_boot_ms)
        except OSError:
            pass
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        sock.close()
    values, _ = parse_param_text(params.read_text(), str(params))
    # the old value or the new one (as float32 travelled), never a torn file
    assert min(abs(values[PARAM] - v) for v in VALUES) < 1e-6
    bins = sorted(logs.glob("*.BIN"))
    read_log(bins[-1])  # ours: raises FileFormatError on anything but a cut-short tail
    reader = DFReader.DFReader_binary(str(bins[-1]))
    last_time_us = 0
    while True:
        m = reader.recv_match()
        if m is None:
            break
        t = getattr(m, "TimeUS", None)
        if t is not None:
            last_time_us = max(last_time_us, t)
    lag = last_boot_ms / 1000.0 - last_time_us / 1e6
    return dict(params=len(values), sets=sets, lag=lag, size=bins[-1].stat().st_size)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_autopilot_sigkill_during_logging_and_param_writes(tmp_path, capsys):
    from autopilot.runner import Runner, RunnerConfig

    count = len(Runner(RunnerConfig(frame="heli", links=(), log_dir=None)).params)
    with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
        results = list(pool.map(lambda i: _autopilot_run(i, tmp_path / f"run{i}"), range(RUNS)))
    lags = [r["lag"] for r in results]
    with capsys.disabled():
        print(f"\n[crash safety] autopilot SIGKILL x{len(results)}: parameter files valid "
              f"{sum(r['params'] == count for r in results)}/{len(results)} "
              f"({sum(r['sets'] for r in results)} PARAM_SET sent); .bin readable "
              f"{len(results)}/{len(results)}, log end behind the last report by "
              f"{min(lags):.2f}..{max(lags):.2f} s (mean {sum(lags) / len(lags):.2f})")
    assert all(r["params"] == count for r in results)
    assert max(lags) < 1.0


_GCS_SCRIPT = """
import sys, time
from gcs.api import connect
gs = connect(sys.argv[1], tlog=sys.argv[2], heartbeat_period=None)
print("ready", flush=True)
time.sleep(120)
"""


def _gcs_run(index, workdir):
    rng = random.Random(1000 + index)
    workdir.mkdir(parents=True, exist_ok=True)
    port_sock = _udp()
    port = port_sock.getsockname()[1]
    port_sock.close()
    tlog = workdir / "gcs.tlog"
    proc = subprocess.Popen([sys.executable, "-c", _GCS_SCRIPT, f"udpin:127.0.0.1:{port}", str(tlog)],
                            cwd=REPO, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    stop = threading.Event()
    sent = [0]

    def feed():
        enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            while not stop.is_set():
                ms = int(time.time() * 1000) & 0xFFFFFFFF
                msg = (mavlink.MAVLink_attitude_message(ms, 0.1, 0.2, 0.3, 0, 0, 0) if sent[0] % 10
                       else mavlink.MAVLink_heartbeat_message(4, 3, 81, 0, 4, 3))
                out.sendto(msg.pack(enc), ("127.0.0.1", port))
                enc.seq = (enc.seq + 1) % 256
                sent[0] += 1
                time.sleep(0.02)

    try:
        assert proc.stdout.readline().strip() == "ready"
        thread = threading.Thread(target=feed, daemon=True)
        thread.start()
        time.sleep(rng.uniform(1.0, 2.5))
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        stop.set()
        thread.join(2)
    finally:
        stop.set()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    records = list(iter_tlog_packets(tlog))
    messages = read_tlog(tlog)
    assert len(messages) == len(records) > 0
    return dict(records=len(records), lag=killed_at - records[-1][0], sent=sent[0])


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_gcs_sigkill_during_tlog(tmp_path, capsys):
    with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
        results = list(pool.map(lambda i: _gcs_run(i, tmp_path / f"run{i}"), range(RUNS)))
    lags = [r["lag"] for r in results]
    with capsys.disabled():
        print(f"\n[crash safety] gcs SIGKILL x{len(results)}: .tlog readable "
              f"{len(results)}/{len(results)} ({sum(r['records'] for r in results)} records of "
              f"{sum(r['sent'] for r in results)} sent), end behind the kill by "
              f"{min(lags):.2f}..{max(lags):.2f} s (mean {sum(lags) / len(lags):.2f})")
    assert max(lags) < 1.0
