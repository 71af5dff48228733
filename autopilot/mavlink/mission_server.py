"""Mission protocol server (mavlink.io/en/services/mission), ArduPilot flavoured.

Upload: MISSION_COUNT → we send MISSION_REQUEST_INT(seq) per item (re-sent after
``item_timeout``, at most ``retries`` times) → MISSION_ITEM_INT (legacy
MISSION_ITEM accepted) → MISSION_ACK; an item that arrives out of order (jitter, or an
attempt the ground station restarted) is answered by requesting the expected one
again, never by an error ACK. The new list reaches the flight code through
``FlightInterface.set_mission`` only after the last item arrived and every item
was valid; an abandoned, cancelled or refused upload leaves the old mission
untouched. Download: MISSION_REQUEST_LIST → MISSION_COUNT → the ground station
requests each item → its MISSION_ACK. MISSION_CLEAR_ALL → MISSION_ACK.

Item 0 is home (ArduPilot convention): a download reports the current home there.
Fence (1) and rally (2) lists are stored here and round-trip, but nothing enforces
them, so AUTOPILOT_VERSION does not advertise MISSION_FENCE/MISSION_RALLY.

Coordinates: global frames carry degrees (1e7 integers in MISSION_ITEM_INT); for
other frames ``lat_deg``/``lon_deg`` hold param5/param6 unscaled.

NaN in param1..param4 means "not set / default" in MAVLink: QGroundControl writes
``null`` for a waypoint's yaw and MAVSDK sends it as NaN. As ArduPilot does, such a
parameter is stored as 0 (the flight code only sees finite numbers); an infinite
one is refused with MAV_MISSION_INVALID_PARAMn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Collection, Mapping, Sequence

from autopilot.interface import CommandOutcome, FlightInterface, MissionItem, Outcome, VehicleStatus
from autopilot.mavlink.messages import build_mission_current, build_mission_item_reached
from autopilot.mavlink.wire import (GLOBAL_FRAMES, Clock, Message, Sender, Severity, deg_to_e7,
                                    e7_to_deg, mavlink, normalise_frame)

__all__ = [
    "MISSION", "FENCE", "RALLY",
    "DEFAULT_MISSION_COMMANDS", "FENCE_COMMANDS", "RALLY_COMMANDS", "LOCATION_COMMANDS",
    "DEFAULT_FRAMES",
    "Step", "UploadOperation", "DownloadOperation", "MissionServer",
    "item_from_message", "message_from_item",
]

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY

DEFAULT_MISSION_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM, mavlink.MAV_CMD_NAV_LOITER_TIME,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_TAKEOFF,
    mavlink.MAV_CMD_DO_JUMP, mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_DO_SET_HOME,
})
FENCE_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
})
RALLY_COMMANDS = frozenset({mavlink.MAV_CMD_NAV_RALLY_POINT})
# Commands whose x/y/z are a position: their frame must be one we can fly.
LOCATION_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM, mavlink.MAV_CMD_NAV_LOITER_TURNS,
    mavlink.MAV_CMD_NAV_LOITER_TIME, mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_TAKEOFF,
    mavlink.MAV_CMD_NAV_LOITER_TO_ALT, mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT,
}) | FENCE_COMMANDS | RALLY_COMMANDS
DEFAULT_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    # above terrain: the plane's AUTO flies them over its terrain database (else above home)
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})

StatusText = Callable[[int, str], None]
StatusProvider = Callable[[], VehicleStatus]
_TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}


class Step(Enum):
    IDLE = "idle"
    WAITING_FOR_ITEM = "waiting for item"
    SENDING = "sending"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class _Peer:
    sysid: int
    compid: int


# -- item conversion ----------------------------------------------------------
def item_from_message(msg: Message) -> MissionItem:
    """A MissionItem (SI, degrees) from MISSION_ITEM_INT or legacy MISSION_ITEM."""
    is_int = msg.get_type() == "MISSION_ITEM_INT"
    if msg.frame in GLOBAL_FRAMES:
        lat = e7_to_deg(msg.x) if is_int else float(msg.x)
        lon = e7_to_deg(msg.y) if is_int else float(msg.y)
    else:
        lat, lon = float(msg.x), float(msg.y)
    p1, p2, p3, p4 = (_unset_to_zero(v) for v in (msg.param1, msg.param2, msg.param3, msg.param4))
    return MissionItem(command=msg.command, frame=normalise_frame(msg.frame),
                       param1=p1, param2=p2, param3=p3, param4=p4,
                       lat_deg=lat, lon_deg=lon, alt=msg.z, autocontinue=bool(msg.autocontinue))


def _unset_to_zero(value: float) -> float:
    """MAVLink's NaN ("not set") as 0, ArduPilot's stored default; other values unchanged."""
    return 0.0 if math.isnan(value) else value


def message_from_item(item: MissionItem, seq: int, mission_type: int, target: tuple[int, int],
                      as_int: bool = True, current: bool = False) -> Message:
    """MISSION_ITEM_INT (or MISSION_ITEM) for ``item`` at ``seq``."""
    fields = (target[0], target[1], seq, item.frame, item.command, int(current),
              int(item.autocontinue), item.param1, item.param2, item.param3, item.param4)
    if as_int:
        if item.frame in GLOBAL_FRAMES:
            x, y = deg_to_e7(item.lat_deg), deg_to_e7(item.lon_deg)
        else:
            x, y = _int32(item.lat_deg), _int32(item.lon_deg)
        return mavlink.MAVLink_mission_item_int_message(*fields, x, y, item.alt, mission_type)
    return mavlink.MAVLink_mission_item_message(*fields, item.lat_deg, item.lon_deg, item.alt,
                                                mission_type)


# -- operations ---------------------------------------------------------------
class UploadOperation:
    """Receiving one list from a ground station.

    Parameters
    ----------
    mission_type, count, peer
        What is being uploaded and by whom.
    send, clock
        Injected sender and clock.
    validate : callable(item) -> MAV_MISSION_RESULT
        ACCEPTED or the error for one item.
    item_timeout, retries
        A request is re-sent after ``item_timeout`` s, at most ``retries`` times;
        then the upload fails with MAV_MISSION_OPERATION_CANCELLED. The defaults give
        up 8 s after the last item, as ArduPilot does: on a bursty link the ground
        station's repeats can all be lost for several seconds, and a cancelled upload
        starts again from item 0.
    """

    def __init__(self, mission_type: int, count: int, peer: _Peer, send: Sender, clock: Clock,
                 validate: Callable[[MissionItem], int], item_timeout: float = 1.0, retries: int = 7):
        self.mission_type = mission_type
        self.count = count
        self.peer = peer
        self._send = send
        self._clock = clock
        self._validate = validate
        self.item_timeout = item_timeout
        self.retries = retries
        self.items: list[MissionItem] = []
        self.step = Step.IDLE
        self.result: int | None = None
        self.reason = ""
        self._sent_at = 0.0
        self._tries = 0
        self._asked: dict[int, int] = {}   # seq -> requests sent for it
        self._copies: dict[int, int] = {}  # seq -> copies received of it (accepted ones)

    @property
    def finished(self) -> bool:
        return self.step in (Step.DONE, Step.FAILED)

    def start(self) -> None:
        self.step = Step.WAITING_FOR_ITEM
        self._request(0)

    def handle_item(self, msg: Message) -> None:
        if self.step is not Step.WAITING_FOR_ITEM or msg.mission_type != self.mission_type:
            return
        expected = len(self.items)
        if msg.seq < expected:
            # A duplicate. More copies than we asked for means the ground station is
            # retransmitting because our request for the next item was lost: ask again
            # now. Copies we asked for ourselves are echoes of our own repeated requests;
            # answering those too would repeat every later item twice (an endless chain).
            self._copies[msg.seq] = self._copies.get(msg.seq, 1) + 1
            if self._copies[msg.seq] > self._asked.get(msg.seq, 0):
                self._request(expected)
            return
        if msg.seq > expected:
            # Ahead of the one we wait for: delayed past a later one by jitter, or left over
            # from an attempt the ground station restarted. ArduPilot answers MISSION_ACK
            # INVALID_SEQUENCE and carries on, but that ACK ends the upload in MAVSDK
            # (UploadWorkItem::process_mission_ack) and in QGC unless it believes the
            # vehicle is ArduPilot (PlanManager::_handleMissionAck ignores it only then),
            # so we re-request the expected item instead: every client answers a
            # request, and the upload goes on.
            self._request(expected)
            return
        item = item_from_message(msg)
        result = self._validate(item)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self._fail(result, f"item {msg.seq} (command {item.command}, frame {msg.frame}) "
                               f"refused: {_result_name(result)}")
            return
        self.items.append(item)
        if len(self.items) == self.count:
            self.step = Step.DONE
        else:
            self._request(len(self.items))

    def cancel(self, reason: str = "cancelled by ground station") -> None:
        if not self.finished:
            self.step = Step.FAILED
            self.result = mavlink.MAV_MISSION_OPERATION_CANCELLED
            self.reason = reason

    def update(self) -> None:
        if self.step is not Step.WAITING_FOR_ITEM:
            return
        if self._clock() - self._sent_at < self.item_timeout:
            return
        if self._tries > self.retries:
            self._fail(mavlink.MAV_MISSION_OPERATION_CANCELLED,
                       f"no item {len(self.items)} after {self.retries} retries")
            return
        self._request(len(self.items), retry=True)

    def _request(self, seq: int, retry: bool = False) -> None:
        self._tries = self._tries + 1 if retry else 1
        self._asked[seq] = self._asked.get(seq, 0) + 1
        self._sent_at = self._clock()
        self._send(mavlink.MAVLink_mission_request_int_message(
            self.peer.sysid, self.peer.compid, seq, self.mission_type))

    def _fail(self, result: int, reason: str) -> None:
        self.step = Step.FAILED
        self.result = result
        self.reason = reason
        self._send(mavlink.MAVLink_mission_ack_message(
            self.peer.sysid, self.peer.compid, result, self.mission_type))


class DownloadOperation:
    """Sending one list to a ground station: answers its requests from a snapshot.

    Ends on the ground station's MISSION_ACK, or silently after ``idle_timeout``
    seconds without a request (the ground station drives the retries).
    """

    def __init__(self, mission_type: int, items: Sequence[MissionItem], peer: _Peer, send: Sender,
                 clock: Clock, current: int = -1, idle_timeout: float = 5.0):
        self.mission_type = mission_type
        self.items = list(items)
        self.peer = peer
        self._send = send
        self._clock = clock
        self.current = current
        self.idle_timeout = idle_timeout
        self.step = Step.IDLE
        self._last = 0.0

    @property
    def finished(self) -> bool:
        return self.step in (Step.DONE, Step.FAILED)

    def start(self) -> None:
        self.step = Step.SENDING
        self._last = self._clock()
        self._send(mavlink.MAVLink_mission_count_message(
            self.peer.sysid, self.peer.compid, len(self.items), self.mission_type))

    def handle_request(self, msg: Message) -> None:
        self._last = self._clock()
        send_item(self.items, msg, self.mission_type, self._send, self.current)

    def handle_ack(self, msg: Message) -> None:
        self.step = Step.DONE

    def update(self) -> None:
        if self.step is Step.SENDING and self._clock() - self._last > self.idle_timeout:
            self.step = Step.FAILED


def send_item(items: Sequence[MissionItem], request: Message, mission_type: int, send: Sender,
              current: int = -1) -> None:
    """Answer a MISSION_REQUEST(_INT) with the item in the same encoding, or an ACK error."""
    target = (request.get_srcSystem(), request.get_srcComponent())
    if not 0 <= request.seq < len(items):
        send(mavlink.MAVLink_mission_ack_message(target[0], target[1],
                                                 mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type))
        return
    as_int = request.get_type() == "MISSION_REQUEST_INT"
    send(message_from_item(items[request.seq], request.seq, mission_type, target, as_int,
                           current=request.seq == current))


# -- server -------------------------------------------------------------------
class MissionServer:
    """The vehicle's half of the mission protocol for mission, fence and rally lists.

    Parameters
    ----------
    flight : FlightInterface
        Owner of the mission (type 0).
    send, clock
        Injected sender and clock.
    statustext : callable(severity, text)
    status : callable() -> VehicleStatus
        Current snapshot (home for item 0, mission_current).
    supported_commands : collection of int
        MAV_CMD numbers accepted in a mission; others are refused with
        MAV_MISSION_UNSUPPORTED. The flight code may pass a larger set.
    supported_frames : collection of int
        Frames accepted for items with a position (MAV_MISSION_UNSUPPORTED_FRAME).
    max_items : int
        Longest list accepted (MAV_MISSION_NO_SPACE).
    item_timeout, retries
        Upload request pacing (see :class:`UploadOperation`).
    """

    def __init__(self, flight: FlightInterface, send: Sender, clock: Clock, statustext: StatusText,
                 status: StatusProvider,
                 supported_commands: Collection[int] = DEFAULT_MISSION_COMMANDS,
                 supported_frames: Collection[int] = DEFAULT_FRAMES,
                 max_items: int = 1000, item_timeout: float = 1.0, retries: int = 7):
        self.flight = flight
        self._send = send
        self._clock = clock
        self._statustext = statustext
        self._status = status
        self.commands: Mapping[int, frozenset[int]] = {
            MISSION: frozenset(supported_commands), FENCE: FENCE_COMMANDS, RALLY: RALLY_COMMANDS}
        self.frames = frozenset(supported_frames)
        self.max_items = max_items
        self.item_timeout = item_timeout
        self.retries = retries
        self.stored: dict[int, list[MissionItem]] = {FENCE: [], RALLY: []}
        self.upload: UploadOperation | None = None
        self.download: DownloadOperation | None = None
        self._last_upload: tuple[_Peer, int, int, int] | None = None  # for re-ACKing a repeated last item

    # -- lists ------------------------------------------------------------------
    def items(self, mission_type: int) -> list[MissionItem]:
        """The list of ``mission_type`` as a download reports it (item 0 = current home)."""
        if mission_type != MISSION:
            return list(self.stored[mission_type])
        items = list(self.flight.mission())
        status = self._status()
        if status.home_set:
            home = MissionItem(command=mavlink.MAV_CMD_NAV_WAYPOINT, frame=mavlink.MAV_FRAME_GLOBAL,
                               lat_deg=status.home_lat_deg, lon_deg=status.home_lon_deg,
                               alt=status.home_alt_amsl)
            items = [home] + items[1:]
        return items

    # -- upload -----------------------------------------------------------------
    def handle_mission_count(self, msg: Message) -> None:
        peer = _Peer(msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.mission_type
        if kind not in self.commands:
            self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, kind)
            return
        if self.upload is not None and not self.upload.finished and self.upload.peer != peer:
            self._ack(peer, mavlink.MAV_MISSION_DENIED, kind)
            self._statustext(Severity.WARNING, "mission upload refused: another upload in progress")
            return
        if msg.count > self.max_items:
            self._ack(peer, mavlink.MAV_MISSION_NO_SPACE, kind)
            self._statustext(Severity.WARNING, f"{_TYPE_NAMES[kind]} of {msg.count} items refused: "
                                               f"at most {self.max_items}")
            return
        if msg.count == 0:
            self.upload = None
            self._ack(peer, self._apply(kind, []), kind)
            return
        self.upload = UploadOperation(kind, msg.count, peer, self._send, self._clock,
                                      lambda item: self.validate(kind, item),
                                      self.item_timeout, self.retries)
        self.upload.start()

    def handle_mission_item_int(self, msg: Message) -> None:
        self._handle_item(msg)

    def handle_mission_item(self, msg: Message) -> None:
        self._handle_item(msg)

    def _handle_item(self, msg: Message) -> None:
        peer = _Peer(msg.get_srcSystem(), msg.get_srcComponent())
        upload = self.upload
        if upload is None or upload.finished or upload.peer != peer:
            last = self._last_upload
            if last is not None and last[0] == peer and last[1] == msg.mission_type \
                    and msg.seq == last[2] - 1:
                self._ack(peer, last[3], msg.mission_type)  # our ACK was lost: repeat it
            return
        upload.handle_item(msg)
        if upload.step is Step.DONE:
            result = self._apply(upload.mission_type, upload.items)
            self._ack(peer, result, upload.mission_type)
            self._last_upload = (peer, upload.mission_type, upload.count, result)
        if upload.finished:
            self._finish_upload()

    def validate(self, mission_type: int, item: MissionItem) -> int:
        """MAV_MISSION_ACCEPTED or the error code for one item."""
        if item.command not in self.commands[mission_type]:
            return mavlink.MAV_MISSION_UNSUPPORTED
        for n, value in enumerate((item.param1, item.param2, item.param3, item.param4)):
            if not math.isfinite(value):
                return mavlink.MAV_MISSION_INVALID_PARAM1 + n
        if item.command in LOCATION_COMMANDS:
            if item.frame not in self.frames:
                return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
            if not (math.isfinite(item.lat_deg) and -90.0 <= item.lat_deg <= 90.0):
                return mavlink.MAV_MISSION_INVALID_PARAM5_X
            if not (math.isfinite(item.lon_deg) and -180.0 <= item.lon_deg <= 180.0):
                return mavlink.MAV_MISSION_INVALID_PARAM6_Y
            if not math.isfinite(item.alt):
                return mavlink.MAV_MISSION_INVALID_PARAM7
        return mavlink.MAV_MISSION_ACCEPTED

    def _apply(self, mission_type: int, items: list[MissionItem]) -> int:
        if mission_type != MISSION:
            self.stored[mission_type] = list(items)
            return mavlink.MAV_MISSION_ACCEPTED
        outcome = _call(self.flight.set_mission, items)
        if outcome.ok:
            return mavlink.MAV_MISSION_ACCEPTED
        self._statustext(Severity.WARNING, f"mission refused: {outcome.reason or outcome.outcome.name}")
        if outcome.outcome in (Outcome.DENIED, Outcome.TEMPORARILY_REJECTED):
            return mavlink.MAV_MISSION_DENIED
        return mavlink.MAV_MISSION_ERROR

    def _finish_upload(self) -> None:
        upload = self.upload
        if upload is not None and upload.step is Step.FAILED and upload.reason:
            self._statustext(Severity.WARNING, f"{_TYPE_NAMES[upload.mission_type]} upload failed: "
                                               f"{upload.reason}; previous list kept")
        self.upload = None

    # -- download ---------------------------------------------------------------
    def handle_mission_request_list(self, msg: Message) -> None:
        peer = _Peer(msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.mission_type
        if kind not in self.commands:
            self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, kind)
            return
        current = self._status().mission_current if kind == MISSION else -1
        self.download = DownloadOperation(kind, self.items(kind), peer, self._send, self._clock, current)
        self.download.start()

    def handle_mission_request_int(self, msg: Message) -> None:
        self._handle_request(msg)

    def handle_mission_request(self, msg: Message) -> None:
        self._handle_request(msg)

    def _handle_request(self, msg: Message) -> None:
        kind = msg.mission_type
        peer = _Peer(msg.get_srcSystem(), msg.get_srcComponent())
        download = self.download
        if download is not None and not download.finished and download.peer == peer \
                and download.mission_type == kind:
            download.handle_request(msg)
        elif kind in self.commands:
            # a request without a preceding list (or after it timed out): answer from the live list
            current = self._status().mission_current if kind == MISSION else -1
            send_item(self.items(kind), msg, kind, self._send, current)
        else:
            self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, kind)

    def handle_mission_ack(self, msg: Message) -> None:
        peer = _Peer(msg.get_srcSystem(), msg.get_srcComponent())
        if self.download is not None and self.download.peer == peer:
            self.download.handle_ack(msg)
            self.download = None
        elif self.upload is not None and self.upload.peer == peer and not self.upload.finished:
            self.upload.cancel()  # a ground station ACK during an upload aborts it
            self._finish_upload()

    # -- other ------------------------------------------------------------------
    def handle_mission_clear_all(self, msg: Message) -> None:
        peer = _Peer(msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.mission_type
        kinds = list(self.commands) if kind == mavlink.MAV_MISSION_TYPE_ALL else [kind]
        if not set(kinds) <= set(self.commands):
            self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, kind)
            return
        if self.upload is not None and self.upload.mission_type in kinds:
            self.upload.cancel("cleared")
            self.upload = None
        results = [self._apply(k, []) for k in kinds]
        failed = [r for r in results if r != mavlink.MAV_MISSION_ACCEPTED]
        self._ack(peer, failed[0] if failed else mavlink.MAV_MISSION_ACCEPTED, kind)

    def handle_mission_set_current(self, msg: Message) -> None:
        outcome = _call(self.flight.set_mission_current, msg.seq)
        if not outcome.ok:
            self._statustext(Severity.WARNING, f"set current item {msg.seq} refused: "
                                               f"{outcome.reason or outcome.outcome.name}")
        self._send(build_mission_current(self._status()))  # ArduPilot's answer to MISSION_SET_CURRENT

    def report_reached(self, status: VehicleStatus) -> None:
        """MISSION_ITEM_REACHED for every item the snapshot says was reached."""
        for seq in status.reached:
            self._send(build_mission_item_reached(seq))

    def update(self) -> None:
        """Run upload retries/timeouts and expire idle downloads."""
        if self.upload is not None:
            self.upload.update()
            if self.upload.finished:
                self._finish_upload()
        if self.download is not None:
            self.download.update()
            if self.download.finished:
                self.download = None

    def reset(self) -> None:
        self.upload = None
        self.download = None

    def _ack(self, peer: _Peer, result: int, mission_type: int) -> None:
        self._send(mavlink.MAVLink_mission_ack_message(peer.sysid, peer.compid, result, mission_type))


def _call(method, *args) -> CommandOutcome:
    outcome = method(*args)
    if not isinstance(outcome, CommandOutcome):
        raise TypeError(f"{getattr(method, '__qualname__', method)} returned {outcome!r}, "
                        "expected a CommandOutcome")
    return outcome


def _result_name(result: int) -> str:
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry is not None else str(result)


def _int32(value: float) -> int:
    if not math.isfinite(value):
        return 0
    return max(-(2 ** 31), min(2 ** 31 - 1, int(round(value))))
