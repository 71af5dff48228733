"""``gcs bench paper`` and ``gcs bench montecarlo``: the seed paper's benchmark from the shell.

``gcs bench paper [--scenario NAME|FILE] [--out DIR] [--redesign] [--design FILE]`` flies
the default loop, the mixed H2/H∞ controller (1-DOF on the height error, 2-DOF with
the climb-rate feed-forward, and the cascade behind an inner climb-rate loop) and the preview controllers on identical runs with and
without disturbance, prints the table and the acceptance claims, and writes the plots.
``gcs bench montecarlo [--scenario ...] [--runs N] [--controller
robust|robust-2dof|robust-cascade|default|preview] [--dask] [--scheduler tcp://...]`` runs a seeded
campaign and prints the percentiles (and the clearance claim on a terrain route).

Wire-up (``gcs/cli.py``): ``add_parser(subparsers)`` and ``run(args)``. Exit codes follow
``gcs``: 0 done (whatever the numbers), 2 bad input (scenario, design file, options).
"""

from __future__ import annotations

import sys
from pathlib import Path

from gcs.errors import GcsError, os_error_text

__all__ = ["add_parser", "run", "paper", "montecarlo", "controllers_for", "PAPER_SCENARIO"]

PAPER_SCENARIO = "paper_staircase"


def add_parser(subparsers):
    """Add ``bench`` (with ``paper`` and ``montecarlo``) to an argparse sub-parser collection."""
    p = subparsers.add_parser("bench", help="offline benchmarks: the seed paper's comparison, Monte Carlo")
    sub = p.add_subparsers(dest="bench", metavar="BENCH", parser_class=type(p))
    pp = sub.add_parser("paper", help="default loop vs robust vs preview on identical runs (table, plots)")
    _common(pp)
    pp.add_argument("--out", default="bench-paper", metavar="DIR", help="directory for the PNG plots")
    mc = sub.add_parser("montecarlo", help="a seeded Monte Carlo campaign (in-process or on Dask)")
    _common(mc)
    mc.add_argument("--runs", type=int, default=None, help="realisations (default: the scenario's)")
    mc.add_argument("--seed", type=int, default=None, help="campaign seed (default: the scenario's)")
    mc.add_argument("--controller", choices=("robust", "robust-2dof", "robust-cascade", "default", "preview"),
                    default="robust")
    mc.add_argument("--chunk", type=int, default=125, help="runs per batch / Dask task")
    mc.add_argument("--dask", action="store_true", help="run the chunks on a Dask LocalCluster")
    mc.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    mc.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="an existing Dask scheduler to scale out to (implies --dask)")
    mc.add_argument("--out", default=None, metavar="DIR", help="write the histogram PNG here")
    return p


def _common(p):
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="shipped scenario name or a scenario JSON file")
    p.add_argument("--redesign", action="store_true",
                   help="redo the identification flight and the synthesis instead of the cached design")
    p.add_argument("--design", default=None, metavar="FILE", help="a design file (default: the packaged one)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="fly only the first S seconds of the scenario")


def _scenario(args):
    import dataclasses

    from .errors import VerifyError
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario or PAPER_SCENARIO)
    if args.duration is not None:
        if not 0.0 < args.duration <= scenario.duration:
            raise VerifyError(f"--duration must be in (0, {scenario.duration:g}] s, got {args.duration:g}")
        scenario = dataclasses.replace(scenario, duration=args.duration)
    return scenario


def controllers_for(args, scenario):
    """(default, robust, robust 2-DOF, robust cascade, preview Np 600, preview tuned, preview +
    Kalman) and the design record."""
    from .controllers import DefaultLoop
    from .design import paper_controllers

    ctrls, design = paper_controllers(redo=args.redesign, design_path=args.design, airspeed=scenario.airspeed)
    return (DefaultLoop(),) + tuple(ctrls), design


def paper(args) -> dict:
    """Run the comparison; prints the table and claims, writes the plots; returns the figures."""
    from .paper import acceptance, as_json, compare, format_table
    from .plots import comparison_figures

    scenario = _scenario(args)
    ctrls, design = controllers_for(args, scenario)
    print(f"scenario {scenario.name} ({scenario.source}): {scenario.duration:g} s at {scenario.airspeed:g} m/s")
    if scenario.gust is not None:
        print("  gust: " + scenario.gust.describe(scenario.airspeed))
    if scenario.noise is not None:
        print("  noise: " + scenario.noise.describe())
    print(f"  elevator limit +-{scenario.actuators.elevator_limit:g} rad; design: {design.source}")
    cmp = compare(scenario, ctrls)
    print(format_table(cmp))
    claims = acceptance(cmp, elevator_limit=scenario.actuators.elevator_limit)
    for claim, holds, numbers in claims:
        print(f"  [{'yes' if holds else 'NO '}] {claim}: {numbers}")
    paths = comparison_figures(cmp, args.out, scenario.actuators.elevator_limit)
    print("plots: " + ", ".join(str(p) for p in paths))
    return dict(figures=as_json(cmp), claims=[(c, bool(h), n) for c, h, n in claims],
                plots=[str(p) for p in paths], walls={r.controller: r.wall for r in cmp.rows})


def montecarlo(args) -> dict:
    """Run a campaign; prints percentiles; returns the statistics."""
    from .montecarlo import Campaign, run_dask, run_inprocess
    from .plots import histogram_figure

    scenario = _scenario(args)
    ctrls, _design = controllers_for(args, scenario)
    ctrl = {"default": ctrls[0], "robust": ctrls[1], "robust-2dof": ctrls[2], "robust-cascade": ctrls[3],
            "preview": ctrls[4]}[args.controller]
    runs = args.runs if args.runs is not None else scenario.monte_carlo.runs
    campaign = Campaign(scenario, ctrl, runs, seed=args.seed)
    if args.dask or args.scheduler:
        res = run_dask(campaign, scheduler=args.scheduler, workers=args.workers, chunk=args.chunk)
    else:
        res = run_inprocess(campaign, chunk=args.chunk)
    stats = res.statistics()
    print(f"{runs} runs of {scenario.name} flown by {ctrl.name}: {res.mode}, {res.chunks} chunk(s), "
          f"{res.wall:.1f} s")
    for name, s in stats.items():
        if s.get("finite"):
            print(f"  {name:20s} p50 {s['p50']:9.3f}  p95 {s['p95']:9.3f}  p99 {s['p99']:9.3f}  "
                  f"max {s['max']:9.3f}" + (f"  ({s['nonfinite']} not finite)" if s["nonfinite"] else ""))
    out = dict(stats=stats, wall=res.wall, mode=res.mode)
    if scenario.reference.kind == "terrain_route":
        floor = scenario.reference.route["clearance_m"]
        ok = float((res.figures["min_clearance"] >= floor).mean())
        print(f"  clearance >= {floor:g} m in {100 * ok:.1f} % of runs")
        out["clearance_ok_fraction"] = ok
    if args.out:
        path = histogram_figure(res.figures, Path(args.out) / f"montecarlo_{scenario.name}.png",
                                f"{runs} runs, {ctrl.name}")
        print(f"histogram: {path}")
    return out


def run(args) -> int:
    """Execute ``gcs bench``; returns the exit code."""
    try:
        if args.bench == "paper":
            paper(args)
        elif args.bench == "montecarlo":
            montecarlo(args)
        else:
            print("gcs bench: choose paper or montecarlo", file=sys.stderr)
            return 2
    except GcsError as exc:
        print(f"gcs bench: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"gcs bench: {os_error_text(exc)}", file=sys.stderr)
        return 2
    return 0


