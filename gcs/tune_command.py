"""``gcs tune upload FILE.param``: stage a state-space controller on a vehicle and commit it.

Example::

    gcs synth plane_alt.json --method mixed ... --out alt.param
    gcs tune upload alt.param --sysid 1 --connect udpin:0.0.0.0:14550

Steps:

1. read the file (``gcs synth``'s export: ``<P>_ORDER … <P>_CRC``, prefix found from
   the names) and check its checksum locally (a hand-edited or truncated file is
   refused before any link is opened);
2. download the vehicle's parameters and show the differences, including staged
   entries beyond the file's order that the vehicle still holds from an earlier,
   larger controller: those are written as 0 (the vehicle refuses stale entries), and
   so is a feed-forward ``<P>_FF`` or rate-loop gain ``<P>_KV`` the vehicle holds when
   the file has none (a 1-DOF set after a 2-DOF or cascade one: the vehicle's checksum
   would include it);
3. ask for confirmation (``--yes`` skips it; without a terminal ``--yes`` is required);
4. set ``<P>_COMMIT`` to 0, then every staged value with per-parameter echo
   verification (`gcs.services.param`), then ``<P>_COMMIT`` to the file's CRC;
5. read ``<P>_ACTIVE`` back: the vehicle reports the CRC of the controller it flies.
   On a refusal its STATUSTEXT (e.g. "SSC: unstable controller …") is the error.

The vehicle keeps flying its current controller whenever a step fails. Exit codes
as ``gcs``: 0 committed and reported active, 1 the vehicle refused (or a set was
rejected / timed out), 2 bad input (file, arguments, no confirmation), 3 no vehicle.

Integer parameters travel C-cast (a float), so the CRC the vehicle holds and reports
is the file's CRC rounded to float32; both sides compare at that precision.
"""

import argparse
import math
import re
import struct
import sys
import zlib
from dataclasses import dataclass

from gcs.errors import FileFormatError, GcsError, OperationTimeout
from gcs.files.param_file import read_param_file
from gcs.services.param import diff_params

__all__ = ["add_parser", "run_upload", "TuneInputError", "ControllerFile", "read_controller_file",
           "controller_crc", "UploadPlan", "plan_upload", "commit_upload"]

MAX_ORDER = 9
_REASON_WAIT = 1.0   # s to wait for the vehicle's STATUSTEXT after the commit


class TuneInputError(GcsError, ValueError):
    """The file or the arguments do not describe an upload that can be made."""


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def controller_crc(values, prefix):
    """The checksum of a staged set (``gcs.synth.export.param_crc``'s definition).

    ``values`` maps names (with ``prefix``, e.g. ``"SSC_"``) to values; missing matrix
    entries and a missing ``FF`` or ``KV`` count as 0 (FF enters the checksum when FF or
    KV is not 0, KV when it is not 0).
    """
    n = int(values[prefix + "ORDER"])
    seq = [n, values[prefix + "DT"]]
    seq += [values.get(f"{prefix}A{i}{j}", 0.0) for i in range(n) for j in range(n)]
    seq += [values.get(f"{prefix}B{i}", 0.0) for i in range(n)]
    seq += [values.get(f"{prefix}C{i}", 0.0) for i in range(n)]
    seq += [values.get(prefix + "D", 0.0), values[prefix + "UMIN"], values[prefix + "UMAX"]]
    ff, kv = values.get(prefix + "FF", 0.0), values.get(prefix + "KV", 0.0)
    if _f32(ff) != 0.0 or _f32(kv) != 0.0:
        seq.append(ff)
    if _f32(kv) != 0.0:
        seq.append(kv)
    crc = zlib.crc32(b"".join(struct.pack("<f", float(v)) for v in seq)) & 0xFFFFFFFF
    return crc - (1 << 32) if crc >= (1 << 31) else crc


class ControllerFile:
    """A checked controller file.

    Attributes
    ----------
    path : str
    values : dict
        Name → value as in the file (its order).
    prefix : str
        e.g. ``"SSC_"``.
    order : int
    crc : int
    """

    def __init__(self, path, values, prefix, order, crc):
        self.path, self.values, self.prefix, self.order, self.crc = path, values, prefix, order, crc

    @property
    def commit_name(self):
        return self.prefix + "COMMIT"

    @property
    def active_name(self):
        return self.prefix + "ACTIVE"

    @property
    def ff_name(self):
        """The feed-forward gain's name (optional in a file: absent means 0)."""
        return self.prefix + "FF"

    @property
    def kv_name(self):
        """The rate-loop gain's name (optional in a file: absent means 0)."""
        return self.prefix + "KV"

    def matrix_names(self, order=MAX_ORDER):
        p = self.prefix
        return ([f"{p}A{i}{j}" for i in range(order) for j in range(order)]
                + [f"{p}B{i}" for i in range(order)] + [f"{p}C{i}" for i in range(order)])


