"""The vehicle's MAVLink endpoint: links, routing, and every server composed.

The runner calls :meth:`MavlinkEndpoint.poll` between physics ticks. One poll
reads every link, routes each message addressed to us (target system 0 or ours,
target component 0 or 1) to its server, runs the servers' timers, and sends the
heartbeat, due telemetry and queued STATUSTEXT. Everything is single-threaded and
timed by the injected clock, so lockstep and speed-up behave like real time.

A :class:`~autopilot.interface.VehicleStatus` snapshot is taken at most once per
poll and only when something needs it; items it reports as reached are sent as
MISSION_ITEM_REACHED straight away.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import fields
from typing import Callable, Collection, Sequence

from autopilot.interface import FlightInterface, VehicleStatus
from autopilot.mavlink.command_server import CommandServer
from autopilot.mavlink.ftp_server import FtpNakServer
from autopilot.mavlink.heartbeat import GcsTracker, HeartbeatServer
from autopilot.mavlink.link import Link, LinkStats, open_link
from autopilot.mavlink.log_server import DEFAULT_RATE as LOG_DATA_RATE
from autopilot.mavlink.log_server import LogServer
from autopilot.mavlink.mission_server import DEFAULT_FRAMES, DEFAULT_MISSION_COMMANDS, MissionServer
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.signing import Signing, SigningKeyError, read_key_file, write_key_file
from autopilot.mavlink.statustext import StatusTextQueue
from autopilot.mavlink.telemetry_server import TelemetryServer
from autopilot.mavlink.traffic_server import TrafficReceiver
from autopilot.mavlink.wire import COMPONENT_ID, Clock, Message, addresses, mavlink
from autopilot.params import ParamStore
from autopilot.traffic import TrafficTable

__all__ = ["CAPABILITIES", "MavlinkEndpoint"]

_log = logging.getLogger(__name__)

_P = mavlink
CAPABILITIES = (
    _P.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | _P.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | _P.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | _P.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | _P.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | _P.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | _P.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
)

Listener = Callable[[Message], None]


class MavlinkEndpoint:
    """MAVLink for one vehicle, as an ArduPilot autopilot (component 1).

    Parameters
    ----------
    flight : FlightInterface
        The flight code.
    params : ParamStore
    sysid : int
        MAVLink system id, 1..255.
    links : sequence of Link or connection string
        Strings are opened with :func:`~autopilot.mavlink.link.open_link`
        (e.g. ``"udpout:127.0.0.1:14550"``). The endpoint owns and closes them.
    clock : callable() -> float
        Seconds (simulated or wall time); every rate and timeout uses it.
    unix_clock : callable() -> float, optional
        Unix time for SYSTEM_TIME (defaults to the wall clock).
    mission_commands, mission_frames, max_mission_items
        What the mission server accepts (see :class:`MissionServer`).
    mission_item_timeout, mission_retries
        Upload pacing: an item request is re-sent after this many seconds, at
        most this many times, before the upload is cancelled.
    param_rate, param_burst
        Pacing of a full parameter list (parameters per second / per poll).
    on_reboot : callable() or None
        Called after a reboot request was accepted and the MAVLink state reset.
    extra_capabilities : int
        MAV_PROTOCOL_CAPABILITY bits added to :data:`CAPABILITIES`.
    log_store : LogStore, optional
        On-board logs to serve with the log protocol (:mod:`.log_server`) and
        whose CRC-32 MAVLink FTP's CalcFileCRC32 reports; without it log requests
        are answered as by a vehicle with no logs.
    log_flush, log_busy : callable, optional
        Flush the log being written; whether one is being written.
    log_rate : float
        LOG_DATA messages per second of the clock.
    signing_key_path : str or Path, optional
        Key file of MAVLink 2 signing (:mod:`.signing`): loaded when it exists (signing
        on from the start), written when SETUP_SIGNING sets a key, removed when it
        turns signing off. Without it a key set by SETUP_SIGNING lasts until exit.
    traffic : TrafficTable, optional
        Where other systems' GLOBAL_POSITION_INT / FOLLOW_TARGET are recorded for
        FOLLOW and separation (:mod:`.traffic_server`); default a table of our own.
    publish_position : bool
        Also record our own outgoing GLOBAL_POSITION_INT in ``traffic`` (a swarm
        sharing one table: each vehicle's broadcasts reach the others internally).
    default_rates : mapping msg id → Hz, optional
        Telemetry rates when nobody asked (overrides of the defaults).

    Attributes
    ----------
    signing : Signing
        Shared by every link; ``signing.counters`` counts accepted and rejected frames.

    Raises
    ------
    ValueError
        for a system id outside 1..255.
    LinkConfigError, LinkOpenError
        when a connection string is malformed or cannot be opened.
    """

    def __init__(self, flight: FlightInterface, params: ParamStore, sysid: int,
                 links: Sequence[Link | str], clock: Clock, *,
                 unix_clock: Callable[[], float] = time.time,
                 mission_commands: Collection[int] = DEFAULT_MISSION_COMMANDS,
                 mission_frames: Collection[int] = DEFAULT_FRAMES,
                 max_mission_items: int = 1000,
                 mission_item_timeout: float = 1.0, mission_retries: int = 7,
                 param_rate: float = 1000.0, param_burst: int = 50,
                 on_reboot: Callable[[], None] | None = None,
                 extra_capabilities: int = 0,
                 log_store=None, log_flush: Callable[[], None] | None = None,
                 log_busy: Callable[[], bool] | None = None, log_rate: float = LOG_DATA_RATE,
                 signing_key_path=None, traffic: TrafficTable | None = None,
                 publish_position: bool = False, default_rates=None):
        if not 1 <= int(sysid) <= 255:
            raise ValueError(f"MAVLink system id must be 1..255, got {sysid}")
        self.sysid = int(sysid)
        self.compid = COMPONENT_ID
        self.flight = flight
        self.params = params
        self._clock = clock
        self._now = clock()
        self._snapshot: VehicleStatus | None = None
        self._listeners: dict[str, list[Listener]] = {}
        self._on_reboot = on_reboot
        self.handler_errors = 0
        self.send_errors = 0
        self.foreign = 0  # messages addressed to another system or component
        self.links: list[Link] = []
        self.signing_key_path = signing_key_path
        key = None
        if signing_key_path is not None and os.path.exists(signing_key_path):
            key = read_key_file(signing_key_path)  # SigningKeyError (a ValueError) names the file
        self.signing = Signing(key, unix_clock)
        try:
            for link in links:
                self.links.append(open_link(link, self.sysid, self.compid) if isinstance(link, str) else link)
        except Exception:
            self.close()
            raise
        for link_id, link in enumerate(self.links):
            link.attach_signing(self.signing, link_id)

        now = self.now
        send = self.send
        self.statustexts = StatusTextQueue(send)
        self.gcs = GcsTracker(now)
        self.heartbeat = HeartbeatServer(send, now)
        self.telemetry = TelemetryServer(send, now, self.status, self.sysid,
                                         CAPABILITIES | extra_capabilities, unix_clock,
                                         errors_comm=lambda: self.rx_errors,
                                         default_rates=default_rates)
        self.traffic = TrafficReceiver(TrafficTable() if traffic is None else traffic, now)
        self._publish_position = bool(publish_position)
        self.param_server = ParamServer(params, send, now, self.statustext, param_rate, param_burst)
        self.mission_server = MissionServer(flight, send, now, self.statustext, self.status,
                                            mission_commands, mission_frames, max_mission_items,
                                            mission_item_timeout, mission_retries)
        self.command_server = CommandServer(flight, self.telemetry, send, now, self.statustext,
                                            self.status, on_reboot=self._reboot)
        self.log_server = LogServer(log_store, send, now, self.statustext, flush=log_flush,
                                    busy=log_busy, rate=log_rate)
        self.ftp_server = FtpNakServer(send, crc32=self._log_crc32)
        self._handlers: dict[str, Listener] = {
            "HEARTBEAT": self._handle_heartbeat,
            "PARAM_REQUEST_LIST": self.param_server.handle_param_request_list,
            "PARAM_REQUEST_READ": self.param_server.handle_param_request_read,
            "PARAM_SET": self.param_server.handle_param_set,
            "MISSION_COUNT": self.mission_server.handle_mission_count,
            "MISSION_ITEM_INT": self.mission_server.handle_mission_item_int,
            "MISSION_ITEM": self.mission_server.handle_mission_item,
            "MISSION_REQUEST_LIST": self.mission_server.handle_mission_request_list,
            "MISSION_REQUEST_INT": self.mission_server.handle_mission_request_int,
            "MISSION_REQUEST": self.mission_server.handle_mission_request,
            "MISSION_ACK": self.mission_server.handle_mission_ack,
            "MISSION_CLEAR_ALL": self.mission_server.handle_mission_clear_all,
            "MISSION_SET_CURRENT": self.mission_server.handle_mission_set_current,
            "COMMAND_LONG": self.command_server.handle_command_long,
            "COMMAND_INT": self.command_server.handle_command_int,
            "SET_MODE": self.command_server.handle_set_mode,
            "SET_POSITION_TARGET_LOCAL_NED": self.command_server.handle_set_position_target_local_ned,
            "SET_POSITION_TARGET_GLOBAL_INT": self.command_server.handle_set_position_target_global_int,
            "REQUEST_DATA_STREAM": self.telemetry.handle_request_data_stream,
            "FILE_TRANSFER_PROTOCOL": self.ftp_server.handle_file_transfer_protocol,
            "LOG_REQUEST_LIST": self.log_server.handle_log_request_list,
            "LOG_REQUEST_DATA": self.log_server.handle_log_request_data,
            "LOG_REQUEST_END": self.log_server.handle_log_request_end,
            "LOG_ERASE": self.log_server.handle_log_erase,
            "SETUP_SIGNING": self._handle_setup_signing,
            "GLOBAL_POSITION_INT": self.traffic.handle_global_position_int,
            "FOLLOW_TARGET": self.traffic.handle_follow_target,
        }

    # -- the runner's calls -----------------------------------------------------
    def poll(self, now: float | None = None) -> None:
        """Handle all pending input, run timers, send what is due.

        Parameters
        ----------
        now : float, optional
            The time of this poll; defaults to ``clock()``. Servers see this one
            value for the whole poll.
        """
        self._now = self._clock() if now is None else float(now)
        self._snapshot = None
        for link in self.links:
            for msg in link.receive(self._now):
                self._dispatch(msg)
        self._guard("mission timers", self.mission_server.update)
        self._guard("parameter stream", self.param_server.update)
        self._guard("heartbeat", lambda: self.heartbeat.update(self.status))
        self._guard("telemetry", self.telemetry.update)
        self._guard("log download", self.log_server.update)
        self.statustexts.flush()

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT for the pilot (split into chunks when over 50 characters)."""
        self.statustexts.add(int(severity), text)

    def close(self) -> None:
        """Close every link (idempotent)."""
        for link in self.links:
            try:
                link.close()
            except OSError:
                pass
        self.links = []

    def __enter__(self) -> "MavlinkEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- for servers and tests --------------------------------------------------
    def now(self) -> float:
        """The time of the current poll (the injected clock's value)."""
        return self._now

    def status(self) -> VehicleStatus:
        """This poll's snapshot, taken on first use (reports reached items once)."""
        if self._snapshot is None:
            self._snapshot = self.flight.status()
            if self._snapshot.reached:
                self.mission_server.report_reached(self._snapshot)
        return self._snapshot

    def send(self, msg: Message) -> None:
        """Send ``msg`` on every link."""
        if self._publish_position and isinstance(msg, mavlink.MAVLink_global_position_int_message):
            self.traffic.publish_own(msg, self.sysid)
        for link in self.links:
            try:
                link.send(msg, self._now)
            except Exception as exc:  # noqa: BLE001 - e.g. a field out of range for struct
                self.send_errors += 1
                _log.error("cannot send %s: %r", msg.get_type(), exc)
                return

    def subscribe(self, msg_type: str, listener: Listener) -> None:
        """Call ``listener(msg)`` for every message of ``msg_type`` addressed to us.

        For messages no server handles (another vehicle's GLOBAL_POSITION_INT for
        FOLLOW, RC_CHANNELS_OVERRIDE, ...) and for observing handled ones.
        """
        self._listeners.setdefault(msg_type, []).append(listener)

    def last_gcs_heartbeat(self, sysid: int | None = None) -> float | None:
        """Clock time a ground station was last heard (for a GCS failsafe)."""
        return self.gcs.last_heard(sysid)

    @property
    def rx_errors(self) -> int:
        """Bad frames, and frames refused by signing, received on all links."""
        return sum(link.stats.rx_bad + link.stats.rx_rejected for link in self.links)

    @property
    def stats(self) -> LinkStats:
        """All links' counters summed."""
        total = LinkStats()
        for link in self.links:
            for field in fields(LinkStats):
                setattr(total, field.name, getattr(total, field.name) + getattr(link.stats, field.name))
        return total

    # -- internals ------------------------------------------------------------------
    def _dispatch(self, msg: Message) -> None:
        if msg.get_srcSystem() == self.sysid and msg.get_srcComponent() == self.compid:
            return  # our own packet looped back (e.g. a broadcast link)
        if not addresses(msg, self.sysid, self.compid):
            self.foreign += 1
            return
        kind = msg.get_type()
        handler = self._handlers.get(kind)
        if handler is not None:
            self._guard(kind, lambda: handler(msg))
        for listener in self._listeners.get(kind, ()):
            self._guard(kind, lambda: listener(msg))

    def _guard(self, what: str, run: Callable[[], None]) -> None:
        try:
            run()
        except Exception as exc:  # noqa: BLE001 - bad input or a flight-code bug must not stop the loop
            self.handler_errors += 1
            _log.error("error handling %s: %r", what, exc)

    def _log_crc32(self, path: str, length: int) -> int | None:
        """CRC-32 of an on-board log named by ``path`` (first ``length`` bytes; 0: all)."""
        import re

        m = re.fullmatch(r"(?:@LOGS|/?APM/LOGS|logs)/(\d{8})\.BIN", path.strip())
        if m is None:
            return None
        store = self.log_server.store
        if store is None or store.info(int(m.group(1))) is None:
            return None
        self.log_server._flush()
        return store.crc32(int(m.group(1)), length or None)

    def _handle_heartbeat(self, msg: Message) -> None:
        self.gcs.handle_heartbeat(msg)
        if msg.type == mavlink.MAV_TYPE_GCS:
            notify = getattr(self.flight, "gcs_heartbeat", None)  # optional in FlightInterface
            if notify is not None:
                notify(self._now)

    def _handle_setup_signing(self, msg: Message) -> None:
        # An unsigned SETUP_SIGNING reaches this point only while signing is off: the
        # links drop it otherwise, so changing or clearing a key needs the current key.
        if msg.target_system != self.sysid:
            return  # a key is for one vehicle: never take it from a broadcast
        key = bytes(msg.secret_key)
        if not any(key) and msg.initial_timestamp == 0:
            self.signing.set_key(None)
            if self.signing_key_path is not None and os.path.exists(self.signing_key_path):
                os.unlink(self.signing_key_path)
            self.statustext(5, "Signing disabled")
            return
        try:
            self.signing.set_key(key)
        except SigningKeyError as exc:
            self.statustext(3, f"SETUP_SIGNING refused: {exc}")
            return
        if self.signing_key_path is None:
            self.statustext(4, "Signing enabled (key not stored: no --signing-key file)")
            return
        try:
            write_key_file(self.signing_key_path, key)
        except OSError as exc:
            self.statustext(3, f"Signing enabled, key not stored: {exc.strerror or exc}")
            return
        self.statustext(5, "Signing enabled, key stored")

    def _reboot(self) -> None:
        self.log_server.reset()
        self.telemetry.reset()
        self.param_server.reset()
        self.mission_server.reset()
        self.heartbeat.reset()
        if self._on_reboot is not None:
            self._on_reboot()

