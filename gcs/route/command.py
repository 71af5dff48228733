"""``gcs route plan|check``: terrain routes as QGC ``.plan`` files, offline.

``gcs route plan --terrain-seed 9 --from LAT,LON [--via LAT,LON ...] --to LAT,LON
--clearance 60 --out route.plan``
    Plans straight legs over the seeded terrain (`gcs.route.planner`), smooths them
    (`gcs.route.smoother`) and writes terrain-frame mission items (`gcs.route.mission`).
    The terrain is the one ``autopilot --terrain SEED`` flies over (same seed, centred on
    the same home).
``gcs route check route.plan --terrain-seed 9 [--clearance 60] [--every 100]``
    Prints the clearance profile of the lines a plane flies between the plan's items:
    per leg the lowest height above the terrain below and where, optionally a sample
    every ``--every`` metres, then the minimum. Exit 1 if it is below ``--clearance``.

Wire-up in ``gcs/cli.py``: ``add_parser(subparsers)``; each action sets its own ``func``.
Bad input (arguments, files, impossible routes) raises `gcs.errors.RouteError` or
`gcs.errors.FileFormatError`, which ``gcs`` reports on one line with exit code 2.
"""

import math
import sys

import numpy as np

from gcs.errors import RouteError
from gcs.files.plan import read_plan, write_plan
from gcs.link.codec import mavlink
from gcs.route.mission import DEFAULT_LOITER_RADIUS, DEFAULT_SPACING, TERRAIN_FRAME, route_plan
from gcs.route.planner import plan_route
from gcs.route.smoother import smooth_route
from gcs.route.spec import RouteSpec

__all__ = ["add_parser", "run_plan", "run_check", "flown_profile"]

_TERRAIN_FRAMES = (TERRAIN_FRAME, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
_RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_ABSOLUTE_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)
_CHECK_STEP = 5.0  # m between clearance samples along the flown lines


def _home_default():
    from sim.geodesy import DEFAULT_HOME

    return (math.degrees(DEFAULT_HOME.lat), math.degrees(DEFAULT_HOME.lon), DEFAULT_HOME.alt)


def _numbers(text, count, what):
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise RouteError(f"expected {count} comma-separated numbers, got {text!r}", what)
    return values


def _lat_lon(text, what):
    lat, lon = _numbers(text, 2, what)
    if not (-89.0 <= lat <= 89.0 and -180.0 <= lon <= 180.0):
        raise RouteError(f"{text!r} is not a latitude,longitude in degrees", what)
    return lat, lon


def add_parser(subparsers):
    """Add ``route plan`` and ``route check`` to an argparse sub-parser collection."""
    p = subparsers.add_parser("route", help="plan or check a terrain-following route (.plan)")
    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p))
    defaults = RouteSpec()

    def terrain_options(q):
        q.add_argument("--terrain-seed", type=int, required=True, metavar="SEED",
                       help="seed of the simulated terrain (as autopilot --terrain SEED)")
        q.add_argument("--home", default=None, metavar="LAT,LON,ALT",
                       help="where the terrain is centred (default: the emulator's home)")

    plan = sub.add_parser("plan", help="plan, smooth and write a terrain-frame mission")
    terrain_options(plan)
    plan.add_argument("--from", dest="start", required=True, metavar="LAT,LON")
    plan.add_argument("--via", action="append", default=[], metavar="LAT,LON",
                      help="intermediate goal (repeatable, in order)")
    plan.add_argument("--to", dest="goal", required=True, metavar="LAT,LON")
    plan.add_argument("--clearance", type=float, default=defaults.clearance_m, metavar="M",
                      help=f"minimum height above terrain (default {defaults.clearance_m:g})")
    plan.add_argument("--margin", type=float, default=defaults.margin_m, metavar="M",
                      help=f"tracking allowance added when planning (default {defaults.margin_m:g})")
    plan.add_argument("--ceiling", type=float, default=defaults.ceiling_m, metavar="M",
                      help=f"highest altitude above home's level (default {defaults.ceiling_m:g})")
    plan.add_argument("--speed", type=float, default=defaults.speed_m_s, metavar="M/S")
    plan.add_argument("--max-climb", type=float, default=defaults.max_climb_m_s, metavar="M/S")
    plan.add_argument("--max-descent", type=float, default=defaults.max_descent_m_s, metavar="M/S")
    plan.add_argument("--corridor", type=float, default=defaults.corridor_m, metavar="M",
                      help=f"half-width of the terrain corridor (default {defaults.corridor_m:g})")
    plan.add_argument("--spacing", type=float, default=DEFAULT_SPACING, metavar="M",
                      help=f"longest distance between mission waypoints (default {DEFAULT_SPACING:g})")
    plan.add_argument("--loiter-radius", type=float, default=DEFAULT_LOITER_RADIUS, metavar="M")
    plan.add_argument("--out", required=True, metavar="FILE.plan")
    plan.set_defaults(func=run_plan)

    check = sub.add_parser("check", help="print the clearance profile of a .plan over the terrain")
    check.add_argument("plan")
    terrain_options(check)
    check.add_argument("--clearance", type=float, default=None, metavar="M",
                       help="fail (exit 1) if the profile goes below this height above terrain")
    check.add_argument("--every", type=float, default=None, metavar="M",
                       help="also print a sample every M metres along the track")
    check.set_defaults(func=run_check)
    return p


