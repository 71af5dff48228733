"""`Vehicle`: the ground station's proxy of one system, with live state and services.

Everything here runs on the ground station's event loop; `gcs.api` wraps it for
blocking scripts.
"""

import asyncio
import copy
import math
import time
from dataclasses import dataclass

from gcs.errors import LinkLostError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.link.signing import signing_timestamp
from gcs.modes import mode_names, mode_number
from gcs.services.channel import LINK_LOST_AFTER, HubChannel
from gcs.services.command import CommandClient
from gcs.services.log_files import LogClient
from gcs.services.mission import MissionClient
from gcs.services.param import ParamClient, detect_param_encoding
from gcs.services.telemetry import TelemetryClient, VehicleState

__all__ = ["Vehicle", "LinkStatus", "SigningStatus"]

# how often to re-request what a vehicle should have sent us by now, s
_REQUEST_PERIOD = 2.0
_COPTER_TYPES = frozenset({
    mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_TYPE_HEXAROTOR,
    mavlink.MAV_TYPE_OCTOROTOR, mavlink.MAV_TYPE_TRICOPTER, mavlink.MAV_TYPE_COAXIAL,
    mavlink.MAV_TYPE_DECAROTOR, mavlink.MAV_TYPE_DODECAROTOR,
})


@dataclass(frozen=True)
class LinkStatus:
    """Link statistics of one vehicle, summed over its components and links.

    Attributes
    ----------
    packets : int
        Received, duplicates included.
    lost : int
        Missing from the sequence numbers.
    duplicates : int
    loss_fraction : float
    rate : float
        Packets per second, recent.
    age : float
        Seconds since the last packet.
    """

    packets: int
    lost: int
    duplicates: int
    loss_fraction: float
    rate: float
    age: float


@dataclass(frozen=True)
class SigningStatus:
    """MAVLink 2 signing as the ground station sees it (counters are the hub's, all links).

    Attributes
    ----------
    vehicle : str
        "off", "signed" or "verified": the vehicle's last HEARTBEAT (`VehicleState.signing`).
    key_loaded : bool
        The ground station signs what it sends and accepts only verified frames.
    accepted, unsigned_allowed, rejected_unsigned, rejected_signature, rejected_replay : int
        Verification counts since the key was first loaded.
    """

    vehicle: str
    key_loaded: bool
    accepted: int
    unsigned_allowed: int
    rejected_unsigned: int
    rejected_signature: int
    rejected_replay: int


