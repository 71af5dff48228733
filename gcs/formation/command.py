"""``gcs formation``: leader–follower formation flight from the shell.

Examples
--------
Three helicopters follow a virtual leader around a figure-eight at 3 m/s::

    gcs formation --connect udpin:0.0.0.0:14550 --leader virtual --followers 2,3,4 \\
        --offsets "-5,-5,0;-5,5,0;-10,0,0" --path figure8:speed=3,size=30,alt=10 --takeoff 10

Helicopter 2 keeps 5 m behind and 5 m right of vehicle 1, whatever flies it::

    gcs formation --connect udpin:0.0.0.0:14550 --leader 1 --followers 2 \\
        --offsets "-5,5,0" --frame relative

Input that cannot work (duplicate or unknown ids, the leader among the followers,
offsets beyond FOLL_DIST_MAX, a bad path file) is refused in one line before any
vehicle is changed. The run ends after ``--duration`` simulated seconds or on Ctrl-C;
the leader then falls silent and the followers hold (helicopters after 3 s).
"""

import asyncio
import re
import sys

from gcs.formation.leader import DEFAULT_LEADER_SYSID
from gcs.formation.path import PathError, read_path
from gcs.formation.spec import FRAMES, FormationInputError, FormationSpec, parse_ids, parse_offsets
from gcs.link.url import parse_connection_string

__all__ = ["add_parser", "run", "build_spec", "FormationInputError", "PathError"]


def add_parser(subparsers):
    """Add ``formation`` to `subparsers` (its ``func`` is `run`)."""
    p = subparsers.add_parser("formation", help="leader-follower formation (virtual or real leader)")
    # offsets such as "-5,0,0;..." are values, not options (argparse knows only "-5")
    p._negative_number_matcher = re.compile(r"^-\d")
    p.add_argument("--connect", action="append", metavar="URL", required=True,
                   help="connection string (repeatable), e.g. udpin:0.0.0.0:14550")
    p.add_argument("--leader", required=True, metavar="ID|virtual",
                   help="system id of the leading vehicle, or 'virtual' for a moving reference")
    p.add_argument("--followers", required=True, metavar="IDS", help="e.g. 2,3 or 2-11")
    p.add_argument("--offsets", required=True, metavar="X,Y,Z;...",
                   help="FOLL_OFS_X,Y,Z per follower, m (north/fwd, east/right, down)")
    p.add_argument("--frame", choices=sorted(FRAMES), default="ned",
                   help="offsets in NED or relative to the leader's heading (FOLL_OFS_TYPE)")
    p.add_argument("--path", metavar="FILE|SHAPE",
                   help="virtual leader's path: .csv/.json waypoints or e.g. "
                        "figure8:speed=3,size=30,alt=10 (default figure8)")
    p.add_argument("--leader-sysid", type=int, default=DEFAULT_LEADER_SYSID,
                   help=f"virtual leader's system id (default {DEFAULT_LEADER_SYSID})")
    p.add_argument("--origin", metavar="LAT,LON,ALT",
                   help="virtual path origin (default: the first follower's home)")
    p.add_argument("--dist-max", type=float, default=None, metavar="M",
                   help="set FOLL_DIST_MAX (default: keep each vehicle's)")
    p.add_argument("--alt-type", type=int, choices=(0, 1), default=0,
                   help="FOLL_ALT_TYPE: 0 the leader's altitude AMSL (default: the separation "
                        "is physical), 1 its height above home read as above each follower's")
    p.add_argument("--takeoff", type=float, default=None, metavar="M",
                   help="arm and take off grounded followers to M m first")
    p.add_argument("--assemble", type=float, default=2.0, metavar="M",
                   help="virtual leader: wait at the start until every follower is within M m "
                        "of its place (default 2)")
    p.add_argument("--pos-p", type=float, default=None, metavar="1/S",
                   help="set FOLL_POS_P (position error to velocity; default: keep the vehicle's)")
    p.add_argument("--speedup", type=float, default=None, metavar="X",
                   help="the vehicles' speed-up (default: learnt from their time stamps)")
    p.add_argument("--rate", type=float, default=10.0, metavar="HZ",
                   help="leader broadcasts per simulated second (default 10)")
    forward = p.add_mutually_exclusive_group()
    forward.add_argument("--forward", dest="forward", action="store_true", default=None,
                         help="always forward a real leader's position to the followers")
    forward.add_argument("--no-forward", dest="forward", action="store_false",
                         help="never forward (the followers hear the leader themselves)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S simulated seconds (default: until Ctrl-C)")
    p.add_argument("--report", type=float, default=5.0, metavar="S",
                   help="print the followers' offset errors every S simulated seconds")
    p.add_argument("--wait", type=float, default=10.0, metavar="S",
                   help="how long to wait for the vehicles' heartbeats")
    p.add_argument("--tlog", metavar="PATH", help="write a .tlog (file or directory)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key file: sign everything, accept only verified")
    p.set_defaults(func=run, action="formation")
    return p