def _terrain_and_home(args):
    from sim.errors import SimConfigError
    from sim.geodesy import GeodeticPoint
    from sim.terrain import Terrain

    if args.terrain_seed < 0:
        raise RouteError(f"must be >= 0, got {args.terrain_seed}", "--terrain-seed")
    home = _numbers(args.home, 3, "--home") if args.home is not None else _home_default()
    try:
        point = GeodeticPoint(lat=math.radians(home[0]), lon=math.radians(home[1]), alt=home[2])
    except SimConfigError as exc:
        raise RouteError(str(exc), "--home") from None
    return Terrain(seed=args.terrain_seed), home, point


def run_plan(args):
    """``gcs route plan``: returns the exit code; nothing is written on a bad input."""
    from sim.geodesy import lla_to_ned

    terrain, home, point = _terrain_and_home(args)
    corners = [_lat_lon(args.start, "--from")] + [_lat_lon(v, "--via") for v in args.via] \
        + [_lat_lon(args.goal, "--to")]
    points = []
    for lat, lon in corners:
        n, e, _ = lla_to_ned(math.radians(lat), math.radians(lon), home[2], point)
        points.append((float(n), float(e)))
    spec = RouteSpec(clearance_m=args.clearance, margin_m=args.margin, ceiling_m=args.ceiling,
                     speed_m_s=args.speed, max_climb_m_s=args.max_climb, max_descent_m_s=args.max_descent,
                     corridor_m=args.corridor)
    trajectory = smooth_route(plan_route(terrain, points, spec))
    plan = route_plan(trajectory, terrain, home, spacing_m=args.spacing, loiter_radius_m=args.loiter_radius)
    write_plan(args.out, plan)
    waypoints = sum(1 for it in plan.items if it.command == mavlink.MAV_CMD_NAV_WAYPOINT)
    print(f"route of {trajectory.route.length:.0f} m, {trajectory.duration:.0f} s at {spec.speed_m_s:g} m/s: "
          f"altitude {trajectory.altitude.min():.0f}..{trajectory.altitude.max():.0f} m, lowest "
          f"{np.min(trajectory.altitude - trajectory.floor) + spec.floor_m:.1f} m above the corridor's terrain")
    print(f"wrote {args.out} ({waypoints} terrain-frame waypoints + speed and loiter items)")
    return 0


