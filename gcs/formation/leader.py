"""The virtual leader: a moving reference that broadcasts like a vehicle.

As in the thesis's formation flights, the leader need not be an aircraft: the ground
station flies a reference along a path and broadcasts it, and each follower keeps its
offset from it. The leader has its own system id (250 by default) and sends, on the
simulated clock of the vehicles (`SimClock`):

* HEARTBEAT at 1 Hz as MAV_TYPE_GENERIC (not MAV_TYPE_GCS: the followers' GCS-failsafe
  tracker must not count it as a ground station);
* GLOBAL_POSITION_INT (position, relative altitude above the formation origin,
  velocity, heading) and, unless `follow_target` is off, FOLLOW_TARGET (position with
  altitude AMSL, velocity, attitude from the heading) at `rate` Hz. A follower that has
  heard FOLLOW_TARGET uses it alone and its altitude as AMSL whatever FOLL_ALT_TYPE says
  (ArduPilot's AP_Follow does the same), so relative-altitude formations get
  GLOBAL_POSITION_INT only.

Frames go to the peers where the followers were heard (each distinct peer once: a
swarm on one shared port gets one copy), or to every peer when none is known yet.
`history` keeps what was broadcast, stamped with the vehicles' time, so tests can
compare followers against the leader at matched times.
"""

import asyncio
import contextlib
import math
from collections import deque
from dataclasses import dataclass

from gcs.formation.clock import SimClock
from gcs.formation.geometry import heading_of, offset_position
from gcs.link.codec import Encoder, mavlink

__all__ = ["VirtualLeader", "LeaderSample", "DEFAULT_LEADER_SYSID", "send_to_systems"]

DEFAULT_LEADER_SYSID = 250
_FOLLOW_CAPS = 1 | 2 | 8  # FOLLOW_TARGET est_capabilities: position, velocity, attitude


@dataclass(frozen=True)
class LeaderSample:
    """One broadcast state of the leader.

    Attributes
    ----------
    time : float
        The vehicles' time (s since boot of the clock's reference vehicle).
    path_time : float
        Seconds along the path (0 until the path begins).
    latitude_deg, longitude_deg : float
    altitude_msl : float
        m.
    position : tuple
        North, east, down from the origin, m.
    velocity : tuple
        North, east, down, m/s.
    heading : float
        rad, course over ground (the last one while hovering).
    """

    time: float
    path_time: float
    latitude_deg: float
    longitude_deg: float
    altitude_msl: float
    position: tuple
    velocity: tuple
    heading: float


def send_to_systems(hub, data, system_ids, log=True):
    """Send raw frame `data` once to each distinct peer where one of `system_ids` was heard.

    Falls back to every peer of every link when none of them has been heard. With `log`
    the frame is written to the hub's .tlog (a forwarded frame is there already, as
    received). Returns the number of datagrams sent.
    """
    sent = 0
    for link in hub.links:
        chosen = {}
        for s in system_ids:
            if link.has_system(s):
                chosen.setdefault(link.peer_of(s), s)
        for s in chosen.values():
            link.send_raw(data, s)
            sent += 1
    if not sent:
        for link in hub.links:
            link.send_raw(data, 0)
            sent += 1
    if log and hub.tlog is not None:
        hub.tlog.write(data)
    return sent