def read_controller_file(path):
    """Read and check a controller ``.param`` file.

    Raises
    ------
    TuneInputError
        Unreadable file, no or several controller sets, missing names, entries beyond
        the order, non-finite values, or a CRC that does not match the values.
    """
    try:
        values = read_param_file(path)
    except FileFormatError as exc:
        raise TuneInputError(str(exc)) from None
    except OSError as exc:
        raise TuneInputError(f"cannot read {path}: {exc.strerror or exc}") from None
    prefixes = sorted(n[:-len("CRC")] for n in values
                      if n.endswith("_CRC") and n[:-len("CRC")] + "ORDER" in values)
    if not prefixes:
        raise TuneInputError(f"{path}: no state-space controller (needs <P>_ORDER and <P>_CRC, "
                             "as gcs synth writes)")
    if len(prefixes) > 1:
        raise TuneInputError(f"{path}: several controllers ({', '.join(p[:-1] for p in prefixes)}); "
                             "upload one file per controller")
    prefix = prefixes[0]
    for name, value in values.items():
        if not math.isfinite(float(value)):
            raise TuneInputError(f"{path}: {name} is not finite")
    order = values[prefix + "ORDER"]
    if order != int(order) or not 0 <= order <= MAX_ORDER:
        raise TuneInputError(f"{path}: {prefix}ORDER {order} outside 0..{MAX_ORDER}")
    order = int(order)
    missing = [n for n in ("DT", "D", "UMIN", "UMAX") if prefix + n not in values]
    cf = ControllerFile(str(path), values, prefix, order, int(values[prefix + "CRC"]))
    missing += [n[len(prefix):] for n in cf.matrix_names(order) if n not in values]
    if missing:
        raise TuneInputError(f"{path}: missing {', '.join(prefix + m for m in missing)}")
    inside = set(cf.matrix_names(order))
    beyond = [n for n in cf.matrix_names() if n in values and n not in inside and values[n] != 0]
    if beyond:
        raise TuneInputError(f"{path}: {beyond[0]} is set but {prefix}ORDER is {order}")
    crc = controller_crc(values, prefix)
    if _f32(crc) != _f32(cf.crc):
        raise TuneInputError(f"{path}: {prefix}CRC is {cf.crc} but the values give {crc} "
                             "(edited or truncated file?)")
    return cf


def _file_argument(path):
    try:
        return read_controller_file(path)
    except TuneInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_parser(subparsers, link_options):
    """Add ``tune upload`` to ``subparsers``; ``link_options(parser)`` adds --connect etc."""
    tune = subparsers.add_parser("tune", help="upload a synthesised controller to a vehicle")
    tsub = tune.add_subparsers(dest="action", metavar="ACTION", parser_class=type(tune))
    up = tsub.add_parser("upload", help="stage a state-space controller, commit it, verify it flies")
    up.add_argument("file", type=_file_argument, metavar="FILE.param",
                    help="controller file written by gcs synth (SSC_* or another prefix)")
    up.add_argument("--yes", action="store_true", help="do not ask for confirmation")
    link_options(up)
    up.set_defaults(handler=run_upload)
    return tune


def _confirm(question):
    if not sys.stdin.isatty():
        raise TuneInputError("not a terminal: refusing to change the flying controller without "
                             "confirmation (use --yes)")
    answer = input(f"{question} [y/N] ").strip().lower()
    return answer in ("y", "yes")


def _fmt(value):
    if value is None:
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{_f32(value):.7g}"


