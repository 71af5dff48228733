"""100-item mission upload through the acceptance path, over many seeds, against a clean one.

The vehicle's `MissionServer` and the ground station's `MissionUpload` run against each
other in simulated time (`tests.system.gcs.mission_sim`): real MAVLink 2 frames through
a simulated `LossyRelay` path. Side by side, for the same seeds: the baseline is the
same 50–250 ms delay with nothing lost, duplicated or reordered (stop-and-wait at its
best); the test path adds 30 % bursty loss (bursts of 3), 5 % duplication and 10 %
reordering each way. Reported: uploads completed, simulated seconds (median, 95th
percentile, worst), their ratio to the baseline, frames sent per item, vehicle
cancellations and ground-station restarts. Prints a table, then one JSON line.

    python -m bench.mission_lossy [--seeds 300]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

from tests.system.gcs.mission_sim import HOME, RELAY, Simulation, held
from tests.system.gcs.support import make_mission, wire_values

__all__ = ["main", "run"]

CLEAN = {**RELAY, "loss": 0.0, "duplicate": 0.0, "reorder": 0.0}


def run(impairments: dict, seeds: int) -> dict:
    """Upload 100 items once per seed; the figures of the lot."""
    mission = make_mission(HOME, 100)
    expected = [wire_values(it) for it in mission]
    times, frames, cancels, restarts, failed = [], [], 0, 0, 0
    for seed in range(seeds):
        sim = Simulation(seed, **impairments)
        op = sim.upload(mission)
        if op.error is not None or not op.done or held(sim.flight) != expected:
            failed += 1
            continue
        times.append(sim.duration)
        frames.append((sim.up.frames + sim.down.frames) / len(mission))
        cancels += sum("upload failed" in t for t in sim.texts)
        restarts += op.restarts
    q = statistics.quantiles(times, n=20) if len(times) > 1 else times * 19
    return {"completed": seeds - failed, "seeds": seeds, "median_s": statistics.median(times),
            "p95_s": q[-1], "worst_s": max(times), "frames_per_item": statistics.mean(frames),
            "vehicle_cancels": cancels, "gcs_restarts": restarts}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=300)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    base, lossy = run(CLEAN, args.seeds), run(RELAY, args.seeds)
    wall = time.perf_counter() - t0
    print(f"{'path (100 items, simulated s)':34s} {'done':>9s} {'median':>7s} {'p95':>7s} {'worst':>7s} "
          f"{'frames/item':>11s} {'cancels':>7s} {'restarts':>8s}")
    for name, r in (("clean 50-250 ms (baseline)", base), ("30 % bursty loss, dup, reorder", lossy)):
        print(f"{name:34s} {r['completed']:4d}/{r['seeds']:<4d} {r['median_s']:7.1f} {r['p95_s']:7.1f} "
              f"{r['worst_s']:7.1f} {r['frames_per_item']:11.2f} {r['vehicle_cancels']:7d} "
              f"{r['gcs_restarts']:8d}")
    ratio = lossy["median_s"] / base["median_s"]
    print(f"median ratio to the baseline: {ratio:.2f}; wall {wall:.1f} s")
    result = {"bench": "mission_lossy", "baseline": "clean path, same 50-250 ms delay",
              "machine": f"{platform.machine()} {os.cpu_count()} cores", "date": time.strftime("%Y-%m-%d"),
              "seeds": args.seeds, "median_ratio": round(ratio, 2), "wall_s": round(wall, 1)}
    for name, r in (("clean", base), ("lossy", lossy)):
        result.update({f"{name}_{k}": round(v, 2) if isinstance(v, float) else v for k, v in r.items()})
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