class VirtualLeader:
    """Fly `path` from `origin` and broadcast it as system `system_id`.

    Parameters
    ----------
    hub : Hub
        The ground station's core (its links carry the broadcasts).
    path : WaypointPath or ShapePath
    origin : tuple
        (latitude deg, longitude deg, altitude m AMSL) of the path's zero; relative
        altitudes are heights above it.
    targets : iterable of int
        Follower system ids (where to send); empty: every peer.
    system_id : int
    clock : SimClock, optional
        Default: a fresh real-time clock.
    rate : float
        Position broadcasts per simulated second.
    heading : float
        rad, heading before the leader first moves.
    history : int
        Samples kept in `history`.
    follow_target : bool
        Also send FOLLOW_TARGET (absolute altitude; see the module doc).
    """

    def __init__(self, hub, path, origin, targets=(), system_id=DEFAULT_LEADER_SYSID, clock=None,
                 rate=10.0, heading=0.0, history=20000, follow_target=True):
        if not 1 <= system_id <= 254:
            raise ValueError(f"leader system id must be 1..254, got {system_id}")
        if not rate > 0:
            raise ValueError("leader rate must be > 0")
        self.hub = hub
        self.path = path
        self.origin = tuple(float(x) for x in origin)
        self.targets = tuple(targets)
        self.system_id = system_id
        self.clock = clock if clock is not None else SimClock(1.0)
        self.rate = float(rate)
        self.history = deque(maxlen=history)
        self.follow_target = follow_target
        self.sent = 0
        self._encoder = Encoder(system_id, mavlink.MAV_COMP_ID_AUTOPILOT1)
        self._encoder.attach_signing(hub.signing, 0)  # signed whenever the ground station signs
        self._heading = heading
        self._begin = None     # vehicles' time at path time 0 (None: holding at the start)
        self._task = None
        self._next_heartbeat = None

    # --- control ---------------------------------------------------------------------
    @property
    def running(self):
        """True while broadcasting."""
        return self._task is not None and not self._task.done()

    @property
    def moving(self):
        """True once the path has begun."""
        return self._begin is not None

    def start(self):
        """Start broadcasting (at the path's start point until `begin`); needs a running loop."""
        if not self.running:
            self._next_heartbeat = None
            self._task = asyncio.get_running_loop().create_task(self._run())

    def begin(self, at=None):
        """Start moving along the path now (or at vehicles' time `at`)."""
        self._begin = self.clock.now() if at is None else float(at)

    async def stop(self):
        """Stop broadcasting (the leader falls silent; followers hold after their timeout)."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None

    # --- state -----------------------------------------------------------------------
    def path_time(self, t):
        """Seconds along the path at vehicles' time `t`."""
        return 0.0 if self._begin is None else max(0.0, t - self._begin)

    def sample(self, t=None):
        """The `LeaderSample` at vehicles' time `t` (default now); nothing is sent."""
        t = self.clock.now() if t is None else t
        p = self.path.sample(self.path_time(t))
        north, east, down = p.position
        lat, lon = offset_position(self.origin[0], self.origin[1], north, east)
        self._heading = heading_of(p.velocity[0], p.velocity[1], self._heading)
        return LeaderSample(t, p.t, lat, lon, self.origin[2] - down, p.position, p.velocity,
                            self._heading)

    # --- broadcasting ----------------------------------------------------------------
    def broadcast(self, t=None):
        """Send one position report (and the heartbeat when due); returns the sample."""
        s = self.sample(t)
        if self._next_heartbeat is None or s.time >= self._next_heartbeat:
            self._send(self._heartbeat_msg())
            self._next_heartbeat = s.time + 1.0
        self._send(self._global_position_msg(s))
        if self.follow_target:
            self._send(self._follow_target_msg(s))
        self.history.append(s)
        return s

    async def _run(self):
        period = 1.0 / self.rate
        while True:
            s = self.broadcast()
            due = s.time + period
            await asyncio.sleep(self.clock.wall_delay(due - self.clock.now()))

    def _send(self, msg):
        self.sent += send_to_systems(self.hub, self._encoder.pack(msg), self.targets)

    def _heartbeat_msg(self):
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
            mavlink.MAV_STATE_ACTIVE, 3)

    def _global_position_msg(self, s):
        vn, ve, vd = s.velocity
        return mavlink.MAVLink_global_position_int_message(
            _ms(s.time), _e7(s.latitude_deg), _e7(s.longitude_deg),
            int(round(s.altitude_msl * 1000)), int(round(-s.position[2] * 1000)),
            _cm(vn), _cm(ve), _cm(vd), int(round(math.degrees(s.heading) * 100)) % 36000)

    def _follow_target_msg(self, s):
        half = 0.5 * s.heading
        quaternion = [math.cos(half), 0.0, 0.0, math.sin(half)]  # level, yawed to the course
        return mavlink.MAVLink_follow_target_message(
            _ms(s.time), _FOLLOW_CAPS, _e7(s.latitude_deg), _e7(s.longitude_deg),
            float(s.altitude_msl), [float(v) for v in s.velocity], [0.0, 0.0, 0.0], quaternion,
            [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0)


def _ms(t):
    return int(max(0.0, t) * 1000.0) & 0xFFFFFFFF


def _e7(deg):
    return int(round(deg * 1e7))


def _cm(v):
    return max(-32768, min(32767, int(round(v * 100.0))))
