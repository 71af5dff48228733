"""Swarm capacity: the most helicopters held at real time in one autopilot process.

For each swarm size N the vehicles take off (lockstep) and hover at 10 m, then
the process is run paced at real time for ``--seconds`` of wall time; the ratio
of simulated to wall time says whether it kept up (held: ≥ 0.98). Every
vehicle streams its telemetry over its own UDP socket to a drain process that
counts GLOBAL_POSITION_INT per system id (the "10 Hz position telemetry each").

Side by side, the named baseline is N separate default single-vehicle
``Runner``s stepped in one loop (100 Hz flight code with the EKF, physics one
vehicle at a time, 5 Hz positions): what one process would do without swarm
mode. A third row, separate runners at the swarm's rates, splits the gain into
rates and batching. CPU seconds per vehicle per simulated second are measured
in lockstep for all three, and for the largest swarm split by phase of the period
(sensors, flight code, actuator mapping, batched physics, clock and MAVLink).

    python -m bench.swarm_capacity [--sizes 25,50,100,150] [--seconds 10]

Prints a table, then one JSON line with every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from types import SimpleNamespace

from autopilot.runner import Runner, RunnerConfig, SimulatedLoop
from autopilot.swarm import Swarm, SwarmConfig, grid_placement

__all__ = ["main"]

HELD = 0.98          # sim/wall ratio counted as real time
TAKEOFF_ALT = 10.0

_DRAIN = r"""
import json, socket, sys, threading
from pymavlink.dialects.v20 import ardupilotmega as M
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16 << 20)
sock.bind(("127.0.0.1", 0))
print(sock.getsockname()[1], flush=True)
parser = M.MAVLink(None)
counts, total = {}, [0]
lock = threading.Lock()
def read():
    while True:
        data = sock.recv(65535)
        # GLOBAL_POSITION_INT (33) counted from the header only: the drain must keep up
        if len(data) > 10 and data[0] == 0xFD and data[7] == 33 and data[8] == 0 and data[9] == 0:
            with lock:
                counts[data[5]] = counts.get(data[5], 0) + 1
        with lock:
            total[0] += 1
threading.Thread(target=read, daemon=True).start()
for line in sys.stdin:
    with lock:
        print(json.dumps({"gpi": counts, "datagrams": total[0]}), flush=True)
        counts.clear(); total[0] = 0
