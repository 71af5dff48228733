"""``gcs excite``: run a system-identification input on a vehicle and fetch its log.

Example::

    gcs excite --connect udpin:127.0.0.1:14550 --sysid 1 --axis pitch --type chirp \\
        --f0 0.2 --f1 2 --magnitude 20 --duration 60

Steps: set the ``SID_*`` parameters (each verified by the vehicle's echo), start the
excitation (helicopter: mode SYSTEMID; plane: MAV_CMD_DO_AUX_FUNCTION 184 high),
report progress from the vehicle's clock, wait for its "SystemID Finished" (or
abort) message, then download the current log (saved as by ``gcs logs download``)
and print its path. Exit code 0 when the input ran to the end, 1 when it was
refused or aborted (the log is still downloaded after an abort).

Axes: ``roll``, ``pitch``, ``yaw``, ``collective`` (helicopter, at ``--input``
angle, rate or mixer level: SID_AXIS 1–3, 7–9, 10–13; collective is mixer only) or
``aileron``, ``elevator``, ``rudder``, ``altitude`` (plane: SID_AXIS 20–23), or the
SID_AXIS number itself.
"""

import re
import sys

from gcs.errors import GcsError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.logs_command import download_and_save, print_download
from gcs.services.command import CommandError

__all__ = ["add_parser", "run", "ExciteInputError", "SIGNAL_TYPES", "resolve_axis", "sid_settings"]

SIGNAL_TYPES = {"chirp": 0, "sweep": 1, "doublet": 2, "3211": 3}
_HELI_AXES = {
    ("roll", "angle"): 1, ("pitch", "angle"): 2, ("yaw", "angle"): 3,
    ("roll", "rate"): 7, ("pitch", "rate"): 8, ("yaw", "rate"): 9,
    ("roll", "mixer"): 10, ("pitch", "mixer"): 11, ("yaw", "mixer"): 12, ("collective", "mixer"): 13,
}
_PLANE_AXES = {"aileron": 20, "elevator": 21, "rudder": 22, "altitude": 23}
_SYSTEMID_MODE = 25
_AUX_SYSTEMID = 184
_END = re.compile(r"^SystemID (Finished|aborted|stopped)", re.IGNORECASE)
_REASON_WAIT = 0.5  # s to wait for the vehicle's STATUSTEXT after a refusal


class ExciteInputError(GcsError, ValueError):
    """The arguments do not describe an excitation this vehicle can fly."""


def add_parser(subparsers, link_options):
    """Add ``excite`` to `subparsers`; `link_options(parser)` adds --connect etc."""
    p = subparsers.add_parser("excite", help="run a sweep, doublet or 3-2-1-1 and download the log")
    p.add_argument("--axis", required=True,
                   help="roll, pitch, yaw, collective (heli); aileron, elevator, rudder, altitude "
                        "(plane); or a SID_AXIS number")
    p.add_argument("--input", choices=("angle", "rate", "mixer"), default="rate",
                   help="helicopter injection level for roll/pitch/yaw (default rate)")
    p.add_argument("--type", choices=sorted(SIGNAL_TYPES), default="chirp",
                   help="chirp (ArduPilot's exponential), sweep (linear), doublet, 3211")
    p.add_argument("--f0", type=float, default=0.5, metavar="HZ", help="SID_F_START_HZ (default 0.5)")
    p.add_argument("--f1", type=float, default=5.0, metavar="HZ", help="SID_F_STOP_HZ (default 5)")
    p.add_argument("--magnitude", type=float, required=True,
                   help="SID_MAGNITUDE: deg (angle), deg/s (rate), -1..1 (mixer), m (altitude)")
    p.add_argument("--duration", type=float, default=60.0, metavar="S", help="SID_T_REC (default 60)")
    p.add_argument("--fade-in", type=float, default=None, metavar="S",
                   help="SID_T_FADE_IN (default: 10%% of the duration, at most 5 s)")
    p.add_argument("--fade-out", type=float, default=None, metavar="S",
                   help="SID_T_FADE_OUT (default: 5%% of the duration, at most 2 s)")
    p.add_argument("--abort-angle", type=float, default=None, metavar="DEG", help="SID_ABORT_ANG")
    p.add_argument("--abort-alt", type=float, default=None, metavar="M", help="SID_ABORT_ALT")
    p.add_argument("--out", metavar="PATH", help="where to save the log (default: current directory)")
    p.add_argument("--no-download", action="store_true", help="do not download the log")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="wall-clock limit for the run (default: 3 x duration + 60 s)")
    link_options(p)
    p.set_defaults(handler=run, action="excite")
    return p


def resolve_axis(axis, level, heli):
    """SID_AXIS number for `axis` (name or number) on a helicopter (`heli`) or plane.

    Raises
    ------
    ExciteInputError
    """
    text = str(axis).strip().lower()
    if text.isdigit():
        return int(text)
    if heli:
        if text in _PLANE_AXES:
            raise ExciteInputError(f"--axis {axis}: a plane axis; a helicopter has roll, pitch, yaw, "
                                   "collective")
        if text == "collective":
            return 13
        number = _HELI_AXES.get((text, level))
        if number is None:
            raise ExciteInputError(f"--axis {axis!r} unknown; choose roll, pitch, yaw or collective")
        return number
    if text in _PLANE_AXES:
        return _PLANE_AXES[text]
    raise ExciteInputError(f"--axis {axis!r} unknown for a plane; choose aileron, elevator, rudder, "
                           "altitude")


