"""``autopilot``: run one simulated vehicle with its MAVLink endpoint.

Examples
--------
``autopilot --frame heli``
    A helicopter at PX4's SITL field, real time, MAVLink to 127.0.0.1:14550.
``autopilot --frame plane --airborne --speedup 5 --wind steady:5,270``
    A plane in level flight at 100 m, five times real time, in a west wind.
``autopilot --lockstep --mavlink udpin:127.0.0.1:14560 --mavlink udpout:127.0.0.1:14550``
    As fast as the host allows, on two links.
``autopilot --signing-key ~/.skyloop/vehicle1.key``
    MAVLink 2 signing with the key in that file (``gcs signing keygen`` makes one;
    ``gcs signing setup`` sends one, and the vehicle stores it there).
``autopilot --frame heli --log-dir ./logs``
    On-board DataFlash logs (one ``NNNNNNNN.BIN`` per arming) in ``./logs``; the
    default is ``skyloop-logs/<frame>-sysid<N>`` in the system's temporary directory.

Bad arguments give a one-line error and exit status 2; SIGINT and SIGTERM stop
the loop at the end of the current control period and close the links.
Nothing listens beyond loopback unless a connection string names another host.
"""

from __future__ import annotations

import argparse
import signal
import sys
from typing import Sequence

__all__ = ["main", "build_parser", "default_log_dir"]

DEFAULT_MAVLINK = "udpout:127.0.0.1:14550"


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def _sysid(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 1 <= value <= 255:
        raise argparse.ArgumentTypeError(f"system id must be 1..255, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError("seed must be >= 0")
    return value


def _home(text: str) -> tuple[float, float, float]:
    from autopilot.runner import parse_home

    try:
        return parse_home(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def default_log_dir(frame: str, sysid: int) -> str:
    """Where logs go without ``--log-dir``: per frame and system id, kept across runs."""
    import os
    import tempfile

    return os.path.join(tempfile.gettempdir(), "skyloop-logs", f"{frame}-sysid{sysid}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = argparse.ArgumentParser(
        prog="autopilot",
        description="Simulated ArduPilot-compatible helicopter or plane speaking MAVLink.")
    parser.add_argument("--frame", choices=("heli", "plane"), default="heli",
                        help="airframe (default heli)")
    parser.add_argument("--sysid", type=_sysid, default=1, help="MAVLink system id 1..255 (default 1)")
    parser.add_argument("--mavlink", action="append", metavar="CONN",
                        help=f"connection string, repeatable (default {DEFAULT_MAVLINK})")
    parser.add_argument("--home", type=_home, metavar="LAT,LON,ALT",
                        help="home: degrees, degrees, metres AMSL (default PX4's SITL field)")
    timing = parser.add_mutually_exclusive_group()
    timing.add_argument("--speedup", type=_positive_float, default=1.0, metavar="X",
                        help="simulated seconds per wall second (default 1: real time)")
    timing.add_argument("--lockstep", action="store_true",
                        help="run as fast as possible on the simulated clock")
    parser.add_argument("--params", metavar="FILE",
                        help=".param file loaded at start and updated on every change")
    parser.add_argument("--seed", type=_seed, default=0, help="sensor and turbulence seed (default 0)")
    parser.add_argument("--wind", default="", metavar="SPEC",
                        help="e.g. 'steady:5,270', 'dryden:light', 'steady:5,270+gust:3,50,20'")
    parser.add_argument("--airborne", action="store_true",
                        help="plane: start in level flight at 25 m/s, 100 m above home")
    logs = parser.add_mutually_exclusive_group()
    logs.add_argument("--log-dir", metavar="DIR",
                      help="on-board log directory (default: skyloop-logs/<frame>-sysid<N> in the "
                           "temporary directory)")
    logs.add_argument("--no-logs", action="store_true", help="write no on-board logs")
    parser.add_argument("--signing-key", metavar="FILE",
                        help="MAVLink 2 signing key file (mode 0600): used if it exists, written "
                             "by SETUP_SIGNING; signed packets only are then accepted")
    parser.add_argument("--duration", type=_positive_float, metavar="S",
                        help="stop after S simulated seconds (default: run until interrupted)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``autopilot`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.airborne and args.frame != "plane":
        parser.error("--airborne is only for --frame plane")
    if args.speedup > 1000.0:
        parser.error("--speedup must be at most 1000")

    from autopilot.params import ParamError
    from autopilot.runner import DEFAULT_HOME, Runner, RunnerConfig, parse_wind

    try:
        parse_wind(args.wind, args.frame)
    except ValueError as exc:
        parser.error(f"--wind: {exc}")
    links = tuple(args.mavlink) if args.mavlink else (DEFAULT_MAVLINK,)
    log_dir = None if args.no_logs else (args.log_dir or default_log_dir(args.frame, args.sysid))
    config_kwargs = dict(frame=args.frame, sysid=args.sysid, links=links,
                         home=args.home or DEFAULT_HOME, speedup=args.speedup, lockstep=args.lockstep,
                         params_path=args.params, seed=args.seed, wind=args.wind,
                         airborne=args.airborne, log_dir=log_dir, signing_key=args.signing_key)
    try:
        runner = Runner(RunnerConfig(**config_kwargs))
    except (ValueError, ParamError, OSError) as exc:
        # Config, link, parameter-file and socket errors: one line, no traceback.
        print(f"autopilot: error: {exc}", file=sys.stderr)
        return 2

    stop = {"flag": False}

    def _request_stop(signum, frame):
        stop["flag"] = True

    previous = {sig: signal.signal(sig, _request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    for warning in runner.warnings:
        print(f"autopilot: warning: {warning}", file=sys.stderr)
    mode = "lockstep" if args.lockstep else f"x{args.speedup:g}"
    print(f"autopilot: {args.frame} sysid {args.sysid} on {', '.join(links)} ({mode})"
          + (f", logs in {log_dir}" if log_dir else ""), file=sys.stderr)
    try:
        runner.run(duration=args.duration, should_stop=lambda: stop["flag"])
    finally:
        runner.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print(f"autopilot: stopped at t={runner.time:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
