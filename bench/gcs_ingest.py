"""Ground-station ingest speed: messages/s through the gcs receive path, next to pymavlink.

One capture of vehicle traffic (one MAVLink packet per datagram, as the autopilot sends
over UDP) is fed, in the same run, to

* bare pymavlink: ``MAVLink.parse_buffer`` per datagram (the baseline);
* the gcs framer alone (`gcs.link.codec.Framer`, CRC-checked, resynchronising);
* the whole gcs receive path: a `gcs.link.link.Link` into the `gcs.link.hub.Hub` of an
  `gcs.api.AsyncGroundStation` — framing, per-sender statistics, routing by system id to
  the `gcs.vehicle.Vehicle` (telemetry state update, parameter cache, mission listener)
  and every packet written to a ``.tlog`` (flushed as in operation).

Socket reads are left out of every row (they cost the same whichever parser follows).
The capture is synthesised with pymavlink in the autopilot's telemetry mix (default),
read from a ``.tlog`` (``--capture``), or recorded from a real ``autopilot`` process
(``--record S``). A capture shorter than ``--min-messages`` is fed several times over,
so every path is timed over enough messages for a rate (a few seconds of a real
vehicle are a few thousand, tens of milliseconds of parsing). Prints a table, then one
JSON line.

    python -m bench.gcs_ingest [--seconds 600] [--repeat 5] [--min-messages 30000]
                               [--capture F.tlog | --record 5]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import socket
import subprocess
import sys
import tempfile
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["main", "synthesise", "record", "read_capture", "replayed", "measure"]

# per simulated second, as the autopilot streams at 4 Hz (ArduPilot's stream groups)
_STREAM_RATE = 4


def synthesise(seconds, system_id=1):
    """Datagrams of `seconds` of an ArduPilot-like vehicle's telemetry (about 50 msgs/s)."""
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=1)
    out = []
    lat0, lon0 = 473977420, 85455940
    for tick in range(int(seconds * _STREAM_RATE)):
        t = tick / _STREAM_RATE
        ms = int(t * 1000)
        east = int(20 * math.sin(t / 10) * 90)
        msgs = [
            mavlink.MAVLink_sys_status_message(0x3F, 0x3F, 0x3F, 120, 22000, 1500, 90, 0, 0, 0, 0, 0, 0),
            mavlink.MAVLink_gps_raw_int_message(ms * 1000, 3, lat0 + tick, lon0 + east, 498000, 90,
                                                120, 500, 9000, 12),
            mavlink.MAVLink_mission_current_message(2, 5, 2, 0),
            mavlink.MAVLink_nav_controller_output_message(0.01, -0.02, 90, 91, 25, 0.1, 0.0, 0.2),
            mavlink.MAVLink_global_position_int_message(ms, lat0 + tick, lon0 + east, 498000, 10000,
                                                        500, 20, -5, 9000),
            mavlink.MAVLink_local_position_ned_message(ms, t * 0.5, 0.2, -10.0, 5.0, 0.2, 0.05),
            mavlink.MAVLink_attitude_message(ms, 0.01 * math.sin(t), -0.02, 1.57, 0.001, 0.002, 0.0),
            mavlink.MAVLink_vfr_hud_message(5.1, 5.0, 90, 45, 10.0, 0.05),
            mavlink.MAVLink_system_time_message(int(1.7e15) + ms * 1000, ms),
            mavlink.MAVLink_battery_status_message(0, 1, 1, 3000, [4100] * 10, 1500, -1, -1, 90),
            mavlink.MAVLink_rc_channels_message(ms, 8, *([1500] * 18), 255),
            mavlink.MAVLink_servo_output_raw_message(ms * 1000, 0, *([1500] * 8)),
        ]
        if tick % _STREAM_RATE == 0:
            msgs.insert(0, mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0x59 | 0x80, 4,
                mavlink.MAV_STATE_ACTIVE, 3))
            msgs.append(mavlink.MAVLink_extended_sys_state_message(0, mavlink.MAV_LANDED_STATE_IN_AIR))
        out.extend(bytes(m.pack(mav)) for m in msgs)
    return out


def read_capture(path):
    """Datagrams (one packet each) of a .tlog."""
    from gcs.files.tlog import iter_tlog_packets

    return [packet for _, packet in iter_tlog_packets(path)]


def record(seconds, frame="heli", speedup=10.0):
    """Datagrams from a real ``autopilot`` process for `seconds` of wall time.

    A raw UDP socket receives (the vehicle's udpout link) and sends one
    REQUEST_DATA_STREAM so the vehicle streams telemetry as it does to a GCS.
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    port = sock.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "autopilot.cli", "--frame", frame,
                             "--speedup", f"{speedup:g}", "--mavlink", f"udpout:127.0.0.1:{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    out, deadline, asked = [], time.monotonic() + 60, False
    try:
        while time.monotonic() < deadline:
            try:
                data, addr = sock.recvfrom(65535)
            except socket.timeout:
                continue
            if not asked:
                sock.sendto(mavlink.MAVLink_request_data_stream_message(
                    1, 1, mavlink.MAV_DATA_STREAM_ALL, _STREAM_RATE, 1).pack(gcs), addr)
                asked, deadline = True, time.monotonic() + seconds
                continue
            out.append(data)
    finally:
        proc.terminate()
        proc.wait(15)
        sock.close()
    return out


def replayed(datagrams, minimum):
    """`datagrams` repeated end to end until there are at least `minimum`; (list, times)."""
    if not datagrams:
        return [], 0
    times = max(1, math.ceil(minimum / len(datagrams)))
    return list(datagrams) * times, times


class _NullTransport:
    """Where the vehicle proxy's requests go while benchmarking (nowhere)."""

    description = "null"

    def send(self, data, peer=None):
        pass

    async def close(self):
        pass