def sid_settings(args, axis):
    """The ``SID_*`` values the arguments ask for (name → value), checked for consistency.

    Raises
    ------
    ExciteInputError
        naming the option and the parameter.
    """
    if not args.duration > 0:
        raise ExciteInputError(f"--duration (SID_T_REC) must be positive, got {args.duration:g}")
    if not args.magnitude > 0:
        raise ExciteInputError(f"--magnitude (SID_MAGNITUDE) must be positive, got {args.magnitude:g}")
    if not args.f0 > 0:
        raise ExciteInputError(f"--f0 (SID_F_START_HZ) must be positive, got {args.f0:g}")
    if not args.f0 < args.f1:
        raise ExciteInputError(f"--f0 (SID_F_START_HZ) {args.f0:g} must be below --f1 (SID_F_STOP_HZ) "
                               f"{args.f1:g}")
    fade_in = min(5.0, 0.1 * args.duration) if args.fade_in is None else args.fade_in
    fade_out = min(2.0, 0.05 * args.duration) if args.fade_out is None else args.fade_out
    for option, name, value in (("--fade-in", "SID_T_FADE_IN", fade_in),
                                ("--fade-out", "SID_T_FADE_OUT", fade_out)):
        if value < 0:
            raise ExciteInputError(f"{option} ({name}) must not be negative, got {value:g}")
    values = {
        "SID_TYPE": SIGNAL_TYPES[args.type], "SID_MAGNITUDE": args.magnitude,
        "SID_F_START_HZ": args.f0, "SID_F_STOP_HZ": args.f1, "SID_T_REC": args.duration,
        "SID_T_FADE_IN": fade_in, "SID_T_FADE_OUT": fade_out,
    }
    if args.abort_angle is not None:
        values["SID_ABORT_ANG"] = args.abort_angle
    if args.abort_alt is not None:
        values["SID_ABORT_ALT"] = args.abort_alt
    values["SID_AXIS"] = axis  # last: the axis enables the rest
    return values


async def run(args, vehicle):
    """Run ``gcs excite`` on `vehicle`; returns the exit code."""
    heli = vehicle.is_copter
    axis = resolve_axis(args.axis, args.input, heli)
    values = sid_settings(args, axis)
    for name, value in values.items():
        param = await vehicle.params.set(name, value)
        _note(f"{param.name} = {param.value:g}")
    since = vehicle.channel.now()
    try:
        if heli:
            await vehicle.commands.set_mode_number(_SYSTEMID_MODE)
        else:
            await vehicle.commands.send_long(mavlink.MAV_CMD_DO_AUX_FUNCTION, _AUX_SYSTEMID, 2)
    except CommandError as exc:
        said = await _vehicle_reasons(vehicle, since)
        raise GcsError(f"excitation refused: {exc}" + (f"; vehicle says: {' / '.join(said)}" if said else ""))
    started = vehicle.state.time_boot
    _note(f"excitation started on SID_AXIS {axis} ({args.type}, {args.f0:g}-{args.f1:g} Hz, "
          f"{args.duration:g} s)")
    outcome = await _wait_end(vehicle, since, started, args)
    _note(f"excitation {outcome}")
    if not args.no_download:
        path, download = await download_and_save(vehicle, None, args.out)
        print_download(path, download)
    return 0 if outcome == "finished" else 1


async def _wait_end(vehicle, since, started, args):
    shown = [-1]
    duration = args.duration
    ends = []

    def ended(state):
        for t in state.status_texts:
            if t.time >= since and _END.match(t.text):
                ends.append(t.text)
                return True
        if state.time_boot is not None and started is not None:
            tenth = int(10 * (state.time_boot - started) / duration)
            if 0 <= tenth <= 10 and tenth > shown[0]:
                shown[0] = tenth
                _note(f"excitation: {min(100, 10 * tenth)} % ({state.time_boot - started:.0f}/"
                      f"{duration:g} s)")
        return False

    timeout = args.timeout if args.timeout is not None else 3.0 * duration + 60.0
    try:
        await vehicle.wait_for(ended, timeout, "the end of the excitation")
    except OperationTimeout:
        raise GcsError(f"no end of the excitation reported within {timeout:g} s") from None
    text = ends[0]
    return "finished" if text.lower().startswith("systemid finished") else text[len("SystemID "):]


async def _vehicle_reasons(vehicle, since):
    def warnings(s):
        return [t.text for t in s.status_texts if t.time >= since and t.severity <= mavlink.MAV_SEVERITY_WARNING]

    try:
        await vehicle.wait_for(warnings, _REASON_WAIT, "the vehicle's reason")
    except GcsError:
        pass
    return warnings(vehicle.state)


def _note(text):
    print(text, file=sys.stderr, flush=True)