def flown_profile(items, terrain, home):
    """Clearance along the straight lines between a mission's NAV items (terrain NED frame).

    Parameters
    ----------
    items : list of gcs.mission_item.MissionItem
        Without home; NAV items in global frames count (terrain frames take the terrain
        at the item, relative frames home's level, absolute frames AMSL). A loiter counts
        as its centre (`gcs.route.mission` sets its height for the whole circle).
    terrain : sim.terrain.Terrain
    home : (lat_deg, lon_deg, alt_amsl)

    Returns
    -------
    list of dict
        One per leg: ``leg`` (item seq pair), ``distance``, ``north``, ``east``,
        ``altitude`` and ``clearance`` arrays (m).
    """
    from sim.geodesy import GeodeticPoint, lla_to_ned

    point = GeodeticPoint(lat=math.radians(home[0]), lon=math.radians(home[1]), alt=home[2])
    corners = []
    for it in items:
        if not (mavlink.MAV_CMD_NAV_WAYPOINT <= it.command <= mavlink.MAV_CMD_NAV_LOITER_TIME):
            continue
        n, e, _ = lla_to_ned(math.radians(it.x), math.radians(it.y), home[2], point)
        n, e = float(n), float(e)
        if it.frame in _TERRAIN_FRAMES:
            h = float(terrain.height(n, e)) + it.z
        elif it.frame in _RELATIVE_FRAMES:
            h = it.z
        elif it.frame in _ABSOLUTE_FRAMES:
            h = it.z - home[2]
        else:
            raise RouteError(f"item {it.seq}: frame {it.frame} has no altitude over terrain", "plan")
        corners.append((it.seq, n, e, h))
    if len(corners) < 2:
        raise RouteError("the plan has fewer than two NAV items with positions", "plan")
    legs, start = [], 0.0
    for (sa, na, ea, ha), (sb, nb, eb, hb) in zip(corners[:-1], corners[1:]):
        length = math.hypot(nb - na, eb - ea)
        f = np.linspace(0.0, 1.0, max(2, int(math.ceil(length / _CHECK_STEP)) + 1))
        north, east, alt = na + f * (nb - na), ea + f * (eb - ea), ha + f * (hb - ha)
        legs.append(dict(leg=(sa, sb), distance=start + f * length, north=north, east=east, altitude=alt,
                         clearance=alt - terrain.height(north, east)))
        start += length
    return legs


def run_check(args):
    """``gcs route check``: prints the profile; 1 if below ``--clearance``, else 0."""
    terrain, home, _ = _terrain_and_home(args)
    plan = read_plan(args.plan)
    if args.every is not None and not (math.isfinite(args.every) and args.every > 0.0):
        raise RouteError(f"must be a positive number of metres, got {args.every}", "--every")
    legs = flown_profile(plan.items, terrain, home)
    print(f"{'leg':>9} {'from m':>7} {'to m':>7} {'min clearance m':>16} {'at m':>7}")
    for leg in legs:
        k = int(np.argmin(leg["clearance"]))
        print(f"{leg['leg'][0]:>4}-{leg['leg'][1]:<4} {leg['distance'][0]:7.0f} {leg['distance'][-1]:7.0f} "
              f"{leg['clearance'][k]:16.1f} {leg['distance'][k]:7.0f}")
    distance = np.concatenate([leg["distance"] for leg in legs])
    clear = np.concatenate([leg["clearance"] for leg in legs])
    altitude = np.concatenate([leg["altitude"] for leg in legs])
    if args.every is not None:
        print(f"{'distance m':>10} {'altitude m':>10} {'terrain m':>9} {'clearance m':>11}")
        for s in np.arange(0.0, distance[-1] + 1e-9, args.every):
            k = min(int(np.searchsorted(distance, s)), len(distance) - 1)
            print(f"{distance[k]:10.0f} {altitude[k]:10.1f} {altitude[k] - clear[k]:9.1f} {clear[k]:11.1f}")
    k = int(np.argmin(clear))
    verdict = ""
    code = 0
    if args.clearance is not None:
        ok = clear[k] >= args.clearance
        verdict = f" (minimum {args.clearance:g} m: {'ok' if ok else 'BELOW'})"
        code = 0 if ok else 1
    print(f"lowest clearance {clear[k]:.1f} m at {distance[k]:.0f} m along the track{verdict}")
    if code:
        print(f"gcs route: clearance {clear[k]:.1f} m below the minimum {args.clearance:g} m", file=sys.stderr)
    return code
