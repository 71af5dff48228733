"""The ``gcs`` command: mission and parameter work from the shell, or the app.

``gcs`` with no subcommand (or ``gcs app --connect URL ...``) opens the terminal
ground station (`gcs.app`).

Every failure is one line on stderr and an exit code, never a traceback:

=====  ==========================================================================
code   meaning
=====  ==========================================================================
0      success
1      the operation failed (vehicle rejected it, timed out, differences found)
2      bad input: arguments, connection string, file contents, unknown mode
3      no vehicle: not heard, or link lost
130    interrupted
=====  ==========================================================================
"""

import argparse
import asyncio
import enum
import importlib
import sys

from gcs.api import connect_async
from gcs.errors import (ConnectionStringError, FileFormatError, GcsError, LinkError,
                        LinkLostError, OperationTimeout, RouteError, UnknownModeError,
                        VehicleNotFoundError, os_error_text)
from gcs.files import read_mission_file
from gcs.files.param_file import STYLES, read_param_file, style_for_path, write_param_file
from gcs.files.plan import Plan, write_plan
from gcs.files.wpl import write_wpl
from gcs.link.codec import mavlink
from gcs.link.url import parse_connection_string
from gcs.services.mission import MissionRejected
from gcs.services.param import ParamValueError, diff_params

__all__ = ["main", "ExitCode", "build_parser"]

