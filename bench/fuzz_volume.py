"""Fuzz volume: random bytes and mutated packets into the autopilot and the ground station.

Vehicle side: the real :class:`~autopilot.runner.Runner` (helicopter, lockstep) with its
:class:`~autopilot.mavlink.MavlinkEndpoint` on an in-memory datagram link, so every
byte goes through the link's framer, the signing check, routing and the param,
mission, command, log and FTP servers, while the flight code runs. Ground-station
side: an `AsyncGroundStation` whose link is fed the bytes as datagrams, so they go
through `gcs.link.codec.Framer`, the hub, the vehicle proxy and its telemetry.

Between the garbage, valid packets are interleaved and counted: COMMAND_LONG
REQUEST_MESSAGE to the vehicle (each must be answered by a COMMAND_ACK) and HEARTBEATs to the ground
station (each must reach the hub). Memory is traced with ``tracemalloc`` after a warm-up
and at the end; wall time is reported.

Usage::

    python -m bench.fuzz_volume [--bytes 1000000] [--packets 100000] [--seed 1]
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import random
import time
import tracemalloc
from dataclasses import asdict, dataclass

from autopilot.mavlink import MavlinkEndpoint
from autopilot.mavlink.link import Link as VehicleLink
from autopilot.runner import Runner, RunnerConfig
from tests.fuzz.corpus import M, mutate, packets, to_gcs, to_vehicle

__all__ = ["SideReport", "fuzz_vehicle", "fuzz_gcs", "main"]

PROBE_SYSID = 250       # the valid requests' sender: its acknowledgements are counted
VALID_EVERY = 50        # one valid packet per this many garbage units
CHUNK = 1400            # random bytes per datagram (a UDP payload on Ethernet)


@dataclass
class SideReport:
    """What one side went through."""

    side: str
    random_bytes: int
    mutated_packets: int
    valid_sent: int
    valid_processed: int
    bad_counted: int
    seconds: float
    memory_start_kb: float
    memory_end_kb: float

    @property
    def memory_growth_kb(self) -> float:
        return self.memory_end_kb - self.memory_start_kb


class _MemoryLink(VehicleLink):
    """The vehicle's link with the bench on the far end (datagram semantics)."""

    def __init__(self):
        super().__init__("fuzz", 1, datagram=True)
        self.incoming: list[bytes] = []
        self.answers = 0
        self._reader = M.MAVLink(None)

    def _read_chunks(self, now):
        chunks, self.incoming = self.incoming, []
        return chunks

    def _write_bytes(self, data, now):
        # count the probes' COMMAND_ACKs (addressed to the probe's system) without
        # decoding every packet the vehicle sends
        if data[0] == 0xFD and data[7] == M.MAVLINK_MSG_ID_COMMAND_ACK and data[8] == 0 and data[9] == 0:
            ack = self._reader.decode(bytearray(data))
            if ack.target_system == PROBE_SYSID and ack.command == M.MAV_CMD_REQUEST_MESSAGE:
                self.answers += 1
        return True

    def close(self):
        self.incoming = []


def _units(total_bytes, total_packets, seed, valid_frames, corpus):
    """The garbage units: random datagrams then mutated packets, interleaved with valid ones."""
    rng = random.Random(seed)
    units, sent = [], 0
    made = 0
    while made < total_bytes:
        n = min(CHUNK, total_bytes - made)
        units.append(rng.randbytes(n))
        made += n
    for i in range(total_packets):
        units.append(mutate(rng.choice(corpus), rng, rng.choice(corpus)))
    rng.shuffle(units)
    out = []
    for i, unit in enumerate(units):
        out.append(unit)
        if i % VALID_EVERY == 0:
            out.append(valid_frames[sent % len(valid_frames)])
            sent += 1
    return out, sent


def _kb():
    gc.collect()
    return tracemalloc.get_traced_memory()[0] / 1024.0


