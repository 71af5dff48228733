"""``gcs ident LOG --input NAME --output NAME ...``: identify a model from a flight log.

`add_parser` registers the sub-command; `run` returns a process exit code (0 done,
1 the data cannot give a model, 2 bad arguments) and prints one-line errors, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys

from gcs.errors import GcsError
from gcs.ident.errors import IdentError
from gcs.ident.model_file import write_model
from gcs.ident.pipeline import METHODS, IdentRequest, identify
from gcs.ident.report import summary_text, write_report
from gcs.ident.segments import parse_range, parse_ranges

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``ident`` sub-command to an ``argparse`` sub-parsers object."""
    p = subparsers.add_parser("ident", help="identify a model from a flight log (.bin, .tlog, .ulg, .csv)",
                              description=__doc__.splitlines()[0])
    p.add_argument("log", help="log file")
    p.add_argument("--input", required=True, help="input signal name(s), comma separated (e.g. RCOU.C1)")
    p.add_argument("--output", required=True, help="output signal name(s), comma separated (e.g. RATE.R)")
    p.add_argument("--instrument", help="closed loop: reference signal(s), one per input, comma separated "
                                        "(e.g. SIDD.Targ, the injected excitation), for the joint input-output "
                                        "estimate instead of the direct one")
    p.add_argument("--segment", help="time range(s) T0:T1[,T2:T3...] (s) instead of the detected excitation")
    p.add_argument("--band", help="frequency band F0:F1 (Hz)")
    p.add_argument("--method", choices=METHODS, default="freq")
    p.add_argument("--orders", help="freq: NUM,DEN; bj: NB,NC,ND,NF,NK")
    p.add_argument("--no-delay", action="store_true", help="do not fit a time delay")
    p.add_argument("--rate", type=float, default=100.0, help="analysis sample rate (Hz)")
    p.add_argument("--cutoff", type=float, help="zero-phase low-pass (Hz) on inputs and outputs alike")
    p.add_argument("--actuator", help="greybox: known servo WN,ZETA (rad/s, -)")
    p.add_argument("--windows", help="spectral windows: lengths in s (30,20,10) or 'band' (half the record "
                                     "down to two periods of the band's lowest frequency)")
    p.add_argument("--nominal-orders", help="freq/bj with several segments: NUM,DEN of the nominal model "
                                            "(default the member orders)")
    p.add_argument("--weight-order", type=int, default=2, help="pole/zero pairs of W2hat (default 2)")
    p.add_argument("--no-uncertainty", action="store_true",
                   help="do not derive nominal + W2hat from several segments")
    p.add_argument("--out", help="model JSON file to write")
    p.add_argument("--report", help="directory for the Markdown report and plots")
    p.set_defaults(func=run)
    return p


def _ints(text, n, what):
    try:
        vals = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{what} must be {n} comma-separated integers, got {text!r}") from None
    if len(vals) != n:
        raise ValueError(f"{what} must be {n} comma-separated integers, got {text!r}")
    return vals


def _request(args) -> IdentRequest:
    import math

    band = None
    if args.band:
        f0, f1 = parse_range(args.band, "--band")
        if f0 <= 0:
            raise ValueError("--band must start above 0 Hz")
        band = (2 * math.pi * f0, 2 * math.pi * f1)
    orders = ()
    if args.orders:
        orders = _ints(args.orders, 2 if args.method == "freq" else 5, "--orders")
    actuator = None
    if args.actuator:
        try:
            wn, zeta = (float(v) for v in args.actuator.split(","))
        except ValueError:
            raise ValueError(f"--actuator must be WN,ZETA, got {args.actuator!r}") from None
        actuator = (wn, zeta)
    windows = None
    if args.windows:
        if args.windows.strip() == "band":
            windows = "band"
        else:
            try:
                windows = tuple(float(v) for v in args.windows.split(","))
            except ValueError:
                raise ValueError(f"--windows must be lengths in s or 'band', got {args.windows!r}") from None
            if not all(math.isfinite(w) and w > 0 for w in windows):
                raise ValueError(f"--windows must be positive lengths in s, got {args.windows!r}")
    nominal_orders = _ints(args.nominal_orders, 2, "--nominal-orders") if args.nominal_orders else None
    if args.weight_order < 1:
        raise ValueError("--weight-order must be at least 1")
    return IdentRequest(inputs=tuple(s.strip() for s in args.input.split(",")),
                        outputs=tuple(s.strip() for s in args.output.split(",")),
                        segment=parse_ranges(args.segment, "--segment") if args.segment else None,
                        band=band, method=args.method, orders=orders, delay=not args.no_delay,
                        rate_hz=args.rate, cutoff_hz=args.cutoff, actuator=actuator, windows=windows,
                        uncertainty=not args.no_uncertainty, nominal_orders=nominal_orders,
                        weight_order=args.weight_order,
                        instrument=tuple(s.strip() for s in args.instrument.split(",")) if args.instrument else None)


def run(args) -> int:
    """Run ``gcs ident``; returns the exit code."""
    from gcs.logs import read_log

    try:
        request = _request(args)
    except ValueError as exc:
        print(f"gcs ident: {exc}", file=sys.stderr)
        return 2
    try:
        table = read_log(args.log)
        result = identify(table, request)
        if args.out:
            write_model(args.out, result.model)
        if args.report:
            write_report(result, args.report, uncertainty=result.uncertainty)
    except (IdentError, GcsError, ValueError, OSError) as exc:
        print(f"gcs ident: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug of ours: still one line, never a traceback
        print(f"gcs ident: internal error ({type(exc).__name__}: {exc})", file=sys.stderr)
        return 1
    print(summary_text(result))
    return 0
