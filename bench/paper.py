"""The seed paper's benchmark: default loop vs mixed H2/H∞ vs preview, on identical runs.

The mixed H2/H∞ controller flies three ways: "robust (mixed H2/Hinf)", 1-DOF on the
height error; "robust 2-DOF (+ climb-rate FF)", the same feedback plus the design's
climb-rate feed-forward (``SSC_FF``); and "robust cascade (climb-rate loop + H2/Hinf)",
an inner loop on the measured climb rate (``SSC_KV``, its gain by
``gcs.synth.cascade.rate_loop_gain``'s rule) with the mixed design and feed-forward
redone on the inner-loop-closed plant. Every claim is reported for each.

Every controller flies the scenario (default: the staircase, 300 s at 100 Hz control,
400 Hz physics, the full nonlinear Aerosonde) twice — calm with a perfect altitude
measurement, then with the 1 − cosine gust and the altitude noise — on the same
realisation. Baseline: the emulator's default loop (TECS); each controller's max and RMS
error are given as a ratio to it. Prints the scenario, the table and the acceptance
claims, writes the plots (Figs. 6–10 of the paper: reference vs tracked, error, control
effort) and one JSON line last.

    python -m bench.paper [--scenario paper_staircase|terrain_route|FILE] [--out DIR] [--redesign]

``gcs bench paper`` runs the same comparison (without the JSON line).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

from gcs.verify.command import paper

__all__ = ["main"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=None, help="shipped scenario name or JSON file")
    parser.add_argument("--out", default="bench-paper", help="directory for the plots")
    parser.add_argument("--redesign", action="store_true", help="redo identification and synthesis")
    parser.add_argument("--design", default=None, help="design file (default: the packaged one)")
    parser.add_argument("--duration", type=float, default=None, help="fly only the first S seconds")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    out = paper(args)
    wall = time.perf_counter() - start
    figures = out["figures"]
    base = {cond: figures[f"default (TECS) | {cond}"] for cond in ("none", "gust+noise")}
    ratios = {}
    print(f"\n{'ratio to default (TECS)':34s} {'max|e| calm':>12s} {'RMS calm':>9s} {'max|e| dist':>12s} "
          f"{'RMS dist':>9s}")
    for key, f in figures.items():
        name, cond = key.split(" | ")
        r = ratios.setdefault(name, {})
        r[f"max_error_{cond}"] = round(f["max_error"] / base[cond]["max_error"], 3)
        r[f"rms_error_{cond}"] = round(f["rms_error"] / base[cond]["rms_error"], 3)
    for name, r in ratios.items():
        print(f"{name:34s} {r['max_error_none']:12.3f} {r['rms_error_none']:9.3f} "
              f"{r['max_error_gust+noise']:12.3f} {r['rms_error_gust+noise']:9.3f}")
    result = {"bench": "paper", "date": time.strftime("%Y-%m-%d"),
              "machine": f"{platform.machine()} {os.cpu_count()} cores", "scenario": args.scenario or
              "paper_staircase", "wall_s": round(wall, 1), "baseline": "default (TECS)",
              "figures": figures, "ratios_to_baseline": ratios,
              "claims": {c: {"holds": h, "numbers": n} for c, h, n in out["claims"]}}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
