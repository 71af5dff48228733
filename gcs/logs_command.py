"""``gcs logs list | download [ID] [--out PATH] | erase``: the vehicle's on-board logs.

A download is saved in the current directory (``sysid<N>-log<ID>.bin``) unless
``--out`` names a directory or a file; the path is printed. The file is checked
(size, repeated bytes, and the vehicle's CRC-32 when it reports one; see
`gcs.services.log_files`).
"""

import datetime
import sys

from gcs.errors import GcsError
from gcs.services.log_files import LogClient

__all__ = ["add_parser", "run", "download_and_save", "print_download", "LogsInputError"]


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
        await vehicle.logs.erase()
        print(f"erase requested on vehicle {vehicle.system_id}", flush=True)
        return 0
    log_id = None if args.log_id == "latest" else _log_number(args.log_id)
    path, download = await download_and_save(vehicle, log_id, args.out, verify=not args.no_verify)
    print_download(path, download)
    return 0


async def download_and_save(vehicle, log_id=None, out=None, verify=True, progress=None):
    """Download `log_id` (None: latest); returns (path, LogDownload).

    ``progress(done, total)`` (bytes) defaults to lines on stderr.
    """
    download = await vehicle.logs.download(log_id, progress=progress or _progress(), verify=verify)
    path = LogClient.save(download, out, vehicle.system_id)
    return path, download


def print_download(path, download):
    """The one-line summary and the saved path (on stdout)."""
    check = {True: "CRC-32 matches the vehicle's", None: "vehicle reported no CRC-32",
             False: "CRC-32 MISMATCH"}[download.verified]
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


def _progress():
    step = [-1]

    def report(done, total):
        tenth = done * 10 // total if total else 10
        if tenth > step[0]:
            step[0] = tenth
            print(f"download: {done}/{total} bytes", file=sys.stderr, flush=True)

    return report