class Vehicle:
    """One vehicle: `state`, `params`, `mission`, `commands`, `logs` and waiting helpers.

    Parameters
    ----------
    hub : Hub
    record : SystemRecord
        From the vehicle's first heartbeat.
    stream_rate : float or None
        Telemetry rate requested with REQUEST_DATA_STREAM, Hz; None requests nothing.
    """

    def __init__(self, hub, record, stream_rate=4.0):
        self.hub = hub
        self.system_id = record.system_id
        self.channel = HubChannel(hub, record.system_id, record.autopilot_component)
        self.state = VehicleState(system_id=record.system_id,
                                  component_id=record.autopilot_component)
        self.telemetry = TelemetryClient(self.channel, self.state, self._on_update)
        hb = record.heartbeat
        self.params = ParamClient(self.channel, detect_param_encoding(hb.autopilot))
        self.mission = MissionClient(self.channel)
        self.commands = CommandClient(self.channel)
        self.logs = LogClient(self.channel)
        self.stream_rate = stream_rate
        self._waiters = []
        self._last_requests = {}
        self.telemetry.handle_message(hb)

    # --- lifecycle -------------------------------------------------------------------
    def start(self):
        """Start the services' subscriptions."""
        self.telemetry.start()
        self.params.start()
        self.mission.start()

    def stop(self):
        """Stop the services' subscriptions."""
        self.telemetry.stop()
        self.params.stop()
        self.mission.stop()

    # --- status ----------------------------------------------------------------------
    @property
    def connected(self):
        """True while heartbeats arrive (none for `LINK_LOST_AFTER` s means lost)."""
        return self.channel.now() - self.state.last_heartbeat < LINK_LOST_AFTER

    @property
    def is_copter(self):
        """True for rotorcraft (ArduCopter mode table, heli included)."""
        return self.state.mav_type in _COPTER_TYPES

    @property
    def mode_names(self):
        """The mode names valid for this vehicle type."""
        return sorted(mode_names(self.state.mav_type).values())

    def link_status(self):
        """Summed `LinkStatus` of this vehicle's components on all links."""
        now = self.channel.now()
        stats = list(self.hub.sender_statistics(self.system_id).values())
        if not stats:
            return LinkStatus(0, 0, 0, 0.0, 0.0, math.inf)
        received = sum(s.sequence.received for s in stats)
        lost = sum(s.sequence.lost for s in stats)
        return LinkStatus(
            packets=sum(s.packets for s in stats), lost=lost,
            duplicates=sum(s.sequence.duplicates for s in stats),
            loss_fraction=lost / (lost + received) if lost + received else 0.0,
            rate=sum(s.rate(now) for s in stats), age=min(s.age(now) for s in stats))

    def signing_status(self):
        """The `SigningStatus` of this vehicle's link."""
        c = self.hub.signing.counters
        return SigningStatus(self.state.signing, self.hub.signing.enabled, c.accepted,
                             c.unsigned_allowed, c.rejected_unsigned, c.rejected_signature,
                             c.rejected_replay)

    async def setup_signing(self, key, timeout=10.0):
        """Give the vehicle signing key `key` (SETUP_SIGNING) and switch this ground station to it.

        The message travels signed with the key loaded now, if any (a vehicle that already
        signs accepts a new key only that way), and in clear text: do this over a link you
        trust. There is no acknowledgement in MAVLink, so success is a heartbeat signed
        with the new key, verified here. ``key=None`` turns signing off on both sides.

        Raises
        ------
        OperationTimeout
            when no heartbeat signed with the new key (or, for None, no unsigned one)
            arrives within `timeout` seconds; the ground station's key is put back.
        """
        old = self.hub.signing.key
        secret = bytes(32) if key is None else bytes(key)
        stamp = 0 if key is None else signing_timestamp(time.time())
        msg = mavlink.MAVLink_setup_signing_message(self.system_id, self.channel.component_id,
                                                    secret, stamp)
        want = "off" if key is None else "verified"
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        try:
            while True:
                # SETUP_SIGNING is not acknowledged and may be lost: repeat it, under the
                # old key, until the vehicle's heartbeat shows the new state
                if old is not None:
                    self.hub.set_signing_key(old)
                self.hub.send(msg)
                self.hub.set_signing_key(key)
                self.state.signing = "pending"
                try:
                    await self.wait_for(lambda s: s.signing == want,
                                        min(2.5, max(0.1, deadline - loop.time())),
                                        f"a heartbeat with signing {want}")
                    return self.signing_status()
                except OperationTimeout:
                    if loop.time() >= deadline:
                        raise
        except BaseException:
            self.hub.set_signing_key(old)
            raise

    def snapshot(self):
        """A copy of the state, safe to keep."""
        return copy.deepcopy(self.state)

    # --- waiting ---------------------------------------------------------------------
    async def wait_for(self, predicate, timeout, description="condition"):
        """Wait until ``predicate(state)`` is true; returns the state.

        Raises
        ------
        OperationTimeout
            After `timeout` seconds.
        LinkLostError
            If the vehicle stops sending heartbeats meanwhile.
        """
        if predicate(self.state):
            return self.state
        loop = asyncio.get_running_loop()
        fut = loop.create_future()
        entry = (predicate, fut)
        self._waiters.append(entry)
        deadline = loop.time() + timeout
        try:
            while True:
                remaining = deadline - loop.time()
                if remaining <= 0:
                    raise OperationTimeout(f"timed out after {timeout:g} s waiting for {description}")
                done, _ = await asyncio.wait({fut}, timeout=min(remaining, 0.5))
                if done:
                    fut.result()
                    return self.state
                if not self.connected:
                    raise LinkLostError(f"vehicle {self.system_id} lost (no heartbeat for "
                                        f"{LINK_LOST_AFTER:g} s) while waiting for {description}")
        finally:
            if entry in self._waiters:
                self._waiters.remove(entry)

    # --- actions ---------------------------------------------------------------------
    async def arm(self, force=False, wait=True, timeout=5.0):
        """Arm; with `wait`, return once the heartbeat shows armed. Returns the `CommandAck`."""
        ack = await self.commands.arm(force)
        if wait:
            await self.wait_for(lambda s: s.armed, timeout, "armed in the heartbeat")
        return ack

    async def disarm(self, force=False, wait=True, timeout=5.0):
        """Disarm; with `wait`, return once the heartbeat shows disarmed. Returns the `CommandAck`."""
        ack = await self.commands.disarm(force)
        if wait:
            await self.wait_for(lambda s: not s.armed, timeout, "disarmed in the heartbeat")
        return ack

    async def set_mode(self, name, wait=True, timeout=5.0):
        """Switch to an ArduPilot mode by name (e.g. ``GUIDED``).

        Raises
        ------
        UnknownModeError
            The name is not valid for this vehicle type (the message lists the valid ones).
        CommandError
            The vehicle refused.

        Returns
        -------
        CommandAck
        """
        number = mode_number(self.state.mav_type, name)
        ack = await self.commands.set_mode_number(number)
        if wait:
            await self.wait_for(lambda s: s.custom_mode == number, timeout,
                                f"mode {name.upper()} in the heartbeat")
        return ack

    async def takeoff(self, altitude, wait=False, timeout=60.0):
        """Take off to `altitude` m above home.

        Copters switch to GUIDED and send NAV_TAKEOFF (as MAVSDK does on ArduPilot);
        planes switch to TAKEOFF mode, which climbs to the TKOFF_ALT parameter.
        With `wait`, return once 90 % of the altitude is reached.
        """
        if self.is_copter:
            if self.state.mode != "GUIDED":
                await self.set_mode("GUIDED")
            await self.commands.takeoff(altitude)
        else:
            await self.set_mode("TAKEOFF")
        if wait:
            await self.wait_for(
                lambda s: s.altitude_relative is not None and s.altitude_relative >= 0.9 * altitude,
                timeout, f"altitude {altitude:g} m")

    async def land(self):
        """Land at the current position."""
        await self.commands.land()

    async def return_to_launch(self):
        """Return to launch."""
        await self.commands.return_to_launch()

    async def start_mission(self, first_item=0, last_item=0):
        """MAV_CMD_MISSION_START."""
        await self.commands.mission_start(first_item, last_item)

    async def set_message_interval(self, message_id, rate_hz):
        """Ask for a message at `rate_hz`."""
        await self.commands.set_message_interval(message_id, rate_hz)

    async def request_message(self, message_id):
        """Ask for one message now."""
        await self.commands.request_message(message_id)

    async def reposition(self, latitude_deg, longitude_deg, altitude):
        """Fly to a point (GUIDED)."""
        await self.commands.reposition(latitude_deg, longitude_deg, altitude)

    # --- internals -------------------------------------------------------------------
    def _on_update(self, state, msg):
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self._keep_requesting(state)
        elif kind == "AUTOPILOT_VERSION":
            self.params.encoding = detect_param_encoding(state.autopilot, state.capabilities)
        for predicate, fut in list(self._waiters):
            if fut.done():
                continue
            try:
                if predicate(state):
                    fut.set_result(True)
            except Exception as exc:  # the caller's predicate: hand its error back
                fut.set_exception(exc)

    def _keep_requesting(self, state):
        # fire-and-forget requests repeated until the vehicle sends what we need
        if self.stream_rate and state.latitude_deg is None:
            self._request_once("streams", lambda: mavlink.MAVLink_request_data_stream_message(
                self.system_id, self.channel.component_id, mavlink.MAV_DATA_STREAM_ALL,
                int(self.stream_rate), 1))
        if state.capabilities is None:
            self._request_once("version", lambda: self._request_message_msg(
                mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
        if not state.has_home:
            self._request_once("home", lambda: self._request_message_msg(
                mavlink.MAVLINK_MSG_ID_HOME_POSITION))

    def _request_once(self, key, build):
        now = self.channel.now()
        if now - self._last_requests.get(key, -math.inf) >= _REQUEST_PERIOD:
            self._last_requests[key] = now
            self.channel.send(build())

    def _request_message_msg(self, message_id):
        return mavlink.MAVLink_command_long_message(
            self.system_id, self.channel.component_id, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
            message_id, 0, 0, 0, 0, 0, 0)
