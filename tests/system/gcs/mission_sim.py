"""A simulated mission upload: the vehicle's and the ground station's state machines
against each other through a bad path, in simulated time.

The vehicle's `autopilot.mavlink.mission_server.MissionServer` and the ground station's
`gcs.services.mission.MissionUpload` exchange real MAVLink 2 frames (packed by one side's
encoder, parsed by the other's) through a seeded path that does what `gcs.relay.LossyRelay`
does to datagrams: Gilbert bursty loss, duplication, reordering, delay and jitter, each
way, with the other traffic of a real link moving the loss chain too. Time is simulated
(the vehicle's 50 Hz update as in the runner, the ground station's retransmission
deadlines as in `run_operation`), so hundreds of seeds run in seconds and a failing seed
replays exactly. Used by `test_mission_protocol_lossy.py` and `bench.mission_lossy`.
"""

import heapq
import itertools
import random

from autopilot.mavlink.mission_server import MISSION, MissionServer, message_from_item
from gcs.services.channel import RttEstimator
from gcs.services.mission import MissionUpload
from tests.autopilot.mavlink.fake_flight import FakeFlight
from tests.system.gcs.support import mavlink, message_values

__all__ = ["HOME", "RELAY", "SIM_LIMIT", "Path", "Simulation", "held"]

HOME = (47.397742, 8.545594, 488.0)
VEHICLE, GCS = (1, 1), (255, 190)
TICK = 0.02  # the vehicle's MAVLink update period (50 Hz, autopilot.runner)
# datagrams/s besides the mission traffic, as counted on the relay in the real-process
# test: the vehicle's telemetry streams one way, the ground station's heartbeat the other
TELEMETRY_RATE, GCS_RATE = 80.0, 1.0
SIM_LIMIT = 900.0  # simulated seconds before a transfer counts as hung
# the acceptance figures (as test_relay_impairments.py)
RELAY = dict(loss=0.3, burst=3.0, duplicate=0.05, reorder=0.1, delay=0.05, jitter=0.2)


class Path:
    """One direction of the link: the impairments of `gcs.relay.LossyRelay`, simulated.

    Parameters
    ----------
    sim : Simulation
    source : tuple of int
        (system, component) the frames are packed as.
    deliver : callable(message, now)
    """

    def __init__(self, sim, source, deliver, loss=0.3, burst=3.0, duplicate=0.05, reorder=0.1,
                 delay=0.05, jitter=0.2):
        self.sim, self.deliver = sim, deliver
        self.encoder = mavlink.MAVLink(None, srcSystem=source[0], srcComponent=source[1])
        self.decoder = mavlink.MAVLink(None)
        self.duplicate, self.reorder, self.delay, self.jitter = duplicate, reorder, delay, jitter
        self.p_leave = 1.0 / burst
        self.p_enter = self.p_leave * loss / (1.0 - loss)
        self.bad = False
        self.sent = self.dropped = 0  # datagrams, the other traffic included
        self.frames = 0  # mission protocol frames offered to the path

    def _lost(self):
        self.sent += 1
        rng = self.sim.rng
        self.bad = rng.random() >= self.p_leave if self.bad else rng.random() < self.p_enter
        self.dropped += self.bad
        return self.bad

    def background(self, rate):
        """Other traffic at `rate` datagrams/s (telemetry, heartbeats): it moves the loss
        chain as it does on the relay, so a burst costs the transfer only its share."""
        def datagram(now):
            self._lost()
            self.sim.at(now + 1.0 / rate, datagram)
        self.sim.at(self.sim.rng.uniform(0.0, 1.0 / rate), datagram)

    def send(self, msg):
        self.frames += 1
        if self._lost():
            return
        rng = self.sim.rng
        data = bytes(msg.pack(self.encoder))
        for _ in range(2 if rng.random() < self.duplicate else 1):
            late = rng.uniform(0.0, 0.02) if rng.random() < self.reorder else 0.0
            due = self.sim.now + self.delay + rng.uniform(0.0, self.jitter) + late
            self.sim.at(due, lambda now, data=data: self.deliver(self.decoder.decode(bytearray(data)),
                                                                  now))


class Simulation:
    """Event queue on a simulated clock, one vehicle and one ground-station upload."""

    def __init__(self, seed, server_options=None, **impairments):
        self.rng = random.Random(seed)
        self.now = 0.0
        self._events = []
        self._order = itertools.count()
        self.flight = FakeFlight(home_set=True, home_lat_deg=HOME[0], home_lon_deg=HOME[1],
                                 home_alt_amsl=HOME[2])
        self.texts = []
        self.up = Path(self, GCS, self._to_vehicle, **impairments)
        self.down = Path(self, VEHICLE, self._to_gcs, **impairments)
        self.server = MissionServer(self.flight, self.down.send, lambda: self.now,
                                    lambda severity, text: self.texts.append(text),
                                    self.flight.status, **(server_options or {}))
        self.op = None
        self.duration = None  # simulated s from the first MISSION_COUNT to the end
        self.down.background(TELEMETRY_RATE)
        self.up.background(GCS_RATE)

    def at(self, due, action):
        heapq.heappush(self._events, (due, next(self._order), action))

    def _to_vehicle(self, msg, now):
        handler = getattr(self.server, "handle_" + msg.get_type().lower(), None)
        if handler is not None:
            handler(msg)

    def _to_gcs(self, msg, now):
        if not self.op.done:
            self.op.handle_message(msg, now)

    def _tick(self, now):
        self.server.update()
        self.at(now + TICK, self._tick)

    def upload(self, items):
        """Run one upload to its end; returns the finished operation."""
        self.op = MissionUpload(self.up.send, VEHICLE, RttEstimator(), items)
        self.at(0.0, self._tick)
        self.op.start(self.now)
        while not self.op.done and self.now < SIM_LIMIT:
            due = self._events[0][0]
            if self.op.deadline is not None and self.op.deadline <= due:
                self.now = max(self.now, self.op.deadline)
                self.op.handle_timeout(self.now)
                continue
            due, _, action = heapq.heappop(self._events)
            self.now = due
            action(due)
        self.duration = self.now
        # let the vehicle's last words (a repeated ACK, a stray request) arrive
        end = self.now + 2.0
        while self._events and self._events[0][0] < end:
            due, _, action = heapq.heappop(self._events)
            self.now = due
            action(due)
        return self.op


def held(flight):
    """The vehicle's mission as the MISSION_ITEM_INT fields it would download."""
    return [message_values(message_from_item(it, seq, MISSION, GCS))
            for seq, it in enumerate(flight.mission())]