async def run_upload(args, vehicle):
    """Execute ``gcs tune upload`` on a connected vehicle; returns the exit code."""
    cf = args.file
    plan = await plan_upload(vehicle, cf, progress=_progress("download"))
    print(f"{cf.path}: {cf.prefix[:-1]} controller of order {cf.order}, CRC {cf.crc}; "
          f"{len(plan.changes)} of {plan.compared} values differ on system {vehicle.system_id}")
    for d in plan.diffs:
        print(f"  {d.name:<16} vehicle={_fmt(d.right)} file={_fmt(d.left)}")
    active = plan.active
    print(f"  flying now: {cf.active_name}={active}" + (" (the default loop)" if active == 0 else ""))
    if not args.yes and not _confirm(f"write {len(plan.changes)} values and commit CRC {cf.crc}?"):
        raise TuneInputError("not confirmed: nothing was changed")
    reported, texts = await commit_upload(vehicle, plan, progress=_progress("set"))
    print(f"committed: {cf.active_name} = {reported}" + (f" ({texts[-1]})" if texts else ""))
    return 0


@dataclass
class UploadPlan:
    """What uploading a `ControllerFile` to one vehicle will write (`plan_upload`).

    Attributes
    ----------
    file : ControllerFile
    changes : dict
        Name → value to write: the file's values that differ on the vehicle, and stale
        entries of an earlier, larger controller as 0.
    diffs : list of ParamDifference
        ``left`` the value to write, ``right`` the vehicle's.
    compared : int
        How many values were compared.
    active, commit : float
        The vehicle's ``<P>ACTIVE`` and ``<P>COMMIT`` before the upload.
    """

    file: ControllerFile
    changes: dict
    diffs: list
    compared: int
    active: float
    commit: float


async def plan_upload(vehicle, cf, progress=None):
    """Step 2 of the module docstring: download the parameters and diff them; an `UploadPlan`.

    Raises
    ------
    GcsError
        The vehicle has no such controller slot (or the download failed).
    """
    current = await vehicle.params.download(progress=progress)
    unknown = [n for n in list(cf.values) + [cf.commit_name, cf.active_name] if n not in current]
    if unknown:
        raise GcsError(f"system {vehicle.system_id} has no parameter(s) {', '.join(unknown[:5])}"
                       f"{' ...' if len(unknown) > 5 else ''}: not a vehicle with the "
                       f"{cf.prefix[:-1]} controller slot")
    wanted = {n: v for n, v in cf.values.items() if n != cf.commit_name}
    # stale entries of an earlier, larger controller: the vehicle refuses a set that holds them
    for name in cf.matrix_names() + [cf.ff_name, cf.kv_name]:
        if name not in wanted and name in current and current[name].value != 0:
            wanted[name] = 0.0
    have = {n: current[n].value for n in wanted}
    diffs = diff_params(wanted, have)
    changes = {d.name: wanted[d.name] for d in diffs}
    return UploadPlan(cf, changes, diffs, len(wanted), current[cf.active_name].value,
                      current[cf.commit_name].value)


async def commit_upload(vehicle, plan, progress=None):
    """Steps 4 and 5: write `plan`'s changes (echo-verified), commit, read ``<P>ACTIVE`` back.

    Returns
    -------
    (reported, texts)
        ``<P>ACTIVE`` as the vehicle reports it (the file's CRC) and its slot messages.

    Raises
    ------
    GcsError
        A set failed, or the vehicle refused the commit (its STATUSTEXT is the message);
        the vehicle then keeps flying the controller it had.
    """
    cf = plan.file
    # a commit acts on a change of COMMIT: clear it so re-committing the same set acts too
    if plan.commit != 0:
        await vehicle.params.set(cf.commit_name, 0)
    await vehicle.params.set_many(plan.changes, progress=progress)
    since = vehicle.channel.now()
    await vehicle.params.set(cf.commit_name, cf.crc)
    reported = (await vehicle.params.read(cf.active_name)).value
    texts = await _slot_texts(vehicle, since, cf.prefix[:-1])
    if _f32(reported) != _f32(cf.crc):
        said = " / ".join(texts) if texts else "no reason given"
        raise GcsError(f"the vehicle did not commit the controller ({cf.active_name} = {reported}): "
                       f"{said}")
    return reported, texts


async def _slot_texts(vehicle, since, tag):
    pattern = re.compile(rf"^{re.escape(tag)}: ")

    def mine(state):
        return [t.text for t in state.status_texts if t.time >= since and pattern.match(t.text)]

    try:
        await vehicle.wait_for(mine, _REASON_WAIT, "the vehicle's controller message")
    except (OperationTimeout, GcsError):
        pass
    return mine(vehicle.state)


def _progress(what):
    step = [0]

    def report(done, total):
        if total and (done == total or done * 10 // total > step[0]):
            step[0] = done * 10 // total
            print(f"{what}: {done}/{total}", file=sys.stderr, flush=True)

    return report

