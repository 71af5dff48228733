"""Terrain route: the cost of planning/smoothing offline and of terrain following on board.

1. Offline (ground station): `plan_route` + `smooth_route` over the seeded terrain of
   the system test (a 3.2 km route over a 240 m hill), median of 5; the baseline is the
   planner alone (the smoother's RBF rounds as a ratio).
2. On board (lockstep `Runner`, in process): the same mission flown for the same
   simulated time with its items in MAV_FRAME_GLOBAL_TERRAIN_ALT (terrain-following
   tracks with the on-board database and climb envelope) against the baseline of the
   same items in MAV_FRAME_GLOBAL_RELATIVE_ALT (plain tracks): CPU seconds per
   simulated second and the ratio. Both runs fly the same route; the relative one flies
   it at heights above home (the point is the cost per control step, not the flight).

Prints a table, then one JSON line.

    python -m bench.terrain_route [--seconds 120]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from dataclasses import replace

__all__ = ["main"]

SEED = 9
POINTS = [(300.0, 0.0), (1700.0, 300.0), (1200.0, 1700.0)]
HOME = (47.397742, 8.545594, 488.0)


def _offline(repeats: int = 5) -> dict:
    from gcs.route import RouteSpec, plan_route, smooth_route
    from sim.terrain import Terrain

    terrain = Terrain(seed=SEED)
    spec = RouteSpec()
    smooth_route(plan_route(terrain, POINTS, spec))  # warm: the airframe's climb limits are cached
    plan_t, both_t = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        route = plan_route(terrain, POINTS, spec)
        t1 = time.perf_counter()
        trajectory = smooth_route(route)
        t2 = time.perf_counter()
        plan_t.append(t1 - t0)
        both_t.append(t2 - t0)
    return {"plan_s": statistics.median(plan_t), "plan_smooth_s": statistics.median(both_t),
            "waypoints": len(route.north), "support_points": len(trajectory.support_distance),
            "terrain": terrain, "trajectory": trajectory}


def _fly(items, seconds: float) -> dict:
    from autopilot.runner import Runner, RunnerConfig

    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, airborne=True, seed=SEED, terrain=SEED))
    fc = runner.flight
    assert fc.arm(force=True).ok and fc.set_mission(items).ok
    assert runner.run_until(lambda r: r.flight.set_mode(10).ok, 20.0)
    runner.run_for(2.0)  # warm
    c0, w0, s0 = time.process_time(), time.perf_counter(), runner.time
    runner.run_for(seconds)
    cpu, wall, sim = time.process_time() - c0, time.perf_counter() - w0, runner.time - s0
    return {"cpu_per_sim_s": cpu / sim, "speedup": sim / wall, "sim_s": sim}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m bench.terrain_route")
    parser.add_argument("--seconds", type=float, default=100.0, help="simulated seconds per flight")
    args = parser.parse_args(argv)

    from autopilot.interface import MissionItem
    from gcs.route.mission import mission_items

    off = _offline()
    gcs_items = mission_items(off["trajectory"], off["terrain"], HOME)
    home = MissionItem(command=16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt=HOME[2])
    terrain_items = [home] + [MissionItem(command=i.command, frame=i.frame, param1=i.param1, param2=i.param2,
                                          param3=i.param3, param4=i.param4, lat_deg=i.x, lon_deg=i.y, alt=i.z)
                              for i in gcs_items]
    relative_items = [terrain_items[0]] + [replace(i, frame=3) if i.frame == 10 else i for i in terrain_items[1:]]
    base = _fly(relative_items, args.seconds)
    terr = _fly(terrain_items, args.seconds)

    ratio_off = off["plan_smooth_s"] / off["plan_s"]
    ratio_on = terr["cpu_per_sim_s"] / base["cpu_per_sim_s"]
    print(f"{'offline (3.2 km route, median of 5)':44s} {'s':>8s}")
    print(f"{'plan_route (baseline)':44s} {off['plan_s']:8.3f}")
    print(f"{'plan_route + smooth_route':44s} {off['plan_smooth_s']:8.3f}  ×{ratio_off:.2f}, "
          f"{off['waypoints']} waypoints → {off['support_points']} RBF support points")
    print(f"{'on board, lockstep':44s} {'CPU s / sim s':>14s} {'× real time':>12s}")
    print(f"{'relative-alt items, plain tracks (baseline)':44s} {base['cpu_per_sim_s']:14.4f} {base['speedup']:12.1f}")
    print(f"{'terrain-frame items, terrain following':44s} {terr['cpu_per_sim_s']:14.4f} {terr['speedup']:12.1f}"
          f"  ×{ratio_on:.3f}")
    result = {"bench": "terrain_route", "baseline": "planner alone / relative-alt plain tracks",
              "plan_s": round(off["plan_s"], 4), "plan_smooth_s": round(off["plan_smooth_s"], 4),
              "smooth_ratio": round(ratio_off, 3), "cpu_per_sim_s_baseline": round(base["cpu_per_sim_s"], 5),
              "cpu_per_sim_s_terrain": round(terr["cpu_per_sim_s"], 5), "onboard_ratio": round(ratio_on, 4),
              "speedup_terrain": round(terr["speedup"], 1),
              "machine": f"{platform.machine()} {os.cpu_count()} cores", "date": time.strftime("%Y-%m-%d")}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
