"""Flying a formation from the ground station: check, configure, engage, keep it fed.

`Formation` runs on the ground station's event loop:

1. `check` (reads only): every follower and a real leader heard, the virtual leader's
   id free, each helicopter's FOLL_DIST_MAX at least its offset. Nothing is changed on
   any vehicle if this fails.
2. `start`: the leader's positions begin to reach the followers (the virtual leader
   broadcasts; a real leader's GLOBAL_POSITION_INT / FOLLOW_TARGET are forwarded when
   the followers may not hear it themselves), FOLL_* are set on each helicopter
   (echo-verified), an optional take-off, then helicopters switch to FOLLOW (23) and
   planes to GUIDED with position targets from the ground station at the leader's
   rate; finally the virtual leader starts along its path.
3. `stop`: the leader falls silent and the guided updates end: helicopters hold after
   their 3 s timeout, planes loiter at their last target.

Every step that addresses several vehicles runs on all of them at once through
`gcs.group` and fails naming the vehicles that refused.
"""

import asyncio
import math
from dataclasses import dataclass

from gcs.errors import GcsError, VehicleNotFoundError
from gcs.formation.clock import SimClock
from gcs.formation.geometry import ned_offset, offset_position, rotate_offset
from gcs.formation.leader import VirtualLeader, send_to_systems
from gcs.formation.spec import FormationInputError
from gcs.group import Group, run_each
from gcs.link.codec import mavlink

__all__ = ["Formation", "FollowerError", "follower_target", "FOLLOW_MODE"]

FOLLOW_MODE = "FOLLOW"
_FORWARDED = ("GLOBAL_POSITION_INT", "FOLLOW_TARGET")
# SET_POSITION_TARGET type_mask: position only (velocity, acceleration, yaw, yaw rate ignored)
_POSITION_ONLY = (8 | 16 | 32) | (64 | 128 | 256) | 1024 | 2048


@dataclass(frozen=True)
class FollowerError:
    """Where a follower is minus where its offset puts it (m, north-east-down).

    Attributes
    ----------
    system_id : int
    north, east, down : float
    """

    system_id: int
    north: float
    east: float
    down: float

    @property
    def horizontal(self):
        """Horizontal distance from the target, m."""
        return math.hypot(self.north, self.east)

    @property
    def distance(self):
        """3-D distance from the target, m."""
        return math.sqrt(self.north ** 2 + self.east ** 2 + self.down ** 2)


def follower_target(lat, lon, height, heading, offset, frame):
    """Where a follower belongs: (lat, lon, altitude) for a leader at (`lat`, `lon`,
    altitude `height`: AMSL or above home, the result is the same kind) with course
    `heading` rad and FOLL_OFS `offset` (x, y, z) in `frame` ``ned`` or ``relative``."""
    x, y, z = offset
    north, east = rotate_offset(x, y, heading) if frame == "relative" else (x, y)
    t_lat, t_lon = offset_position(lat, lon, north, east)
    return t_lat, t_lon, height - z