def fuzz_vehicle(total_bytes=1_000_000, total_packets=100_000, seed=1, per_poll=200) -> SideReport:
    """Feed the vehicle; returns its `SideReport`."""
    link = _MemoryLink()
    box = {}

    def factory(flight, params, clock):
        box["endpoint"] = MavlinkEndpoint(flight, params, 1, [link], clock)
        return box["endpoint"]

    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, log_dir=None),
                    endpoint_factory=factory)
    endpoint = box["endpoint"]
    corpus = packets(to_vehicle(), 255, 190)
    # each probe asks for a message the vehicle does not have: one COMMAND_ACK back each
    probe = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 60000, 0, 0, 0, 0, 0, 0)
    valid = packets([probe] * 64, PROBE_SYSID, 191)
    units, sent = _units(total_bytes, total_packets, seed, valid, corpus)
    mutated = total_packets
    tracemalloc.start()
    start_kb = None
    t0 = time.perf_counter()
    warm = len(units) // 10
    for i in range(0, len(units), per_poll):
        link.incoming.extend(units[i:i + per_poll])
        runner.step(2)  # the endpoint polls every other control step (50 Hz)
        if start_kb is None and i >= warm:
            start_kb = _kb()
    runner.step(2)
    seconds = time.perf_counter() - t0
    end_kb = _kb()
    tracemalloc.stop()
    stats = endpoint.stats
    answers = link.answers
    runner.close()
    return SideReport("autopilot", total_bytes, mutated, sent, answers, stats.rx_bad, seconds,
                      start_kb or 0.0, end_kb)


class _Transport:
    """Stands in for the UDP transport: what the ground station sends is dropped."""

    def send(self, data, peer=None):
        pass

    async def close(self):
        pass


def fuzz_gcs(total_bytes=1_000_000, total_packets=100_000, seed=2, per_tick=200) -> SideReport:
    """Feed the ground station; returns its `SideReport`."""
    return asyncio.run(_fuzz_gcs(total_bytes, total_packets, seed, per_tick))


async def _fuzz_gcs(total_bytes, total_packets, seed, per_tick):
    from gcs.api import AsyncGroundStation
    from gcs.link.codec import Encoder
    from gcs.link.link import Link
    from gcs.link.url import parse_connection_string

    gs = AsyncGroundStation(heartbeat_period=None)
    link = Link(parse_connection_string("udpin:127.0.0.1:14550"), Encoder(255, 190), gs.hub._on_message)
    link.transport = _Transport()
    gs.hub.links.append(link)
    corpus = packets(to_gcs(), 1, 1)
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_HELICOPTER, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 81, 5, 4, 3)
    valid = packets([hb] * 256, 7, 1)  # system 7: its heartbeats are counted by the hub
    heard = []
    gs.hub.subscribe(lambda m: heard.append(1) if m.get_type() == "HEARTBEAT" else None, 7)
    units, sent = _units(total_bytes, total_packets, seed, valid, corpus)
    peer = ("127.0.0.1", 14551)
    tracemalloc.start()
    start_kb = None
    t0 = time.perf_counter()
    warm = len(units) // 10
    for i in range(0, len(units), per_tick):
        for unit in units[i:i + per_tick]:
            link._received(unit, peer, True)
        await asyncio.sleep(0)  # let the proxies' tasks run, as the event loop would
        if start_kb is None and i >= warm:
            start_kb = _kb()
    seconds = time.perf_counter() - t0
    end_kb = _kb()
    tracemalloc.stop()
    bad = link.counters.bad_frames + link.counters.bad_bytes
    await gs.close()
    return SideReport("ground station", total_bytes, total_packets, sent, len(heard), bad, seconds,
                      start_kb or 0.0, end_kb)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bytes", type=int, default=1_000_000)
    parser.add_argument("--packets", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    for report in (fuzz_vehicle(args.bytes, args.packets, args.seed),
                   fuzz_gcs(args.bytes, args.packets, args.seed + 1)):
        d = asdict(report)
        print(f"{report.side}: {d['random_bytes']} random bytes + {d['mutated_packets']} mutated "
              f"packets in {report.seconds:.1f} s; valid {report.valid_processed}/{report.valid_sent} "
              f"processed; {report.bad_counted} bad counted; memory "
              f"{report.memory_start_kb:.0f} -> {report.memory_end_kb:.0f} KiB "
              f"({report.memory_growth_kb:+.0f})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