def _run_pymavlink(datagrams):
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    n = 0
    start = time.perf_counter()
    for data in datagrams:
        n += len(parser.parse_buffer(data) or ())
    return n, time.perf_counter() - start, {}


def _run_framer(datagrams):
    from gcs.link.codec import Framer

    framer = Framer()
    n = 0
    start = time.perf_counter()
    for data in datagrams:
        n += len(framer.feed(data, datagram=True))
    return n, time.perf_counter() - start, {}


def _run_gcs(datagrams, directory):
    from gcs.api import AsyncGroundStation
    from gcs.link.codec import Encoder
    from gcs.link.link import Link
    from gcs.link.url import parse_connection_string

    path = os.path.join(directory, "ingest.tlog")
    if os.path.exists(path):
        os.unlink(path)
    gs = AsyncGroundStation(tlog=path, heartbeat_period=None)
    hub = gs.hub
    link = Link(parse_connection_string("udpin:127.0.0.1:14550"), Encoder(255, 190), hub._on_message)
    link.transport = _NullTransport()
    hub.links.append(link)
    received = link._received
    peer = ("127.0.0.1", 5760)
    start = time.perf_counter()
    for data in datagrams:
        received(data, peer, True)
    hub.tlog.flush()
    elapsed = time.perf_counter() - start
    records = hub.tlog.records
    state = gs.vehicles[1].state if 1 in gs.vehicles else None
    hub.tlog.close()
    check = {"tlog_records": records, "sent": link.packets_sent, "tlog_bytes": os.path.getsize(path),
             "vehicle_updated": bool(state is not None and state.latitude_deg is not None)}
    return link.packets_received, elapsed, check


def measure(datagrams, repeat=5):
    """Best-of-`repeat` rate for each path: {name: (messages, seconds, checks)}."""
    results = {}
    with tempfile.TemporaryDirectory() as directory:
        runs = {"pymavlink parse_buffer": _run_pymavlink, "gcs framer only": _run_framer,
                "gcs full ingest": lambda d: _run_gcs(d, directory)}
        for name, run in runs.items():
            best = None
            for _ in range(repeat):
                n, elapsed, check = run(datagrams)
                if best is None or elapsed < best[1]:
                    best = (n, elapsed, check)
            results[name] = best
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m bench.gcs_ingest", description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=600.0,
                        help="simulated seconds of telemetry to synthesise (default 600)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per path; the best counts")
    parser.add_argument("--min-messages", type=int, default=30000, metavar="N",
                        help="feed a shorter capture several times over (default 30000)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--capture", metavar="TLOG", help="use the packets of this .tlog")
    source.add_argument("--record", type=float, metavar="S",
                        help="record S wall seconds from a real autopilot (x10 speed-up)")
    args = parser.parse_args(argv)

    if args.capture:
        datagrams, what = read_capture(args.capture), f"tlog {args.capture}"
    elif args.record:
        datagrams, what = record(args.record), f"autopilot heli x10, {args.record:g} s wall"
    else:
        datagrams, what = synthesise(args.seconds), f"synthesised, {args.seconds:g} s at 4 Hz streams"
    captured = len(datagrams)
    datagrams, replays = replayed(datagrams, args.min_messages)
    size = sum(len(d) for d in datagrams)
    results = measure(datagrams, args.repeat)

    base_n, base_t, _ = results["pymavlink parse_buffer"]
    base_rate = base_n / base_t
    print(f"capture: {what}: {captured:,} datagrams, fed {replays} time(s): {len(datagrams):,} "
          f"datagrams, {size:,} bytes")
    print(f"{'path':28s} {'messages':>10s} {'seconds':>9s} {'msgs/s':>12s} {'× pymavlink':>12s}")
    for name, (n, t, _) in results.items():
        print(f"{name:28s} {n:10,d} {t:9.3f} {n / t:12,.0f} {n / t / base_rate:12.2f}")
    full_n, full_t, checks = results["gcs full ingest"]
    ok = (full_n == base_n == results["gcs framer only"][0]
          and checks["tlog_records"] == full_n + checks["sent"] and checks["vehicle_updated"])
    print(f"checks: same message count on every path, one .tlog record per message received "
          f"or sent ({checks['sent']} requests sent by the vehicle proxy), vehicle state "
          f"updated: {'yes' if ok else 'NO'}")
    result = {
        "bench": "gcs_ingest", "baseline": "pymavlink MAVLink.parse_buffer, same datagrams",
        "source": what, "captured_datagrams": captured, "replays": replays,
        "datagrams": len(datagrams), "bytes": size, "messages": full_n, "repeat": args.repeat,
        "pymavlink_msgs_per_s": round(base_rate),
        "gcs_framer_msgs_per_s": round(results["gcs framer only"][0] / results["gcs framer only"][1]),
        "gcs_full_msgs_per_s": round(full_n / full_t),
        "ratio_full_to_pymavlink": round(full_n / full_t / base_rate, 3),
        "ratio_framer_to_pymavlink": round(
            results["gcs framer only"][0] / results["gcs framer only"][1] / base_rate, 3),
        "checks_ok": ok, "tlog_bytes": checks["tlog_bytes"],
        "python": platform.python_version(), "machine": f"{platform.machine()} {os.cpu_count()} cores",
        "load_1min": round(os.getloadavg()[0], 2), "date": time.strftime("%Y-%m-%d"),
    }
    print(json.dumps(result))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