def build_spec(args):
    """The `FormationSpec` and path from parsed arguments (no I/O but the path file).

    Raises
    ------
    FormationInputError, FileFormatError, OSError
    """
    leader_text = str(args.leader).strip().lower()
    if leader_text == "virtual":
        leader, leader_sysid = None, args.leader_sysid
    else:
        ids = parse_ids(leader_text, "--leader")
        if len(ids) != 1:
            raise FormationInputError("--leader takes one system id or 'virtual'")
        leader = leader_sysid = ids[0]
    spec = FormationSpec(leader=leader, leader_sysid=leader_sysid,
                         followers=parse_ids(args.followers, "--followers"),
                         offsets=parse_offsets(args.offsets), frame=args.frame,
                         dist_max=args.dist_max, alt_type=args.alt_type, pos_p=args.pos_p)
    for name in ("speedup", "rate", "report", "wait", "duration", "takeoff", "assemble"):
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise FormationInputError(f"--{name} must be > 0")
    path = None
    if leader is None:
        path = read_path(args.path or "figure8")
    elif args.path:
        raise FormationInputError("--path is for --leader virtual only")
    return spec, path


def _origin(text):
    if text is None:
        return None
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise FormationInputError(f"--origin {text!r}: expected LAT,LON,ALT") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise FormationInputError(f"--origin {text!r}: latitude/longitude out of range")
    return lat, lon, alt


def run(args):
    """Run ``gcs formation``; returns the exit code (errors raise for `gcs.cli.main`)."""
    spec, path = build_spec(args)
    origin = _origin(args.origin)
    for url in args.connect:
        parse_connection_string(url)
    return asyncio.run(_fly(args, spec, path, origin))


async def _fly(args, spec, path, origin):
    from gcs.api import connect_async
    from gcs.formation.formation import Formation

    # no REQUEST_DATA_STREAM: raising every stream of a sped-up swarm floods this loop
    # and delays the leader; only a real leader's position is asked for (Formation.start)
    gs = await connect_async(args.connect, tlog=args.tlog, signing_key=args.signing_key,
                             stream_rate=None)
    formation, engaged = None, False
    try:
        formation = Formation(gs, spec, path=path, origin=origin, speedup=args.speedup,
                              rate=args.rate, forward=args.forward, note=_note)
        await formation.check(args.wait)
        engaged = True  # from here on the vehicles may have been changed
        await formation.start(takeoff=args.takeoff,
                              assemble=args.assemble if spec.leader is None else None)
        await _watch(formation, args.duration, args.report)
    finally:
        if formation is not None:
            await formation.stop()
        if engaged:
            _note("leader silent: the followers hold")
        await gs.close()
    return 0


async def _watch(formation, duration, report):
    clock = formation.clock
    start = clock.now()
    next_report = start + report
    while duration is None or clock.now() - start < duration:
        await asyncio.sleep(min(0.5, clock.wall_delay(0.5)))  # the report period, not a sync
        if clock.now() >= next_report:
            next_report += report
            _print_errors(clock.now() - start, formation.errors())
    _print_errors(clock.now() - start, formation.errors())


def _print_errors(t, errors):
    parts = [f"sys {s} {e.distance:.1f} m" if e is not None else f"sys {s} -"
             for s, e in errors.items()]
    print(f"t={t:.1f} s  offset error: " + ", ".join(parts), flush=True)


def _note(text):
    print(text, file=sys.stderr, flush=True)
