"""Ground-station CPU at a 100-vehicle swarm, side by side with MAVProxy on the same swarm.

One ``autopilot --count N`` process (real time, 10 Hz position telemetry per vehicle)
sends to two ports at once (``--mavlink udpout:A --mavlink udpout:B``), so both ground
stations get the same packets in the same run:

* A: the skyloop ground station in a child process (``gcs.api.connect_async`` on
  ``udpin:A``, writing a .tlog, as a script or the app would run it): it tracks every
  vehicle (position age per vehicle sampled every 0.25 s over the window);
* B: ``mavproxy.py --master=udpin:127.0.0.1:B --daemon --non-interactive`` with its
  default modules (what a user gets) and ``--streamrate=-1`` (it must not change the
  swarm's telemetry rates for the other one).

After a warm-up (every vehicle heard by the ground station) the CPU time (user + system,
from ``/proc/PID/stat``) of each process is read at the start and end of a fixed
window; the ratio is MAVProxy's CPU seconds over ours. Packets each one logged during
the window (its .tlog) show both were fed alike. Prints a table, then one JSON line.

    python -m bench.swarm_gcs [--vehicles 100] [--window 30] [--warmup 10]
"""

from __future__ import annotations

import argparse
import asyncio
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

__all__ = ["main", "cpu_seconds", "count_packets"]