_MISSION_TYPES = {"mission": 0, "fence": 1, "rally": 2}
DEFAULT_APP_URL = "udpin:0.0.0.0:14550"
_END_COMMANDS = (mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
# how long to wait, after a refusal, for the vehicle's STATUSTEXT saying why, s
_REASON_WAIT = 0.5


# Subcommands defined in their own modules: name -> (module, takes link_options, its
# bad-input exception names). Only the chosen one is imported: the offline tools pull
# in scipy, python-control and matplotlib, which would cost every ``gcs`` call seconds.
_SUBCOMMANDS = {
    "logs": ("gcs.logs_command", True, ("LogsInputError",)),
    "excite": ("gcs.excite_command", True, ("ExciteInputError",)),
    "tune": ("gcs.tune_command", True, ("TuneInputError",)),
    "signing": ("gcs.signing_command", True, ("SigningKeyError",)),
    "ident": ("gcs.ident.command", False, ()),
    "synth": ("gcs.synth.command", False, ()),
    "bench": ("gcs.verify.command", False, ()),
    "relay": ("gcs.relay_command", False, ()),
    "route": ("gcs.route.command", False, ()),          # ``plan``/``check`` set their own func
    "formation": ("gcs.formation.command", False, ("FormationInputError", "PathError")),
}
# modules whose add_parser sets no ``func``: gcs.cli runs their ``run``
_RUN_HERE = ("ident", "synth", "bench", "relay")


class ExitCode(enum.IntEnum):
    """Process exit codes of ``gcs``."""

    OK = 0
    FAILED = 1
    BAD_INPUT = 2
    NO_VEHICLE = 3
    INTERRUPTED = 130


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _UsageError(message)


def _chosen(argv):
    """The subcommands whose modules to import for ``argv`` (all of them for help or typos)."""
    words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
    if words and words[0] in _SUBCOMMANDS:
        return (words[0],)
    if not words or words[0] in ("app", "mission", "mode", "params"):
        return ()
    return tuple(_SUBCOMMANDS)


def build_parser(argv=None, *, only=None):
    """The argument parser; ``only`` limits the module-defined subcommands built (default all)."""
    parser = _Parser(prog="gcs", description="skyloop ground station")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def link_options(p):
        p.add_argument("--connect", action="append", metavar="URL", required=True,
                       help="connection string (repeatable), e.g. udpin:0.0.0.0:14550")
        p.add_argument("--sysid", type=int, default=None, help="vehicle system id (default: first heard)")
        p.add_argument("--wait", type=float, default=10.0, metavar="S",
                       help="how long to wait for the vehicle's heartbeat")
        p.add_argument("--tlog", metavar="PATH", help="write a .tlog (file or directory)")
        p.add_argument("--signing-key", metavar="FILE",
                       help="MAVLink 2 signing key file: sign everything, accept only verified")

    app = sub.add_parser("app", help="the terminal ground station (also: gcs with no command)")
    app.add_argument("--connect", action="append", metavar="URL",
                     help=f"connection string (repeatable; default {DEFAULT_APP_URL})")
    app.add_argument("--tlog", metavar="PATH", help="record a .tlog from the start")
    app.add_argument("--stream-rate", type=float, default=10.0, metavar="HZ",
                     help="telemetry rate to request from each vehicle")

    mission = sub.add_parser("mission", help="upload, download or fly a mission")
    msub = mission.add_subparsers(dest="action", metavar="ACTION", parser_class=_Parser)
    up = msub.add_parser("upload", help="upload a .plan or QGC WPL file")
    up.add_argument("plan")
    up.add_argument("--type", choices=sorted(_MISSION_TYPES), default="mission")
    link_options(up)
    down = msub.add_parser("download", help="download to a .plan or .waypoints file")
    down.add_argument("out")
    down.add_argument("--type", choices=sorted(_MISSION_TYPES), default="mission")
    link_options(down)
    fly = msub.add_parser("fly", help="upload, arm, take off, fly the mission, wait for the end")
    fly.add_argument("plan")
    fly.add_argument("--takeoff-alt", type=float, default=None, metavar="M",
                     help="copter take-off altitude (default: the mission's first altitude)")
    fly.add_argument("--timeout", type=float, default=600.0, metavar="S",
                     help="give up if the mission has not ended after this long")
    link_options(fly)

    mode = sub.add_parser("mode", help="switch the flight mode (waits for the heartbeat to show it)")
    mode.add_argument("name", help="ArduPilot mode name, e.g. GUIDED, LOITER, AUTO, RTL")
    mode.set_defaults(action="set")
    link_options(mode)

    params = sub.add_parser("params", help="read, write, load, save or diff parameters")
    psub = params.add_subparsers(dest="action", metavar="ACTION", parser_class=_Parser)
    get = psub.add_parser("get", help="print parameters")
    get.add_argument("names", nargs="+")
    link_options(get)
    set_ = psub.add_parser("set", help="set NAME VALUE pairs (verified by the vehicle's echo)")
    set_.add_argument("pairs", nargs="+", metavar="NAME VALUE")
    link_options(set_)
    load = psub.add_parser("load", help="set every parameter of a file that differs")
    load.add_argument("file")
    load.add_argument("--skip-unknown", action="store_true",
                      help="ignore names the vehicle does not have (default: refuse)")
    link_options(load)
    save = psub.add_parser("save", help="download all parameters to a file")
    save.add_argument("file")
    save.add_argument("--format", choices=STYLES, default=None,
                      help="file style (default: qgc for .params, else mavproxy)")
    link_options(save)
    diff = psub.add_parser("diff", help="compare a file with the vehicle, or two files")
    diff.add_argument("file")
    diff.add_argument("other", nargs="?", help="a second file (no vehicle needed)")
    diff.add_argument("--connect", action="append", metavar="URL")
    diff.add_argument("--sysid", type=int, default=None)
    diff.add_argument("--wait", type=float, default=10.0)
    diff.add_argument("--tlog", metavar="PATH")
    for name in (tuple(_SUBCOMMANDS) if only is None else only):
        module_name, linked, _ = _SUBCOMMANDS[name]
        module = importlib.import_module(module_name)
        p = module.add_parser(sub, link_options) if linked else module.add_parser(sub)
        if name in _RUN_HERE:  # offline work on files: no link, the module runs it
            p.set_defaults(func=module.run)
    return parser


def _input_errors(names):
    """The bad-input exception classes of the loaded subcommand modules."""
    found = []
    for name in names:
        module_name, _, errors = _SUBCOMMANDS[name]
        module = sys.modules.get(module_name)
        found.extend(getattr(module, e) for e in errors if module is not None)
    return tuple(found)


def main(argv=None):
    """Run ``gcs``; returns the exit code."""
    loaded = _chosen(argv)
    try:
        args = build_parser(only=loaded).parse_args(argv)
        if args.command == "app" or (args.command is None and _interactive()):
            return _run_app(args)
        if getattr(args, "func", None) is not None:
            return int(args.func(args))
        if getattr(args, "action", None) is None:
            raise _UsageError("missing command; try 'gcs mission --help' or 'gcs params --help' "
                              "(in a terminal, 'gcs' alone opens the app)")
        return int(asyncio.run(_dispatch(args)))
    except _UsageError as exc:
        return _fail(ExitCode.BAD_INPUT, str(exc))
    except KeyboardInterrupt:
        return _fail(ExitCode.INTERRUPTED, "interrupted")
    except (ConnectionStringError, FileFormatError, UnknownModeError, ParamValueError,
            RouteError) as exc:
        return _fail(ExitCode.BAD_INPUT, str(exc))
    except _input_errors(loaded) as exc:
        return _fail(ExitCode.BAD_INPUT, str(exc))
    except (VehicleNotFoundError, LinkLostError) as exc:
        return _fail(ExitCode.NO_VEHICLE, str(exc))
    except LinkError as exc:
        return _fail(ExitCode.BAD_INPUT, str(exc))
    except GcsError as exc:
        return _fail(ExitCode.FAILED, str(exc))
    except OSError as exc:
        return _fail(ExitCode.BAD_INPUT, os_error_text(exc))
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except Exception as exc:  # a bug: still one line, with the type to report it by
        return _fail(ExitCode.FAILED, f"internal error ({type(exc).__name__}): {exc}")


def _interactive():
    return sys.stdin.isatty() and sys.stdout.isatty()


def _run_app(args):
    for url in getattr(args, "connect", None) or []:
        parse_connection_string(url)
    from gcs.app import run_app  # Textual only when the app is wanted
    return run_app(getattr(args, "connect", None) or [DEFAULT_APP_URL],
                   tlog=getattr(args, "tlog", None),
                   stream_rate=getattr(args, "stream_rate", 10.0))


async def _dispatch(args):
    handler = getattr(args, "handler", None) or _HANDLERS[(args.command, args.action)]
    if args.command == "params" and args.action == "diff" and args.other:
        return _diff_files(args)
    if not args.connect:
        raise _UsageError("--connect URL is required")
    # bad input fails before any waiting for a vehicle: connection strings, then files
    for url in args.connect:
        parse_connection_string(url)
    if args.command == "mission" and args.action in ("upload", "fly"):
        args.items = _read_items(args.plan, _MISSION_TYPES[getattr(args, "type", "mission")])
    elif args.command == "params" and args.action in ("load", "diff"):
        args.wanted = read_param_file(args.file)
    gs = await connect_async(args.connect, tlog=args.tlog,
                             signing_key=getattr(args, "signing_key", None))
    try:
        vehicle = await gs.vehicle(args.sysid, args.wait)
        return await handler(args, vehicle)
    finally:
        await gs.close()


# --- mission --------------------------------------------------------------------------
async def _mission_upload(args, vehicle):
    kind = _MISSION_TYPES[args.type]
    count = await _upload(vehicle, args.items, kind)
    _done(f"uploaded {count} {args.type} items to system {vehicle.system_id}")
    return ExitCode.OK


async def _mission_download(args, vehicle):
    kind = _MISSION_TYPES[args.type]
    items = await vehicle.mission.download(mission_type=kind, progress=_progress("download"))
    if args.out.lower().endswith(".plan"):
        plan = Plan.from_mission_items(items if kind == 0 else [], home_first=kind == 0,
                                       vehicle_type=vehicle.state.mav_type)
        if kind == 1:
            plan.fence = items
        elif kind == 2:
            plan.rally = items
        write_plan(args.out, plan)
    else:
        write_wpl(args.out, items)
    _done(f"downloaded {len(items)} {args.type} items to {args.out}")
    return ExitCode.OK


async def _mission_fly(args, vehicle):
    items = args.items
    if len(items) < 2:
        raise _UsageError(f"{args.plan}: the mission has no items after home")
    await _upload(vehicle, items, 0)
    last_seq = len(items) - 1
    if vehicle.is_copter:
        altitude = args.takeoff_alt or _first_altitude(items) or 10.0
        await vehicle.set_mode("GUIDED")
        await vehicle.arm()
        _note(f"armed; taking off to {altitude:g} m")
        await vehicle.commands.takeoff(altitude)
        await vehicle.wait_for(lambda s: (s.altitude_relative or 0.0) >= 0.9 * altitude,
                               min(args.timeout, 120.0), f"take-off to {altitude:g} m")
        await vehicle.start_mission()
        try:  # ArduCopter switches to AUTO on MISSION_START; others need the mode set
            await vehicle.wait_for(lambda s: s.mode == "AUTO", 3.0, "mode AUTO")
        except OperationTimeout:
            await vehicle.set_mode("AUTO")
    else:
        await vehicle.arm()
        _note("armed; switching to AUTO")
        await vehicle.set_mode("AUTO")
    ends_landed = items[-1].command in _END_COMMANDS
    shown = [None]

    def finished(s):
        if s.mission_current != shown[0] and s.mission_current is not None:
            shown[0] = s.mission_current
            _note(f"item {s.mission_current}/{last_seq}")
        if not s.armed and s.last_reached != last_seq:
            raise _MissionAborted(f"vehicle disarmed at item {s.mission_current} in mode {s.mode}")
        reached = s.last_reached == last_seq
        return reached and (not ends_landed or not s.armed
                            or s.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND)

    try:
        await vehicle.wait_for(finished, args.timeout, "the end of the mission")
    except _MissionAborted as exc:
        raise GcsError(str(exc)) from None
    _done(f"mission complete ({last_seq} items)" + (", landed" if ends_landed else ""))
    return ExitCode.OK


class _MissionAborted(Exception):
    pass


async def _upload(vehicle, items, kind):
    """Upload; a refusal carries the vehicle's STATUSTEXT (which item, why) when it sends one."""
    since = vehicle.channel.now()
    try:
        return await vehicle.mission.upload(items, mission_type=kind, progress=_progress("upload"))
    except MissionRejected as exc:
        def warnings(s):
            return [t.text for t in s.status_texts
                    if t.time >= since and t.severity <= mavlink.MAV_SEVERITY_WARNING]
        try:  # ArduPilot-style vehicles send it right after the MISSION_ACK
            await vehicle.wait_for(warnings, _REASON_WAIT, "the vehicle's reason")
        except GcsError:
            pass
        said = warnings(vehicle.state)
        if said:
            raise GcsError(f"{exc}; vehicle says: {' / '.join(said)}") from None
        raise


# --- mode -----------------------------------------------------------------------------
async def _mode_set(args, vehicle):
    await vehicle.set_mode(args.name)  # UnknownModeError lists the valid names
    _done(f"system {vehicle.system_id} in mode {vehicle.state.mode}")
    return ExitCode.OK


# --- params ---------------------------------------------------------------------------
async def _params_get(args, vehicle):
    for name in args.names:
        param = await vehicle.params.read(name)
        print(f"{param.name:<16} {param.value}")
    return ExitCode.OK


async def _params_set(args, vehicle):
    if len(args.pairs) % 2:
        raise _UsageError("params set needs NAME VALUE pairs")
    for name, text in zip(args.pairs[::2], args.pairs[1::2]):
        param = await vehicle.params.set(name, _parse_number(text, name))
        print(f"{param.name:<16} {param.value}")
    return ExitCode.OK


async def _params_load(args, vehicle):
    wanted = args.wanted
    current = await vehicle.params.download(progress=_progress("download"))
    unknown = sorted(set(wanted) - set(current))
    if unknown and not args.skip_unknown:
        raise GcsError(f"{args.file}: the vehicle has no parameter(s) {', '.join(unknown)} "
                       "(nothing was set; --skip-unknown to set the rest)")
    changes = {d.name: d.left for d in diff_params(
        {k: v for k, v in wanted.items() if k in current},
        {k: current[k].value for k in wanted if k in current}) if d.left is not None}
    await vehicle.params.set_many(changes, progress=_progress("set"))
    _done(f"set {len(changes)} parameters ({len(wanted) - len(changes) - len(unknown)} already equal"
          + (f", {len(unknown)} unknown skipped" if unknown else "") + ")")
    return ExitCode.OK


async def _params_save(args, vehicle):
    params = await vehicle.params.download(progress=_progress("download"))
    style = args.format or style_for_path(args.file)
    write_param_file(args.file, {name: p.value for name, p in params.items()}, style,
                     types={name: p.type for name, p in params.items()},
                     system_id=vehicle.system_id)
    _done(f"saved {len(params)} parameters to {args.file}")
    return ExitCode.OK


async def _params_diff(args, vehicle):
    wanted = args.wanted
    params = await vehicle.params.download(progress=_progress("download"))
    return _print_diff(args.file, wanted, "vehicle", {n: p.value for n, p in params.items()})


def _diff_files(args):
    return _print_diff(args.file, read_param_file(args.file), args.other,
                       read_param_file(args.other))


def _print_diff(left_name, left, right_name, right):
    diffs = diff_params(left, right)
    for d in diffs:
        print(f"{d.name:<16} {left_name}={_show(d.left)} {right_name}={_show(d.right)}")
    _done(f"{len(diffs)} differences")
    return ExitCode.FAILED if diffs else ExitCode.OK


_HANDLERS = {
    ("mission", "upload"): _mission_upload, ("mission", "download"): _mission_download,
    ("mission", "fly"): _mission_fly, ("params", "get"): _params_get,
    ("params", "set"): _params_set, ("params", "load"): _params_load,
    ("params", "save"): _params_save, ("params", "diff"): _params_diff,
    ("mode", "set"): _mode_set,
}


# --- helpers --------------------------------------------------------------------------
def _read_items(path, mission_type):
    if mission_type == 0:
        return read_mission_file(path)
    from gcs.files.plan import read_plan
    plan = read_plan(path)
    return plan.fence if mission_type == 1 else plan.rally


def _first_altitude(items):
    for it in items[1:]:
        if it.command == mavlink.MAV_CMD_NAV_TAKEOFF or it.z > 0:
            return it.z
    return None


def _parse_number(text, name):
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        raise _UsageError(f"value {text!r} for {name} is not a number") from None


def _show(value):
    return "-" if value is None else str(value)


def _progress(what):
    step = [0]

    def report(done, total):
        # about ten lines per transfer
        if total and (done == total or done * 10 // total > step[0]):
            step[0] = done * 10 // total
            print(f"{what}: {done}/{total}", file=sys.stderr, flush=True)

    return report


def _note(text):
    print(text, file=sys.stderr, flush=True)


def _done(text):
    print(text, flush=True)


def _fail(code, message):
    print(f"gcs: error: {message}", file=sys.stderr, flush=True)
    return int(code)


if __name__ == "__main__":
    sys.exit(main())
