"""``gcs signing keygen | setup | status | disable``: MAVLink 2 signing keys and their setup.

``gcs signing keygen --out FILE``
    Write a new random 32-byte key (hex, mode 0600); refuses to overwrite without ``--force``.
``gcs signing setup --connect URL --key FILE [--signing-key CURRENT]``
    Send the key to the vehicle with SETUP_SIGNING (signed with CURRENT when the vehicle
    already signs), switch to it, and wait for a heartbeat signed with it. The key
    travels in clear text: run this over a link you trust (USB, a wire, loopback).
``gcs signing status --connect URL [--signing-key FILE]``
    Whether the vehicle signs, whether its signatures check out, and the counts of
    frames accepted and rejected.
``gcs signing disable --connect URL --signing-key CURRENT``
    Turn signing off on the vehicle (an all-zero SETUP_SIGNING signed with CURRENT).
"""

import os
import sys

from gcs.errors import GcsError
from gcs.link.signing import SigningKeyError, generate_key, read_key_file, write_key_file

__all__ = ["add_parser", "run", "keygen"]


def add_parser(subparsers, link_options):
    """Add ``signing`` with its actions to `subparsers`; `link_options(parser)` adds --connect etc."""
    signing = subparsers.add_parser("signing", help="MAVLink 2 signing: make a key, set it up, check it")
    ssub = signing.add_subparsers(dest="action", metavar="ACTION", parser_class=type(signing))
    gen = ssub.add_parser("keygen", help="write a new random signing key file (mode 0600)")
    gen.add_argument("--out", required=True, metavar="FILE", help="key file to write")
    gen.add_argument("--force", action="store_true", help="overwrite an existing file")
    gen.set_defaults(func=keygen)
    setup = ssub.add_parser("setup", help="send a key to the vehicle (SETUP_SIGNING) and use it")
    setup.add_argument("--key", required=True, metavar="FILE", help="the new key file")
    link_options(setup)
    status = ssub.add_parser("status", help="show whether the vehicle signs and what was rejected")
    link_options(status)
    disable = ssub.add_parser("disable", help="turn signing off on the vehicle")
    link_options(disable)
    for p in (setup, status, disable):
        p.set_defaults(handler=run)
    return signing


def keygen(args):
    """``gcs signing keygen``: returns the exit code."""
    if os.path.exists(args.out) and not args.force:
        print(f"gcs: error: {args.out} exists; use --force to replace it", file=sys.stderr)
        return 2
    try:
        path = write_key_file(args.out, generate_key())
    except OSError as exc:
        print(f"gcs: error: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"signing key written to {path} (mode 0600)", flush=True)
    return 0


async def run(args, vehicle):
    """Run ``gcs signing setup|status|disable`` against `vehicle`; returns the exit code."""
    if args.action == "setup":
        key = read_key_file(args.key)
        status = await vehicle.setup_signing(key)
        print(f"vehicle {vehicle.system_id}: signing on, heartbeat verified with {args.key}",
              flush=True)
        _print_status(status)
        return 0
    if args.action == "disable":
        if getattr(args, "signing_key", None) is None:
            raise SigningKeyError("disable needs --signing-key with the vehicle's current key")
        await vehicle.setup_signing(None)
        print(f"vehicle {vehicle.system_id}: signing off", flush=True)
        return 0
    # status: wait for one more heartbeat so the state is current, not the first one heard
    seen = vehicle.state.last_heartbeat
    try:
        await vehicle.wait_for(lambda s: s.last_heartbeat > seen, 3.0, "a heartbeat")
    except GcsError:
        pass
    _print_status(vehicle.signing_status())
    return 0


def _print_status(status):
    print(f"vehicle signing: {status.vehicle}; ground station key loaded: "
          f"{'yes' if status.key_loaded else 'no'}", flush=True)
    print(f"frames accepted {status.accepted}, unsigned allowed {status.unsigned_allowed}, "
          f"rejected unsigned {status.rejected_unsigned}, wrong signature "
          f"{status.rejected_signature}, replayed {status.rejected_replay}", flush=True)