"""


class Drain:
    """A separate process counting what the vehicles send (so it costs them nothing)."""

    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", _DRAIN], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        self.port = int(self.proc.stdout.readline())

    def snapshot(self) -> dict:
        """Counts since the last snapshot."""
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.terminate()
        self.proc.wait(10)


def _take_off(runners, step) -> None:
    step(3.0)
    for r in runners:
        r.flight.arm()
        r.flight.takeoff(TAKEOFF_ALT)
    step(10.0)


class _Separate(SimulatedLoop):
    """The baseline: N independent runners stepped one after the other, paced like Runner.run."""

    config = SimpleNamespace(lockstep=False, speedup=1.0)
    _stopping = False

    def __init__(self, n: int, drain_port: int, swarm_rates: bool):
        extra = dict(estimator="complementary", control_rate=50.0, position_rate=10.0,
                     mavlink_rate=20.0) if swarm_rates else {}
        self.runners = [Runner(RunnerConfig(frame="heli", sysid=p.sysid, seed=i,
                                            home=(p.lat_deg, p.lon_deg, p.alt_amsl),
                                            links=(f"udpout:127.0.0.1:{drain_port}",), **extra))
                        for i, p in enumerate(grid_placement(n, 1, 10.0))]
        self.time = 0.0
        self.dt_control = self.runners[0].dt_control

    def step(self, periods: int = 1) -> None:
        for _ in range(periods):
            for r in self.runners:
                r.step()
        self.time = self.runners[0].time

    def close(self) -> None:
        for r in self.runners:
            r.close()


def _build(kind: str, n: int, drain_port: int):
    if kind == "swarm":
        return Swarm(SwarmConfig(count=n, links=(f"udpout:127.0.0.1:{drain_port}",)))
    return _Separate(n, drain_port, swarm_rates=(kind == "separate_swarm_rates"))


def measure(kind: str, n: int, seconds: float, drain: Drain, cpu_seconds: float) -> dict:
    """Lockstep CPU per vehicle, then the sim/wall ratio paced at real time for ``seconds``."""
    system = _build(kind, n, drain.port)
    try:
        _take_off(system.runners, system.run_for)
        cpu0 = time.process_time()
        system.run_for(cpu_seconds)
        cpu = (time.process_time() - cpu0) / cpu_seconds / n
        drain.snapshot()
        sim0, wall0, pcpu0 = system.time, time.monotonic(), time.process_time()
        system.behind = 0
        system.run(duration=seconds)
        wall = time.monotonic() - wall0
        sim = system.time - sim0
        counts = drain.snapshot()
        rates = [counts["gpi"].get(str(r.config.sysid), 0) / wall for r in system.runners]
        flying = sum(1 for r in system.runners if -r.true_position_ned[2] > TAKEOFF_ALT - 2.0)
        return {"n": n, "ratio": round(sim / wall, 3), "cpu_per_vehicle_ms": round(cpu * 1e3, 2),
                "paced_cpu_share": round((time.process_time() - pcpu0) / wall, 2),
                "gpi_hz_min": round(min(rates), 1), "gpi_hz_mean": round(sum(rates) / len(rates), 1),
                "datagrams_per_s": round(counts["datagrams"] / wall), "flying": flying,
                "fell_behind": system.behind}
    finally:
        system.close()


def breakdown(n: int, seconds: float, drain: Drain) -> dict:
    """CPU ms per vehicle per simulated s of each phase of a swarm period (lockstep, hovering)."""
    swarm = _build("swarm", n, drain.port)
    clock = time.process_time
    phases = dict(sensors=0.0, flight_code=0.0, actuate=0.0, physics=0.0, clock_and_mavlink=0.0)
    try:
        _take_off(swarm.runners, swarm.run_for)
        for _ in range(int(round(seconds / swarm.dt_control))):
            for r in swarm.runners:
                t0 = clock()
                frame = r.sense()
                t1 = clock()
                command = r.flight.update(frame, r.dt_control)
                t2 = clock()
                r._u = r.actuate(command)
                t3 = clock()
                phases["sensors"] += t1 - t0
                phases["flight_code"] += t2 - t1
                phases["actuate"] += t3 - t2
            t0 = clock()
            swarm.physics.step()
            t1 = clock()
            for r in swarm.runners:
                r.finish_period()
            phases["physics"] += t1 - t0
            phases["clock_and_mavlink"] += clock() - t1
    finally:
        swarm.close()
    return {k: round(v / seconds / n * 1e3, 2) for k, v in phases.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="25,50,75,100,125,150",
                        help="swarm sizes to step up through (stops after the first not held)")
    parser.add_argument("--baseline-sizes", default="10,25,50,75,100")
    parser.add_argument("--seconds", type=float, default=10.0, help="wall seconds paced per size")
    parser.add_argument("--cpu-seconds", type=float, default=5.0, help="simulated s for the CPU figure")
    args = parser.parse_args(argv)
    drain = Drain()
    result = {"bench": "swarm_capacity", "date": time.strftime("%Y-%m-%d"),
              "machine": f"{platform.machine()} {os.cpu_count()} cores",
              "load_average_start": round(os.getloadavg()[0], 2), "held_ratio": HELD}
    print(f"{'case':28s} {'N':>4s} {'sim/wall':>9s} {'CPU ms/veh/s':>13s} {'core':>5s} "
          f"{'GPI Hz min':>10s} {'flying':>7s}")
    try:
        for kind, sizes in (("swarm", args.sizes), ("separate_default", args.baseline_sizes),
                            ("separate_swarm_rates", args.baseline_sizes)):
            rows, best = [], 0
            for n in (int(s) for s in sizes.split(",")):
                row = measure(kind, n, args.seconds, drain, args.cpu_seconds)
                rows.append(row)
                print(f"{kind:28s} {n:4d} {row['ratio']:9.3f} {row['cpu_per_vehicle_ms']:13.2f} "
                      f"{row['paced_cpu_share']:5.2f} {row['gpi_hz_min']:10.1f} {row['flying']:7d}", flush=True)
                if row["ratio"] < HELD:
                    break
                best = n
            result[kind] = rows
            result[f"{kind}_max_real_time"] = best
        sw = result["swarm"][0]["cpu_per_vehicle_ms"]
        result["cpu_ratio_default_vs_swarm"] = round(result["separate_default"][0]["cpu_per_vehicle_ms"] / sw, 2)
        result["cpu_ratio_separate_same_rates_vs_swarm"] = round(
            result["separate_swarm_rates"][0]["cpu_per_vehicle_ms"] / sw, 2)
        result["capacity_ratio_vs_default"] = round(
            result["swarm_max_real_time"] / max(1, result["separate_default_max_real_time"]), 2)
        biggest = max(r["n"] for r in result["swarm"])
        result["swarm_breakdown_n"] = biggest
        result["swarm_breakdown_ms_per_vehicle_s"] = breakdown(biggest, args.cpu_seconds, drain)
        print(f"per vehicle, N={biggest} (CPU ms per simulated s):",
              ", ".join(f"{k} {v}" for k, v in result["swarm_breakdown_ms_per_vehicle_s"].items()))
        result["load_average_end"] = round(os.getloadavg()[0], 2)
    finally:
        drain.close()
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
