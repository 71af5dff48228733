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
``autopilot --frame plane --airborne --terrain 3``
    Seeded terrain under the plane, held on board as its terrain database: missions
    in MAV_FRAME_GLOBAL_TERRAIN_ALT fly above it (``gcs route plan`` writes them).
``autopilot --frame heli --count 10 --sysid-base 1``
    Ten helicopters in one process (system ids 1..10) on a 10 m grid, vehicle i
    listening on ``udpin:127.0.0.1:14560+i`` (``--port-base``); ``--shared-port`` puts
    them all on one port, routed by system id; ``--placement FILE`` (.csv/.json) places
    them. Swarm mode flies at ``--control-rate 50`` with ``--estimator complementary``
    and streams positions at ``--position-rate 10`` (see autopilot/swarm.py).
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
    parser.add_argument("--terrain", type=_seed, metavar="SEED",
                        help="simulated terrain of this seed under the vehicle, loaded as the "
                             "on-board terrain database (terrain-frame missions; default: none)")
    parser.add_argument("--duration", type=_positive_float, metavar="S",
                        help="stop after S simulated seconds (default: run until interrupted)")
    swarm = parser.add_argument_group("swarm (many vehicles in one process)")
    swarm.add_argument("--count", type=_count, default=1, metavar="N",
                       help="number of vehicles (default 1); vehicle i has system id K+i")
    swarm.add_argument("--sysid-base", type=_sysid, metavar="K",
                       help="system id of the first vehicle (default --sysid)")
    swarm.add_argument("--port-base", type=_port, default=14560, metavar="P",
                       help="swarm without --mavlink: vehicle i listens on udpin:127.0.0.1:P+i "
                            "(default 14560); with --shared-port all on P")
    swarm.add_argument("--shared-port", action="store_true",
                       help="one socket per connection for all vehicles, routed by system id")
    place = swarm.add_mutually_exclusive_group()
    place.add_argument("--grid-spacing", type=_positive_float, default=10.0, metavar="M",
                       help="grid placement: metres between neighbours (default 10)")
    place.add_argument("--placement", metavar="FILE",
                       help=".csv/.json of sysid,north,east[,alt][,heading] or sysid,lat,lon,alt[,heading]")
    swarm.add_argument("--control-rate", type=_positive_float, metavar="HZ",
                       help="flight-code rate (default 100; swarm 50)")
    swarm.add_argument("--estimator", choices=("param", "complementary", "ekf", "hinf"),
                       help="estimator (default: AHRS_EKF_TYPE; swarm: complementary)")
    swarm.add_argument("--position-rate", type=_positive_float, metavar="HZ",
                       help="default GLOBAL_POSITION_INT rate (default 5; swarm 10)")
    return parser


def _int_in(lo: int, hi: int, what: str):
    """An argparse type: a whole number in lo..hi, named ``what`` in the error."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{what} must be {lo}..{hi}, got {value}")
        return value
    return parse


_count = _int_in(1, 255, "vehicle count")
_port = _int_in(1, 65535, "port")


def _swarm_mode(args) -> bool:
    return args.count > 1 or args.shared_port or args.placement is not None


def _run_swarm(args, parser) -> int:
    """``--count N`` / ``--shared-port`` / ``--placement``: many vehicles in one process."""
    from autopilot.runner import DEFAULT_HOME
    from autopilot.swarm import Swarm, SwarmConfigError, swarm_config_from

    if args.signing_key:
        parser.error("--signing-key is for one vehicle; a swarm has no per-vehicle key files yet")
    if args.terrain is not None:
        parser.error("--terrain is for one vehicle")
    base = args.sysid_base if args.sysid_base is not None else args.sysid
    links = tuple(args.mavlink) if args.mavlink else (f"udpin:127.0.0.1:{args.port_base}",)
    try:
        config = swarm_config_from(
            args.placement, frame=args.frame, count=args.count, sysid_base=base,
            grid_spacing=args.grid_spacing, links=links, shared_port=args.shared_port,
            home=args.home or DEFAULT_HOME, speedup=args.speedup, lockstep=args.lockstep,
            seed=args.seed, wind=args.wind, airborne=args.airborne,
            estimator=args.estimator or "complementary", control_rate=args.control_rate or 50.0,
            position_rate=args.position_rate or 10.0, params_template=args.params,
            log_dir=None if args.no_logs else args.log_dir)
        if args.placement is not None and args.count > 1 and args.count != config.size:
            raise SwarmConfigError(f"--count {args.count} but {args.placement} places {config.size} vehicles")
    except ValueError as exc:  # SwarmConfigError: ids, ports, placement file
        print(f"autopilot: error: {exc}", file=sys.stderr)
        return 2
    swarm = _built(lambda: Swarm(config))
    if swarm is None:
        return 2
    ids = swarm.sysids
    where = "shared " + ", ".join(links) if args.shared_port else ", ".join(
        links if len(ids) == 1 else [f"{c} (+i)" if c.split(":")[0] in ("udpin", "udp", "tcpin") else c
                                     for c in links])
    return _serve(swarm, args.duration, f"{len(ids)} {args.frame} vehicles, sysid {ids[0]}..{ids[-1]} "
                                         f"on {where} ({_timing(args)})")


def _timing(args) -> str:
    return "lockstep" if args.lockstep else f"x{args.speedup:g}"


def _built(build):
    """``build()``, or None after printing why it failed in one line (no traceback)."""
    from autopilot.params import ParamError

    try:
        return build()
    except (ValueError, ParamError, OSError) as exc:
        # Config, link, parameter-file and socket errors.
        print(f"autopilot: error: {exc}", file=sys.stderr)
        return None


def _serve(target, duration, banner: str) -> int:
    """Announce ``target`` (a Runner or a Swarm), run it until done or SIGINT/SIGTERM, close it."""
    stop = {"flag": False}

    def _request_stop(signum, frame):
        stop["flag"] = True

    # handlers first: whoever reads the banner may signal at once, and must get a clean stop
    previous = {sig: signal.signal(sig, _request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    for warning in target.warnings:
        print(f"autopilot: warning: {warning}", file=sys.stderr)
    print(f"autopilot: {banner}", file=sys.stderr)
    try:
        target.run(duration=duration, should_stop=lambda: stop["flag"])
    finally:
        target.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print(f"autopilot: stopped at t={target.time:.1f} s", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``autopilot`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.airborne and args.frame != "plane":
        parser.error("--airborne is only for --frame plane")
    if args.speedup > 1000.0:
        parser.error("--speedup must be at most 1000")
    if _swarm_mode(args):
        return _run_swarm(args, parser)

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
                         airborne=args.airborne, log_dir=log_dir, signing_key=args.signing_key,
                         terrain=args.terrain)
    for key in ("control_rate", "estimator", "position_rate"):  # only when given
        if getattr(args, key) is not None:
            config_kwargs[key] = getattr(args, key)
    runner = _built(lambda: Runner(RunnerConfig(**config_kwargs)))
    if runner is None:
        return 2
    return _serve(runner, args.duration, f"{args.frame} sysid {args.sysid} on {', '.join(links)} "
                                         f"({_timing(args)})" + (f", logs in {log_dir}" if log_dir else ""))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
