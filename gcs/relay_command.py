"""``gcs relay``: an impaired UDP link between a vehicle and a ground station, from the shell.

Example: the vehicle sends to 14551, the ground station listens on 14550, and between
them 30 % of datagrams are lost in bursts of about 4, 5 % duplicated, 10 % reordered,
each delayed 50 ms plus up to 200 ms, and the link is cut for 10 s after 60 s::

    gcs relay --listen udpin:127.0.0.1:14551 --to udpout:127.0.0.1:14550 --loss 0.3 \\
        --dup 0.05 --reorder 0.1 --delay-ms 50 --jitter-ms 200 --burst 4 \\
        --cut-at 60 --cut-for 10 --seed 1

Counters are printed every ``--report`` seconds and at the end (Ctrl-C or ``--duration``).
"""

import sys
import time

from gcs.link.url import parse_connection_string
from gcs.relay import LossyRelay

__all__ = ["add_parser", "run"]


def _fraction(text):
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{text} is not in 0..1")
    return value


def add_parser(subparsers):
    """Add ``relay`` to `subparsers` (runs offline: its ``func`` is `run`)."""
    p = subparsers.add_parser("relay", help="relay UDP with loss, bursts, duplication, "
                                            "reordering, delay, jitter and cuts")
    p.add_argument("--listen", required=True, metavar="udpin:HOST:PORT",
                   help="where the vehicle (or GCS) sends to")
    p.add_argument("--to", required=True, metavar="udpout:HOST:PORT", help="where to forward")
    p.add_argument("--loss", default="0.0", help="fraction of datagrams lost each way (0..1)")
    p.add_argument("--dup", default="0.0", help="fraction duplicated")
    p.add_argument("--reorder", default="0.0", help="fraction held back behind 1-3 later ones")
    p.add_argument("--delay-ms", type=float, default=0.0, help="one-way delay, ms")
    p.add_argument("--jitter-ms", type=float, default=0.0, help="uniform extra delay 0..J ms")
    p.add_argument("--burst", type=float, default=None, metavar="N",
                   help="losses in bursts of N datagrams on average (Gilbert model)")
    p.add_argument("--cut-at", type=float, default=None, metavar="S", help="cut the link S s in")
    p.add_argument("--cut-for", type=float, default=10.0, metavar="S", help="length of the cut")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S s")
    p.add_argument("--report", type=float, default=5.0, metavar="S", help="print counters every S s")
    return p


def _address(url, kind):
    spec = parse_connection_string(url)
    if spec.kind != kind:
        raise ValueError(f"{url!r}: expected {kind}:HOST:PORT")
    return (spec.host or "127.0.0.1", spec.port)


def run(args):
    """Run the relay; returns the exit code."""
    try:
        listen, target = _address(args.listen, "udpin"), _address(args.to, "udpout")
        relay = LossyRelay(listen, target, loss=_fraction(args.loss), duplicate=_fraction(args.dup),
                           reorder=_fraction(args.reorder), seed=args.seed,
                           delay=args.delay_ms / 1000.0, jitter=args.jitter_ms / 1000.0,
                           burst=args.burst, cut_at=args.cut_at, cut_for=args.cut_for)
    except (ValueError, OSError) as exc:
        print(f"gcs: error: relay: {exc}", file=sys.stderr)
        return 2
    relay.start()
    print(f"relaying {args.listen} -> {args.to}", flush=True)
    end = None if args.duration is None else time.monotonic() + args.duration
    next_report = time.monotonic() + args.report
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.1)  # the relay works on its own thread; this one only reports
            if time.monotonic() >= next_report:
                _print(relay)
                next_report += args.report
    except KeyboardInterrupt:
        pass
    finally:
        relay.stop()
    _print(relay)
    return 0


def _print(relay):
    print(f"a->b {relay.a_to_b}; b->a {relay.b_to_a}" + ("; CUT" if relay.cutting else ""), flush=True)