class Formation:
    """A leader–follower formation driven from an `AsyncGroundStation`.

    Parameters
    ----------
    station : AsyncGroundStation
    spec : FormationSpec
    path : WaypointPath or ShapePath, optional
        The virtual leader's path (required when ``spec.leader`` is None).
    origin : tuple, optional
        (lat, lon, alt AMSL) of the path's zero; default the first follower's home.
    speedup : float, optional
        The vehicles' speed-up, if known; otherwise learnt from their time stamps.
    rate : float
        Leader broadcasts (and plane guided updates) per simulated second.
    forward : bool or None
        Forward a real leader's positions to the followers: True, False, or None to
        decide (forward unless leader and followers share one peer, i.e. one swarm
        process on a shared port, which routes them internally).
    note : callable, optional
        ``note(text)`` for progress lines.
    """

    def __init__(self, station, spec, *, path=None, origin=None, speedup=None, rate=10.0,
                 forward=None, note=None):
        if spec.leader is None and path is None:
            raise FormationInputError("a virtual leader needs a path (--path FILE or a shape)")
        self.station = station
        self.spec = spec
        self.path = path
        self.origin = origin
        self.rate = rate
        self.forward = forward
        self.clock = SimClock(speedup)
        self.leader = None
        self.copters, self.planes = (), ()
        self._note = note or (lambda text: None)
        self._tasks = []
        self._subs = []
        self.forwarded = 0

    @property
    def hub(self):
        return self.station.hub

    @property
    def group(self):
        """The followers as a `Group`."""
        return Group(self.station, self.spec.followers)

    # --- 1. checks (read only) -----------------------------------------------------------
    async def check(self, wait=10.0):
        """Refuse before changing anything: unknown ids, a taken leader id, long offsets.

        Raises
        ------
        FormationInputError
        """
        spec = self.spec
        try:
            await self.group.wait(wait)
        except VehicleNotFoundError as exc:
            raise FormationInputError(f"unknown follower id(s): {exc}{self._heard()}") from None
        if spec.leader is not None:
            try:
                await self.station.vehicle(spec.leader, wait)
            except VehicleNotFoundError:
                raise FormationInputError(
                    f"unknown leader id {spec.leader}: no heartbeat within {wait:g} s"
                    f"{self._heard()}") from None
        elif spec.leader_sysid in self.station.vehicles:
            raise FormationInputError(
                f"virtual leader id {spec.leader_sysid} is taken by a vehicle on the link; "
                "choose another with --leader-sysid")
        vehicles = [self.station.vehicles[s] for s in spec.followers]
        self.copters = tuple(v.system_id for v in vehicles if v.is_copter)
        self.planes = tuple(v.system_id for v in vehicles if not v.is_copter)
        if spec.dist_max is None and self.copters:
            limits = await run_each([self.station.vehicles[s] for s in self.copters],
                                    lambda v: v.params.read("FOLL_DIST_MAX", timeout=0.5,
                                                            retries=3))
            missing = [s for s, r in limits.items() if not r.ok]
            if missing:
                raise FormationInputError(
                    f"follower(s) {', '.join(map(str, missing))}: no FOLL_DIST_MAX parameter "
                    f"(no FOLLOW mode?): {limits[missing[0]].error}")
            spec.check_dist_max({s: r.value.value for s, r in limits.items()})

    def _heard(self):
        heard = sorted(self.station.vehicles)
        return f"; heard systems {', '.join(map(str, heard))}" if heard else "; no vehicle heard"

    # --- 2. start ----------------------------------------------------------------------
    async def start(self, takeoff=None, timeout=60.0, assemble=None):
        """Feed the followers the leader, configure and engage them (see the module doc).

        Parameters
        ----------
        takeoff : float, optional
            Arm and take off followers still on the ground to this height first, m.
        timeout : float
            Wall seconds allowed for the take-off and for the assembly.
        assemble : float, optional
            Virtual leader: hold it at the start until every follower is within this
            many metres of its place, then set off (followers close in at FOLL_POS_P,
            1/s: from 20 m away that is half a minute at the default 0.1).

        Raises
        ------
        GcsError
            Names every follower that refused a step (those before it are left as set),
            or that did not assemble in time.
        """
        spec = self.spec
        reference = spec.leader if spec.leader is not None else spec.followers[0]
        self._subs.append(self.clock.follow(self.hub, reference))
        await self._wait_clock()
        if spec.leader is None:
            await self._start_virtual_leader()
        else:
            await self._ask_leader_position()
            if self._should_forward():
                self._subs.append(self.hub.subscribe(self._forward, spec.leader))
                self._note(f"forwarding system {spec.leader}'s position to the followers")
        if self.copters:
            await self._check_all(Group(self.station, self.copters).each(
                lambda v: v.params.set_many(spec.follow_params(v.system_id)), 16), "set FOLL_*")
            self._note(f"FOLL_* set on {', '.join(map(str, self.copters))} (echo-verified)")
        if takeoff is not None:
            await self._takeoff(takeoff, timeout)
        if self.copters:
            await self._check_all(Group(self.station, self.copters).set_mode(FOLLOW_MODE),
                                  "mode FOLLOW")
            self._note(f"{', '.join(map(str, self.copters))} in FOLLOW")
        if self.planes:
            await self._check_all(Group(self.station, self.planes).set_mode("GUIDED"),
                                  "mode GUIDED")
            self._tasks.append(asyncio.get_running_loop().create_task(self._guide_planes()))
            self._note(f"{', '.join(map(str, self.planes))} in GUIDED, fed position targets")
        if self.leader is not None:
            if assemble is not None:
                await self._assemble(assemble, timeout)
            self.leader.begin()
            self._note(f"virtual leader {spec.leader_sysid} under way")

    async def _assemble(self, tolerance, timeout):
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            errors = self.errors()
            far = {s: e for s, e in errors.items() if e is None or e.distance > tolerance}
            if not far:
                self._note(f"formation assembled within {tolerance:g} m")
                return
            if loop.time() >= deadline:
                raise GcsError("formation not assembled within {:g} s: ".format(timeout) + ", ".join(
                    f"sys {s} " + ("no position" if e is None else f"{e.distance:.1f} m off")
                    for s, e in far.items()))
            await asyncio.sleep(0.05)  # poll: positions arrive with the telemetry

    async def _wait_clock(self, timeout=3.0):
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while not self.clock.synchronised and loop.time() < deadline:
            await asyncio.sleep(0.05)  # poll: time stamps arrive with the telemetry

    async def _start_virtual_leader(self):
        spec = self.spec
        origin = self.origin
        if origin is None:
            first = self.station.vehicles[spec.followers[0]]
            await first.wait_for(lambda s: s.has_home, 10.0, "the first follower's home")
            s = first.state
            origin = (s.home_latitude_deg, s.home_longitude_deg, s.home_altitude_msl)
        self.origin = origin
        self.leader = VirtualLeader(self.hub, self.path, origin, spec.followers,
                                    spec.leader_sysid, self.clock, self.rate,
                                    follow_target=spec.alt_type == 0)
        self.leader.start()
        self._note(f"virtual leader {spec.leader_sysid} broadcasting at {self.rate:g} Hz from "
                   f"{origin[0]:.7f}, {origin[1]:.7f}, {origin[2]:.1f} m")

    async def _ask_leader_position(self):
        # only GLOBAL_POSITION_INT, at the formation's rate: what the followers track
        leader = self.station.vehicles[self.spec.leader]
        try:
            await leader.set_message_interval(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, self.rate)
        except GcsError as exc:
            self._note(f"leader {self.spec.leader} kept its position rate ({exc})")

    def _should_forward(self):
        if self.forward is not None:
            return self.forward
        for link in self.hub.links:
            peer = link.peer_of(self.spec.leader)
            if peer is not None and all(link.peer_of(s) == peer for s in self.spec.followers):
                return False  # one swarm process on one port: it routes positions itself
        return True

    def _forward(self, msg):
        if msg.get_type() in _FORWARDED:
            # the leader's own frame, unchanged: the followers see its system id
            self.forwarded += send_to_systems(self.hub, bytes(msg.get_msgbuf()),
                                              self.spec.followers, log=False)

    async def _takeoff(self, height, timeout):
        grounded = [s for s in self.spec.followers
                    if (self.station.vehicles[s].state.altitude_relative or 0.0) < 0.5 * height]
        if not grounded:
            return
        group = Group(self.station, grounded)
        copters = [s for s in grounded if s in self.copters]
        if copters:
            await self._check_all(Group(self.station, copters).set_mode("GUIDED"), "mode GUIDED")
        await self._check_all(group.arm(), "arm")
        await self._check_all(group.takeoff(height, wait=True, timeout=timeout),
                              f"take-off to {height:g} m")
        self._note(f"{', '.join(map(str, grounded))} up at {height:g} m")

    @staticmethod
    async def _check_all(pending, what):
        result = await pending
        if not result.ok:
            raise GcsError(result.summary(what))
        return result

    # --- planes: position targets from the ground station ---------------------------------
    @property
    def absolute(self):
        """True when altitudes are AMSL (FOLL_ALT_TYPE 0), False for heights above home."""
        return self.spec.alt_type == 0

    def leader_state(self):
        """(lat, lon, altitude, heading rad) of the leader now, or None; the altitude is
        AMSL or above home as `absolute` says."""
        if self.leader is not None:
            s = self.leader.sample()
            alt = s.altitude_msl if self.absolute else -s.position[2]
            return s.latitude_deg, s.longitude_deg, alt, s.heading
        v = self.station.vehicles.get(self.spec.leader)
        if v is None or v.state.latitude_deg is None:
            return None
        s = v.state
        alt = s.altitude_msl if self.absolute else s.altitude_relative
        return s.latitude_deg, s.longitude_deg, alt or 0.0, s.heading or 0.0

    def _altitude_of(self, vehicle):
        s = vehicle.state
        return (s.altitude_msl if self.absolute else s.altitude_relative) or 0.0

    async def _guide_planes(self):
        period = 1.0 / self.rate
        frame = (mavlink.MAV_FRAME_GLOBAL_INT if self.absolute
                 else mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        while True:
            state = self.leader_state()
            if state is not None:
                for sysid in self.planes:
                    lat, lon, height = follower_target(*state, self.spec.offset_of(sysid),
                                                       self.spec.frame)
                    self.hub.send(mavlink.MAVLink_set_position_target_global_int_message(
                        int(self.clock.now() * 1000) & 0xFFFFFFFF, sysid,
                        mavlink.MAV_COMP_ID_AUTOPILOT1,
                        frame, _POSITION_ONLY,
                        int(round(lat * 1e7)), int(round(lon * 1e7)), height,
                        0, 0, 0, 0, 0, 0, 0, 0))
            await asyncio.sleep(self.clock.wall_delay(period))

    # --- watching ----------------------------------------------------------------------
    def errors(self):
        """`FollowerError` per follower now (None where a position is missing)."""
        state = self.leader_state()
        out = {}
        for sysid in self.spec.followers:
            v = self.station.vehicles.get(sysid)
            if state is None or v is None or v.state.latitude_deg is None:
                out[sysid] = None
                continue
            lat, lon, height = follower_target(*state, self.spec.offset_of(sysid), self.spec.frame)
            north, east = ned_offset(v.state.latitude_deg, v.state.longitude_deg, lat, lon)
            out[sysid] = FollowerError(sysid, north, east, height - self._altitude_of(v))
        return out

    # --- 3. stop -----------------------------------------------------------------------
    async def stop(self):
        """Silence the leader, stop forwarding and guided updates (idempotent)."""
        for sub in self._subs:
            sub.cancel()
        self._subs.clear()
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)  # let each one unwind
        self._tasks.clear()
        if self.leader is not None:
            await self.leader.stop()