REPO = Path(__file__).resolve().parents[1]
_TICK = os.sysconf("SC_CLK_TCK")


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_seconds(pid):
    """User + system CPU seconds of a running process (all its threads)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK  # utime, stime


def count_packets(tlog, start, end, systems):
    """Packets in a .tlog stamped within [start, end] (Unix s) sent by `systems`."""
    from gcs.files.tlog import iter_tlog_packets

    n = 0
    for stamp, packet in iter_tlog_packets(tlog):
        if not start <= stamp <= end or len(packet) < 6:
            continue
        sysid = packet[5] if packet[0] == 0xFD else packet[3]
        n += sysid in systems
    return n


# --- the ground-station child ----------------------------------------------------------
async def _gcs_child(port, vehicles, tlog):
    from gcs.api import connect_async

    gs = await connect_async(f"udpin:127.0.0.1:{port}", stream_rate=None, tlog=tlog)
    heard = {}
    clock = []  # (wall, time_boot s) of vehicle 1 during the window: the swarm's speed

    def on_position(msg):
        if msg.get_type() == "GLOBAL_POSITION_INT":
            heard[msg.get_srcSystem()] = time.monotonic()
            if msg.get_srcSystem() == 1 and window["start"] is not None:
                clock.append((time.monotonic(), msg.time_boot_ms / 1000.0))

    gs.hub.subscribe(on_position)
    window = {"start": None, "end": None, "max_age": 0.0, "stale": set(), "samples": 0}
    loop = asyncio.get_running_loop()
    done = asyncio.Event()
    loop.add_signal_handler(signal.SIGUSR1, lambda: window.update(start=time.time()))
    loop.add_signal_handler(signal.SIGUSR2, done.set)
    ready = False
    while not done.is_set():
        now = time.monotonic()
        if not ready and len(heard) >= vehicles:
            ready = True
            print("ready", flush=True)
        if window["start"] is not None:
            window["samples"] += 1
            for s in range(1, vehicles + 1):
                age = now - heard.get(s, -1e9)
                window["max_age"] = max(window["max_age"], age)
                if age > 1.5:
                    window["stale"].add(s)
        try:
            await asyncio.wait_for(done.wait(), 0.25)  # the sampling period
        except asyncio.TimeoutError:
            pass
    window["end"] = time.time()
    await gs.close()
    realtime = ((clock[-1][1] - clock[0][1]) / (clock[-1][0] - clock[0][0])
                if len(clock) > 1 and clock[-1][0] > clock[0][0] else None)
    print(json.dumps({"heard": len(gs.vehicles), "max_position_age_s": round(window["max_age"], 3),
                      "swarm_realtime": realtime and round(realtime, 3),
                      "stale": sorted(window["stale"]), "samples": window["samples"],
                      "start": window["start"], "end": window["end"]}), flush=True)


# --- the run ---------------------------------------------------------------------------
def _wait_line(proc, wanted, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"ground-station child exited ({proc.returncode}) before '{wanted}'")
        line = proc.stdout.readline()
        if line.strip() == wanted:
            return
    raise SystemExit(f"no '{wanted}' from the ground-station child within {timeout:g} s")


def _stop(proc, sig=signal.SIGTERM, timeout=10):
    if proc is not None and proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def run(vehicles, window, warmup, speedup=1.0):
    """One side-by-side run; returns the figures as a dict."""
    port_gcs, port_mp = _free_port(), _free_port()
    work = Path(tempfile.mkdtemp(prefix="swarm-gcs-"))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    swarm = gcs = mavproxy = None
    try:
        swarm = subprocess.Popen(
            [sys.executable, "-m", "autopilot.cli", "--frame", "heli", "--count", str(vehicles),
             "--mavlink", f"udpout:127.0.0.1:{port_gcs}", "--mavlink", f"udpout:127.0.0.1:{port_mp}",
             "--speedup", f"{speedup:g}", "--seed", "1", "--no-logs"],
            cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=open(work / "swarm.err", "wb"))
        gcs = subprocess.Popen(
            [sys.executable, "-m", "bench.swarm_gcs", "--gcs-child", str(port_gcs),
             "--vehicles", str(vehicles), "--tlog", str(work / "gcs.tlog")],
            cwd=REPO, env=env, stdout=subprocess.PIPE, text=True)
        exe = Path(sys.executable).with_name("mavproxy.py")
        mp_dir = work / "mavproxy"
        mp_dir.mkdir()
        mavproxy = subprocess.Popen(
            [sys.executable, str(exe), f"--master=udpin:127.0.0.1:{port_mp}", "--daemon",
             "--non-interactive", f"--state-basedir={mp_dir}", "--streamrate=-1"],
            cwd=mp_dir, env=env, stdin=subprocess.DEVNULL, stdout=open(work / "mavproxy.out", "wb"),
            stderr=subprocess.STDOUT)
        _wait_line(gcs, "ready", 120)
        time.sleep(warmup)  # let both settle at the swarm's steady traffic (a measurement window)
        procs = {"gcs": gcs, "mavproxy": mavproxy, "swarm": swarm}
        for name, p in procs.items():
            if p.poll() is not None:
                raise SystemExit(f"{name} exited ({p.returncode}) before the window")
        cpu0 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
        gcs.send_signal(signal.SIGUSR1)
        t0 = time.time()
        time.sleep(window)  # the measured window itself
        cpu1 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
        t1 = time.time()
        gcs.send_signal(signal.SIGUSR2)
        report = json.loads(gcs.stdout.readline())
        gcs.wait(10)
        _stop(mavproxy, signal.SIGINT)
    finally:
        for p in (mavproxy, gcs, swarm):
            _stop(p)
    cpu = {k: cpu1[k] - cpu0[k] for k in cpu0}
    systems = set(range(1, vehicles + 1))
    gcs_packets = count_packets(work / "gcs.tlog", t0, t1, systems)
    mp_packets = count_packets(mp_dir / "mav.tlog", t0, t1, systems)
    return {
        "vehicles": vehicles, "window_s": round(t1 - t0, 2), "speedup": speedup,
        "gcs_cpu_s": round(cpu["gcs"], 2), "mavproxy_cpu_s": round(cpu["mavproxy"], 2),
        "ratio_mavproxy_over_gcs": round(cpu["mavproxy"] / max(cpu["gcs"], 1e-9), 2),
        "gcs_cpu_percent": round(100 * cpu["gcs"] / (t1 - t0), 1),
        "mavproxy_cpu_percent": round(100 * cpu["mavproxy"] / (t1 - t0), 1),
        "swarm_cpu_percent": round(100 * cpu["swarm"] / (t1 - t0), 1),
        "gcs_packets_per_s": round(gcs_packets / (t1 - t0)),
        "mavproxy_packets_per_s": round(mp_packets / (t1 - t0)),
        "gcs_us_per_packet": round(1e6 * cpu["gcs"] / max(gcs_packets, 1), 1),
        "mavproxy_us_per_packet": round(1e6 * cpu["mavproxy"] / max(mp_packets, 1), 1),
        "swarm_realtime": report["swarm_realtime"],
        "gcs_vehicles_heard": report["heard"], "gcs_stale_vehicles": len(report["stale"]),
        "gcs_max_position_age_s": report["max_position_age_s"],
        "workdir": str(work),
    }


def main(argv=None):
    """Run the benchmark; prints a table, then one JSON line."""
    parser = argparse.ArgumentParser(prog="python -m bench.swarm_gcs")
    parser.add_argument("--vehicles", type=int, default=100)
    parser.add_argument("--window", type=float, default=30.0, help="measured window, wall s")
    parser.add_argument("--warmup", type=float, default=10.0, help="after all are heard, wall s")
    parser.add_argument("--speedup", type=float, default=1.0, help="the swarm's speed-up")
    parser.add_argument("--gcs-child", type=int, metavar="PORT", help=argparse.SUPPRESS)
    parser.add_argument("--tlog", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.gcs_child:
        asyncio.run(_gcs_child(args.gcs_child, args.vehicles, args.tlog))
        return 0
    result = run(args.vehicles, args.window, args.warmup, args.speedup)
    result.update({"cpus": os.cpu_count(), "load_avg_1m": round(os.getloadavg()[0], 2),
                   "python": platform.python_version()})
    w = result["window_s"]
    print(f"{result['vehicles']} vehicles, {w:g} s window (swarm asked for {result['speedup']:g}x, "
          f"ran at {result['swarm_realtime']}x, {result['swarm_cpu_percent']} % CPU)")
    print(f"  skyloop gcs: {result['gcs_cpu_s']} CPU s ({result['gcs_cpu_percent']} %), "
          f"{result['gcs_packets_per_s']} packets/s logged ({result['gcs_us_per_packet']} us each), "
          f"{result['gcs_vehicles_heard']} vehicles, "
          f"{result['gcs_stale_vehicles']} stale, max position age {result['gcs_max_position_age_s']} s")
    print(f"  MAVProxy:    {result['mavproxy_cpu_s']} CPU s ({result['mavproxy_cpu_percent']} %), "
          f"{result['mavproxy_packets_per_s']} packets/s logged ({result['mavproxy_us_per_packet']} us each)")
    print(f"  MAVProxy / skyloop CPU: {result['ratio_mavproxy_over_gcs']}")
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
