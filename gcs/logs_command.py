"""``gcs logs list | download [ID] [--out PATH] [--no-verify] | erase``: the vehicle's on-board logs.

A download is saved in the current directory (``sysid<N>-log<ID>.bin``) unless
``--out`` names a directory or a file; the path is printed (stdout), the integrity
check on stderr (size, repeated bytes, and the vehicle's CRC-32 when it reports one,
unless ``--no-verify``; see `gcs.services.log_files`). A log number the vehicle does
not have, or an ``--out`` that cannot be written, is bad input (`LogsInputError`,
exit code 2), found before any byte is transferred. ``erase`` waits for the vehicle's
answer (its STATUSTEXT, or an empty list when that was lost). Progress goes to stderr
(`gcs.progress.ProgressBar`: a live bar on a terminal, a line every 10 % otherwise).
"""

import datetime
import os
import re
import sys
from pathlib import Path

from gcs.errors import GcsError, OperationTimeout
from gcs.progress import BYTES, ProgressBar
from gcs.services.log_files import LogClient, LogNotFound

__all__ = ["add_parser", "run", "download_and_save", "print_download", "check_out", "LogsInputError"]

_ERASE_ANSWER = re.compile(r"^(Erased \d+ logs?|Log erase refused)", re.IGNORECASE)
_ERASE_WAIT = 2.0   # s for the vehicle's STATUSTEXT after LOG_ERASE (it has no acknowledgement)
_ERASE_TRIES = 3


class LogsInputError(GcsError, ValueError):
    """A ``gcs logs`` argument is unusable."""


def add_parser(subparsers, link_options):
    """Add ``logs`` with its actions to `subparsers`; `link_options(parser)` adds --connect etc."""
    logs = subparsers.add_parser("logs", help="list, download or erase on-board logs")
    lsub = logs.add_subparsers(dest="action", metavar="ACTION", parser_class=type(logs))
    ls = lsub.add_parser("list", help="list the vehicle's logs")
    link_options(ls)
    dl = lsub.add_parser("download", help="download a log (default: the latest)")
    dl.add_argument("log_id", nargs="?", default="latest", metavar="ID",
                    help="log number, or 'latest' (default)")
    dl.add_argument("--out", metavar="PATH", help="directory or file (default: current directory)")
    dl.add_argument("--no-verify", action="store_true", help="skip the vehicle CRC-32 check")
    link_options(dl)
    er = lsub.add_parser("erase", help="erase every log on the vehicle")
    link_options(er)
    for p in (ls, dl, er):
        p.set_defaults(handler=run)
    return logs


async def run(args, vehicle):
    """Run ``gcs logs <action>`` against `vehicle`; returns the exit code (0 ok, 1 failed)."""
    if args.action == "list":
        entries = await vehicle.logs.list()
        if not entries:
            print(f"vehicle {vehicle.system_id} has no logs", flush=True)
        for e in entries:
            when = (datetime.datetime.fromtimestamp(e.time_utc, datetime.timezone.utc)
                    .strftime("%Y-%m-%d %H:%M:%S UTC") if e.time_utc else "-")
            print(f"{e.id:>5} {e.size:>10} B  {when}", flush=True)
        return 0
    if args.action == "erase":
        print(await _erase(vehicle), flush=True)
        return 0
    log_id = None if args.log_id == "latest" else _log_number(args.log_id)
    path, download = await download_and_save(vehicle, log_id, args.out, verify=not args.no_verify)
    print_download(path, download, verified_asked=not args.no_verify)
    return 0


async def _erase(vehicle):
    """LOG_ERASE until the vehicle answers (or lists no logs); the line to print.

    Raises
    ------
    GcsError
        The vehicle refused (a log is being written: disarm first), or still lists logs.
    """
    for _ in range(_ERASE_TRIES):
        since = vehicle.channel.now()
        answers = []

        def answered(state):
            answers[:] = [t.text for t in state.status_texts if t.time >= since and _ERASE_ANSWER.match(t.text)]
            return bool(answers)

        await vehicle.logs.erase()
        try:
            await vehicle.wait_for(answered, _ERASE_WAIT, "the vehicle's answer to LOG_ERASE")
        except OperationTimeout:
            if not await vehicle.logs.list():  # the answer was lost, the erase was not
                return f"vehicle {vehicle.system_id}: no logs left"
            continue
        if answers[0].lower().startswith("log erase refused"):
            raise GcsError(f"vehicle {vehicle.system_id}: {answers[0]}")
        return f"vehicle {vehicle.system_id}: {answers[0]}"
    raise GcsError(f"vehicle {vehicle.system_id} did not erase its logs after {_ERASE_TRIES} LOG_ERASE")


def check_out(out):
    """Refuse an ``--out`` that cannot be written, before anything is downloaded.

    Raises
    ------
    LogsInputError
    """
    if out is None:
        return
    target = Path(out)
    if target.is_dir():
        folder = target
    elif target.exists():
        folder = target.parent  # a file, replaced
    else:
        folder = next(p for p in target.parents if p.exists())  # "." or "/" at the latest
        if not folder.is_dir():
            raise LogsInputError(f"--out {out}: {folder} is a file, not a directory")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise LogsInputError(f"--out {out}: cannot write in {folder}")


async def download_and_save(vehicle, log_id=None, out=None, verify=True, progress=None):
    """Download `log_id` (None: latest); returns (path, LogDownload).

    ``progress(done, total)`` (bytes) defaults to a `ProgressBar` on stderr.

    Raises
    ------
    LogsInputError
        `out` cannot be written, or the vehicle has no log `log_id` (or none at all).
    """
    check_out(out)
    try:
        if progress is None:
            with ProgressBar("download", BYTES) as bar:
                download = await vehicle.logs.download(log_id, progress=bar, verify=verify)
        else:
            download = await vehicle.logs.download(log_id, progress=progress, verify=verify)
    except LogNotFound as exc:  # raised by the listing, before any byte is transferred
        raise LogsInputError(str(exc)) from None
    path = LogClient.save(download, out, vehicle.system_id)
    return path, download


def print_download(path, download, verified_asked=True):
    """The one-line summary with the integrity check (stderr) and the saved path (stdout)."""
    check = {True: "CRC-32 matches the vehicle's", None: "vehicle reported no CRC-32",
             False: "CRC-32 MISMATCH"}[download.verified]
    if not verified_asked:
        check = "not checked against the vehicle's CRC-32 (--no-verify)"
    print(f"log {download.log_id}: {download.size} bytes in {download.elapsed:.1f} s "
          f"({download.rate / 1000:.1f} kB/s, {download.requests} requests), crc32 "
          f"{download.crc32:08x}, {check}", file=sys.stderr, flush=True)
    print(path, flush=True)


def _log_number(text):
    try:
        value = int(text)
    except ValueError:
        raise LogsInputError(f"log id {text!r} is not a number (or 'latest')") from None
    if value < 1:
        raise LogsInputError(f"log id must be 1 or more, got {value}")
    return value

