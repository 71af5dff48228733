"""Log download speed over loopback UDP, with and without 30 % loss, against the protocol's ceiling.

Starts the real autopilot (``--speedup``) with an on-board log directory, arms on the
ground for ``--seconds`` of vehicle time (a log of the full control-loop rate), disarms,
then downloads that log with the ground station's `LogClient` on a clean link and
through `gcs.relay.LossyRelay` (30 % loss each way, 5 % duplicates, 10 % reordering).
The ceiling is the vehicle's pacing: ``LOG_DATA per vehicle second × speedup × 90 B``.
Every download is checked byte for byte against the on-board file. Prints a table,
then one JSON line.

    python -m bench.log_download [--speedup 10] [--seconds 40] [--repeat 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gcs.api import connect
from gcs.relay import LossyRelay

__all__ = ["main"]

LOG_DATA_LEN = 90
VEHICLE_RATE = 2000.0  # autopilot.mavlink.log_server.DEFAULT_RATE (LOG_DATA per vehicle second)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _download(url: str, onboard: Path, repeat: int) -> dict:
    gs = connect(url)
    try:
        v = gs.vehicle(1, timeout=30.0)
        runs = []
        for _ in range(repeat):
            t0 = time.monotonic()
            dl = v.logs.download(1)
            wall = time.monotonic() - t0
            if dl.data != onboard.read_bytes():
                raise SystemExit("downloaded log differs from the on-board file")
            runs.append((wall, dl))
    finally:
        gs.close()
    wall, dl = min(runs, key=lambda r: r[0])
    return dict(kBps=dl.size / wall / 1000.0, seconds=wall, rounds=dl.rounds, requests=dl.requests,
                verified=dl.verified)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speedup", type=float, default=10.0)
    parser.add_argument("--seconds", type=float, default=40.0, help="vehicle seconds armed (log length)")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--loss", type=float, default=0.3)
    args = parser.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="skyloop-bench-logs-"))
    clean_port, lossy_port = _free_port(), _free_port()
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", lossy_port), loss=args.loss, seed=5).start()
    cmd = [sys.executable, "-m", "autopilot.cli", "--frame", "heli", "--speedup", f"{args.speedup:g}",
           "--log-dir", str(work / "logs"), "--mavlink", f"udpout:127.0.0.1:{clean_port}",
           "--mavlink", "udpout:%s:%d" % relay.listen_address]
    ap = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                          stderr=open(work / "autopilot.err", "w"))
    try:
        gs = connect(f"udpin:127.0.0.1:{clean_port}")
        try:
            v = gs.vehicle(1, timeout=60.0)
            v.wait_for(lambda s: s.has_home, 60.0, "home")
            v.params.set("DISARM_DELAY", 0)
            v.arm()
            start = v.state.time_boot
            v.wait_for(lambda s: s.time_boot is not None and s.time_boot - start >= args.seconds,
                       args.seconds / args.speedup * 5 + 30, "the log to fill")
            v.disarm()
        finally:
            gs.close()
        onboard = work / "logs" / "00000001.BIN"
        size = onboard.stat().st_size
        clean = _download(f"udpin:127.0.0.1:{clean_port}", onboard, args.repeat)
        lossy = _download(f"udpin:127.0.0.1:{lossy_port}", onboard, args.repeat)
    finally:
        relay.stop()
        ap.send_signal(signal.SIGTERM)
        ap.wait(20)
    ceiling = VEHICLE_RATE * args.speedup * LOG_DATA_LEN / 1000.0
    print(f"log of {size} bytes ({args.seconds:g} s armed), vehicle x{args.speedup:g}, "
          f"{VEHICLE_RATE:g} LOG_DATA per vehicle second")
    print(f"{'link':<22}{'kB/s':>10}{'of ceiling':>12}{'s':>8}{'rounds':>8}{'requests':>10}{'CRC':>6}")
    print(f"{'ceiling (pacing)':<22}{ceiling:>10.0f}{'100 %':>12}{size / ceiling / 1000:>8.2f}")
    for name, r in (("loopback", clean), (f"{args.loss:.0%} loss relay", lossy)):
        print(f"{name:<22}{r['kBps']:>10.0f}{100 * r['kBps'] / ceiling:>11.0f}%{r['seconds']:>8.2f}"
              f"{r['rounds']:>8}{r['requests']:>10}{'ok' if r['verified'] else '-':>6}")
    print(json.dumps({
        "bench": "log_download", "log_bytes": size, "speedup": args.speedup,
        "vehicle_log_data_per_s": VEHICLE_RATE, "ceiling_kBps": round(ceiling, 1),
        "loopback_kBps": round(clean["kBps"], 1), "loss": args.loss,
        "lossy_kBps": round(lossy["kBps"], 1), "lossy_rounds": lossy["rounds"],
        "lossy_requests": lossy["requests"], "byte_identical": True,
        "crc_verified": bool(clean["verified"] and lossy["verified"]),
        "cpu_count": os.cpu_count(), "python": platform.python_version(),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
