"""The seed paper's comparison: every controller on identical runs, with and without disturbance.

:func:`compare` flies each controller through the scenario twice — calm air with a
perfect altitude measurement, then with the scenario's gust and measurement noise —
on the same realisation (the nominal airframe, the same noise stream for every
controller: run 0's seed), and keeps the figures and the traces. :func:`format_table`
prints them; :func:`acceptance` states the issue's claims against the numbers, whatever
they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .batchsim import simulate
from .build import build_setup, draws

__all__ = ["Row", "Comparison", "compare", "format_table", "acceptance", "COLUMNS"]

COLUMNS = (("max_error", "max|e| m", "{:.2f}"), ("rms_error", "RMS e m", "{:.3f}"),
           ("max_elevator", "max|de| rad", "{:.3f}"), ("saturated_time", "de sat s", "{:.2f}"),
           ("pitch_limited_time", "pitch@lim s", "{:.1f}"), ("recovery_time", "recovery s", "{:.2f}"),
           ("min_clearance", "min clear m", "{:.1f}"))


@dataclass
class Row:
    controller: str
    kind: str
    disturbance: bool
    figures: dict
    trace: dict
    wall: float


@dataclass
class Comparison:
    scenario: object
    rows: list = field(default_factory=list)
    min_clearance: float | None = None

    def row(self, kind_or_name, disturbance):
        for r in self.rows:
            if (r.kind == kind_or_name or r.controller == kind_or_name) and r.disturbance == disturbance:
                return r
        raise KeyError(kind_or_name)


def compare(scenario, controllers, seed=None, parallel=None, conditions=(False, True)) -> Comparison:
    """Fly every controller of ``controllers`` on the scenario (nominal airframe, run 0's noise)."""
    import time

    out = Comparison(scenario)
    built = {d: build_setup(scenario, disturbance=d) for d in conditions}
    realisation = draws(scenario, [0], seed=seed, vary=False)
    for disturbance in conditions:
        b = built[disturbance]
        out.min_clearance = b.min_clearance
        for ctrl in controllers:
            start = time.perf_counter()
            res = simulate(b.setup, ctrl, realisation, trace=[0], parallel=parallel)
            figs = {k: float(v[0]) for k, v in res.figures.items()}
            out.rows.append(Row(ctrl.name, ctrl.kind, disturbance, figs, res.traces[0],
                                time.perf_counter() - start))
    return out


def _cell(fmt, v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "not back"
    return fmt.format(v)


def format_table(cmp: Comparison) -> str:
    """The figures as a fixed-width table (one line per controller and condition)."""
    cols = [c for c in COLUMNS if c[0] != "min_clearance" or cmp.min_clearance is not None]
    w = max([32] + [len(r.controller) for r in cmp.rows])
    head = f"{'controller':{w}s} {'disturbance':12s} " + " ".join(f"{c[1]:>11s}" for c in cols)
    lines = [head, "-" * len(head)]
    for r in cmp.rows:
        cond = "gust+noise" if r.disturbance else "none"
        lines.append(f"{r.controller:{w}s} {cond:12s} "
                     + " ".join(f"{_cell(c[2], r.figures.get(c[0])):>11s}" for c in cols))
    return "\n".join(lines)


def acceptance(cmp: Comparison, limit: float = 10.0, elevator_limit: float = 0.6) -> list[tuple[str, bool, str]]:
    """The issue's claims as (claim, holds, the numbers behind it), for every robust law flown.

    Each robust (``SSC_*``-form) controller of the comparison — the 1-DOF law, the
    2-DOF one with the climb-rate feed-forward and the cascade with the inner
    climb-rate loop — is held against every claim on its own;
    the first claim of the first robust controller is the headline.
    """
    out = []
    robust = [r.controller for r in cmp.rows if r.kind == "statespace" and r.disturbance]
    for name in robust:
        out += _claims(cmp, name, limit, elevator_limit)
    return out


def _claims(cmp, name, limit, elevator_limit):
    out = []
    label = "robust" if name.startswith("robust (") else name
    close_m = 1.0       # "close": within a metre of max |e| (the staircase's steps are 20 m)
    f = cmp.row(name, True).figures
    out.append((f"{label} max |e| < {limit:g} m with gust and noise", f["max_error"] < limit,
                f"{f['max_error']:.2f} m"))
    out.append((f"{label} |de| <= {elevator_limit:g} rad throughout", f["max_elevator"] <= elevator_limit + 1e-9,
                f"max {f['max_elevator']:.3f} rad, {f['saturated_time']:.2f} s at the limit"))
    previews = [r for r in cmp.rows if r.kind == "preview" and r.disturbance and "Kalman" not in r.controller]
    for p in previews:
        out.append((f"{label} max |e| below {p.controller}'s with gust and noise",
                    f["max_error"] < p.figures["max_error"],
                    f"{f['max_error']:.2f} vs {p.figures['max_error']:.2f} m"))
    try:
        calm = cmp.row(name, False).figures
    except KeyError:
        calm = None
    for p in (r for r in cmp.rows if calm is not None and r.kind == "preview" and not r.disturbance
              and "Kalman" not in r.controller):
        close = p.figures["max_error"] <= calm["max_error"] + close_m
        out.append((f"without disturbance {p.controller} tracks better than or close to "
                    f"(within {close_m:g} m) {label}",
                    close, f"max {p.figures['max_error']:.2f} vs {calm['max_error']:.2f} m, RMS "
                           f"{p.figures['rms_error']:.3f} vs {calm['rms_error']:.3f} m"))
    if cmp.min_clearance is not None:
        out.append((f"{label} clearance never below {cmp.min_clearance:g} m (nominal run, gust and noise)",
                    f["min_clearance"] >= cmp.min_clearance, f"min {f['min_clearance']:.1f} m"))
    return out


def as_json(cmp: Comparison) -> dict:
    """Figures keyed by controller and condition (for the bench's JSON line)."""
    out = {}
    for r in cmp.rows:
        key = f"{r.controller} | {'gust+noise' if r.disturbance else 'none'}"
        out[key] = {k: (None if isinstance(v, float) and not math.isfinite(v) else round(v, 4))
                    for k, v in r.figures.items()}
    return out
