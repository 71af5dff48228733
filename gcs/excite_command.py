"""``gcs excite``: run a system-identification input on a vehicle and fetch its log.

Example::

    gcs excite --connect udpin:127.0.0.1:14550 --sysid 1 --axis pitch --type chirp \\
        --f0 0.2 --f1 2 --magnitude 20 --duration 60

A thin command line over `gcs.excitation` (which the app's Tune screen uses too).
Steps: set the ``SID_*`` parameters (each verified by the vehicle's echo), start the
excitation (helicopter: mode SYSTEMID; plane: MAV_CMD_DO_AUX_FUNCTION 184 high),
report progress from the vehicle's clock (`gcs.progress.ProgressBar` on stderr), wait
for its "SystemID Finished" (or abort) message, then download the current log (saved
as by ``gcs logs download``; ``--out`` is checked before the input starts) and print
its path. Exit code 0 when the input ran to the end, 1 when it was
refused or aborted (the log is still downloaded after an abort), 2 when the options
are inconsistent (nothing is sent).

Axes: ``roll``, ``pitch``, ``yaw``, ``collective`` (helicopter, at ``--input``
angle, rate or mixer level: SID_AXIS 1–3, 7–9, 10–13; collective is mixer only;
default rate) or ``aileron``, ``elevator`` (plane, at ``--input`` angle 24–25, rate
26–27 or mixer 20–21), ``rudder`` (rate 28 or mixer 22), ``altitude`` (23, the height
demand); a plane's default is the mixer; or the SID_AXIS number itself.
"""

import sys

from gcs.excitation import SIGNAL_TYPES, ExcitationSpec, run_excitation
from gcs.excitation import ExcitationSpecError as ExciteInputError  # the name gcs.cli catches
from gcs.logs_command import LogsInputError, check_out, download_and_save, print_download
from gcs.progress import SECONDS, ProgressBar

__all__ = ["add_parser", "run", "ExciteInputError", "spec_from_args", "OPTION_LABELS"]

# ExcitationSpec field → the option that sets it, for error messages
OPTION_LABELS = {"axis": "--axis", "level": "--input", "signal": "--type", "magnitude": "--magnitude",
                 "f_start_hz": "--f0", "f_stop_hz": "--f1", "record_s": "--duration",
                 "fade_in_s": "--fade-in", "fade_out_s": "--fade-out",
                 "abort_angle_deg": "--abort-angle", "abort_alt_m": "--abort-alt"}


def add_parser(subparsers, link_options):
    """Add ``excite`` to `subparsers`; `link_options(parser)` adds --connect etc."""
    p = subparsers.add_parser("excite", help="run a sweep, doublet or 3-2-1-1 and download the log")
    p.add_argument("--axis", required=True,
                   help="roll, pitch, yaw, collective (heli); aileron, elevator, rudder, altitude "
                        "(plane); or a SID_AXIS number")
    p.add_argument("--input", choices=("angle", "rate", "mixer"), default=None,
                   help="injection level: angle, rate or mixer (default: rate on a helicopter, "
                        "mixer on a plane; the rudder has rate and mixer)")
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


def spec_from_args(args):
    """The `ExcitationSpec` the arguments describe (not checked yet)."""
    return ExcitationSpec(axis=args.axis, level=args.input, signal=args.type, magnitude=args.magnitude,
                          f_start_hz=args.f0, f_stop_hz=args.f1, record_s=args.duration,
                          fade_in_s=args.fade_in, fade_out_s=args.fade_out,
                          abort_angle_deg=args.abort_angle, abort_alt_m=args.abort_alt)


async def run(args, vehicle):
    """Run ``gcs excite`` on `vehicle`; returns the exit code."""
    spec = spec_from_args(args)
    spec.sid_values(vehicle.is_copter, OPTION_LABELS)  # refused here, naming the option
    if not args.no_download:
        try:
            check_out(args.out)  # before the aircraft moves, not after
        except LogsInputError as exc:
            raise ExciteInputError("out", str(exc)) from None
    bar = ProgressBar("excitation", SECONDS)  # vehicle seconds; its rate is the speed-up

    def progress(elapsed, duration):
        bar.update(min(elapsed, duration), duration)

    try:
        outcome = await run_excitation(vehicle, spec, progress=progress, timeout=args.timeout, note=_note)
    finally:
        bar.close()
    _note(f"excitation {outcome.result}")
    if not args.no_download:
        path, download = await download_and_save(vehicle, None, args.out)
        print_download(path, download)
    return 0 if outcome.finished else 1


def _note(text):
    print(text, file=sys.stderr, flush=True)
