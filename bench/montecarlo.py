"""Monte Carlo at scale: 1000 runs × 300 s at 100 Hz, vectorised in-process vs Dask vs a plain loop.

The campaign (default: the terrain route flown by the mixed H2/H∞ controller, every run
its own airframe within the scenario's ranges, gust start and amplitude, and altitude
noise stream) runs

* in-process as one vectorised batch (numba RK4 over all vehicles, both cores);
* on a Dask LocalCluster of 2 single-threaded workers, chunks of 125 runs as tasks
  (kernels compiled on each worker first, not timed);
* as the baseline, a plain Python loop over runs, one vehicle at a time: a sample of
  runs is timed and the whole campaign extrapolated from it (said so in the output).

The in-process and Dask statistics are compared value for value (same seeds → same
figures), the clearance claim is checked (≥ 99 % of runs never below the route's
minimum), the airframe variations are held against the identified uncertainty W2hat
(``perturbation_envelope``), a histogram is written, and one JSON line comes last.

    python -m bench.montecarlo [--runs 1000] [--scenario terrain_route] [--loop-sample 3]
                               [--scheduler tcp://HOST:PORT] [--out DIR] [--no-envelope]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from gcs.verify.design import paper_controllers
from gcs.verify.montecarlo import Campaign, perturbation_envelope, run_dask, run_inprocess, run_loop
from gcs.verify.plots import histogram_figure
from gcs.verify.scenario import load_scenario

__all__ = ["main"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--scenario", default="terrain_route")
    parser.add_argument("--duration", type=float, default=None, help="override the scenario's duration (s)")
    parser.add_argument("--chunk", type=int, default=125, help="runs per Dask task")
    parser.add_argument("--loop-sample", type=int, default=3, help="runs timed in the plain loop")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler (default: a LocalCluster)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="bench-montecarlo")
    parser.add_argument("--no-envelope", action="store_true", help="skip the W2hat check")
    args = parser.parse_args(argv)

    import dataclasses

    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = dataclasses.replace(scenario, duration=args.duration)
    (robust, *_), design = paper_controllers(airspeed=scenario.airspeed)
    campaign = Campaign(scenario, robust, args.runs)
    steps = int(round(scenario.duration * scenario.control_rate))
    print(f"{args.runs} runs x {scenario.duration:g} s at {scenario.control_rate:g} Hz ({steps} control "
          f"steps, {scenario.physics_rate:g} Hz physics) of {scenario.name}, flown by {robust.name}")

    # compile the kernels in this process before timing (a 0.5 s run)
    run_inprocess(dataclasses.replace(campaign, runs=2, scenario=dataclasses.replace(scenario, duration=0.5)))
    inproc = run_inprocess(campaign)
    print(f"in-process vectorised: {inproc.wall:8.1f} s")
    dask = run_dask(campaign, scheduler=args.scheduler, workers=args.workers, chunk=args.chunk)
    print(f"dask ({dask.extra['workers']} workers, {dask.chunks} tasks of {args.chunk}): {dask.wall:8.1f} s")
    loop = run_loop(campaign, sample=args.loop_sample)
    loop_total = loop.extra["per_run"] * args.runs
    print(f"plain loop: {loop.extra['per_run']:.2f} s per run, timed on {loop.extra['sampled']} runs, "
          f"extrapolated to {args.runs}: {loop_total:8.1f} s")
    same = all(np.array_equal(inproc.figures[k], dask.figures[k], equal_nan=True) for k in inproc.figures)
    sampled = all(np.array_equal(inproc.figures[k][:loop.runs], loop.figures[k], equal_nan=True)
                  for k in inproc.figures)
    print(f"identical figures in-process vs dask: {same}; loop sample vs in-process: {sampled}")
    stats = inproc.statistics()
    for name, s in stats.items():
        if s.get("finite"):
            print(f"  {name:20s} p1 {s['p1']:9.3f}  p50 {s['p50']:9.3f}  p95 {s['p95']:9.3f}  "
                  f"p99 {s['p99']:9.3f}  max {s['max']:9.3f}"
                  + (f"  ({s['nonfinite']} not finite)" if s["nonfinite"] else ""))
    result = {"bench": "montecarlo", "date": time.strftime("%Y-%m-%d"),
              "machine": f"{platform.machine()} {os.cpu_count()} cores", "scenario": scenario.name,
              "runs": args.runs, "duration_s": scenario.duration, "control_hz": scenario.control_rate,
              "controller": robust.name, "baseline": "plain Python loop (extrapolated)",
              "inprocess_s": round(inproc.wall, 1), "dask_s": round(dask.wall, 1),
              "dask_workers": dask.extra["workers"], "loop_per_run_s": round(loop.extra["per_run"], 3),
              "loop_sampled_runs": loop.extra["sampled"], "loop_extrapolated_s": round(loop_total, 1),
              "speedup_inprocess_vs_loop": round(loop_total / inproc.wall, 1),
              "speedup_dask_vs_loop": round(loop_total / dask.wall, 1),
              "dask_vs_inprocess": round(inproc.wall / dask.wall, 2),
              "identical_inprocess_dask": same, "identical_loop_sample": sampled,
              "percentiles": {k: {q: round(v, 4) for q, v in s.items() if q.startswith("p") or q == "max"}
                              for k, s in stats.items() if s.get("finite")}}
    limits = {}
    if scenario.reference.kind == "terrain_route":
        floor = scenario.reference.route["clearance_m"]
        ok = float(np.mean(inproc.figures["min_clearance"] >= floor))
        print(f"clearance >= {floor:g} m in {100 * ok:.2f} % of runs (claim: >= 99 %): {ok >= 0.99}")
        result.update(clearance_floor_m=floor, clearance_ok_fraction=ok, clearance_claim=ok >= 0.99)
        limits["min_clearance"] = floor
    if not args.no_envelope:
        env = perturbation_envelope(scenario, design)
        print(f"airframe variations vs W2hat: max |P_i/P0 - 1| / |W2hat| = {env['ratio']:.2f} "
              f"({env['worst_parameter']} at {env['worst_frequency']:.2f} rad/s, {env['runs']} airframes)")
        result["w2hat_ratio"] = round(env["ratio"], 3)
        result["w2hat_worst"] = env["worst_parameter"]
    path = histogram_figure(inproc.figures, Path(args.out) / f"montecarlo_{scenario.name}.png",
                            f"{args.runs} runs of {scenario.name}, {robust.name}", limits)
    print(f"histogram: {path}")
    result["histogram"] = str(path)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
