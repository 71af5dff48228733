"""Mission client: upload, download and clear missions, fences and rally points.

One class per transfer (`MissionUpload`, `MissionDownload`, `MissionClear`), each a
step machine with bounded retries: the upload resends MISSION_COUNT until the first
request comes, answers every request, repeats the newest item when the vehicle is
quiet and starts over when the vehicle has cancelled; the download re-requests the
item it waits for. A MISSION_ACK error from the vehicle becomes `MissionRejected`
carrying the MAV_MISSION_RESULT name.

On a lossy, jittery link (tested against the vehicle's server in simulated time, see
tests/system/gcs/test_mission_protocol_lossy.py) the upload takes stale requests
(delayed or duplicated) for what they are, ignores ArduPilot's INVALID_SEQUENCE ACK to
an item that arrived out of order (the vehicle carries on) and does not spend its
retries on the vehicle's own repeated requests. Both transfers repeat at the measured
round-trip timeout before backing off, the second and later repeats in two copies
(`REPEAT_COPIES`, `STEADY_REPEATS`): through a 30 % lossy relay a real-time vehicle
takes a 100-item upload in about 4.6 s instead of 7.5 (tests/system/gcs/test_lossy_relay.py).
"""

import asyncio
import enum
import math
from dataclasses import replace

from gcs.errors import GcsError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.mission_item import LOCAL_FRAMES, MissionItem, is_global_frame, renumber
from gcs.services.channel import Operation, RetryTimer, run_operation, ServiceClient

__all__ = [
    "MissionResult", "MissionError", "MissionRejected", "MissionTimeout",
    "MissionProtocolError", "MissionUpload", "MissionDownload", "MissionClear",
    "MissionClient", "item_to_message", "item_from_message",
]


# Copies sent of the second and later repeats of an item or request: two get through
# 30 % loss 91 % of the time (one 70 %), and the receiver takes duplicates as such. The
# first repeat is one copy: it is often spurious (the answer was only slow), and on a
# line short of bandwidth (a 57600 baud radio) every extra copy costs.
REPEAT_COPIES = 2
# Repeats sent one round-trip timeout apart before backing off: a round lost to random
# loss says nothing about the round trip, and on a real-time vehicle (answering at its
# 50 Hz MAVLink poll) each backed-off wait leaves the link idle for many round trips.
STEADY_REPEATS = 3
# ... but never sooner than this many smoothed round trips: the vehicle's poll spreads
# the round trips over a period, and an estimate whose variation has collapsed (similar
# samples) would put the timeout inside that spread and repeat spuriously.
STEADY_FLOOR = 1.5


class MissionResult(enum.IntEnum):
    """MAV_MISSION_RESULT, the vehicle's verdict in MISSION_ACK."""

    MAV_MISSION_ACCEPTED = 0
    MAV_MISSION_ERROR = 1
    MAV_MISSION_UNSUPPORTED_FRAME = 2
    MAV_MISSION_UNSUPPORTED = 3
    MAV_MISSION_NO_SPACE = 4
    MAV_MISSION_INVALID = 5
    MAV_MISSION_INVALID_PARAM1 = 6
    MAV_MISSION_INVALID_PARAM2 = 7
    MAV_MISSION_INVALID_PARAM3 = 8
    MAV_MISSION_INVALID_PARAM4 = 9
    MAV_MISSION_INVALID_PARAM5_X = 10
    MAV_MISSION_INVALID_PARAM6_Y = 11
    MAV_MISSION_INVALID_PARAM7 = 12
    MAV_MISSION_INVALID_SEQUENCE = 13
    MAV_MISSION_DENIED = 14
    MAV_MISSION_OPERATION_CANCELLED = 15

    @classmethod
    def from_code(cls, code):
        """The member for `code`; unknown codes map to MAV_MISSION_ERROR."""
        try:
            return cls(code)
        except ValueError:
            return cls.MAV_MISSION_ERROR


class MissionError(GcsError):
    """Base class of mission transfer errors."""


class MissionRejected(MissionError):
    """The vehicle answered MISSION_ACK with an error.

    Attributes
    ----------
    result : MissionResult
    operation : str
    """

    def __init__(self, operation, result):
        self.operation = operation
        self.result = MissionResult.from_code(result)
        entry = mavlink.enums["MAV_MISSION_RESULT"].get(int(self.result))
        why = f" ({entry.description.rstrip('.')})" if entry is not None and entry.description else ""
        super().__init__(f"vehicle rejected the {operation}: {self.result.name}{why}")


class MissionTimeout(MissionError, OperationTimeout):
    """The vehicle stopped answering within the retries."""


class MissionProtocolError(MissionError):
    """The vehicle broke the protocol (e.g. requested an item that does not exist)."""


def item_to_message(item, target, as_int=True):
    """A `MissionItem` → MISSION_ITEM_INT (or legacy MISSION_ITEM)."""
    if not as_int:
        return mavlink.MAVLink_mission_item_message(
            *target, item.seq, item.frame, item.command, item.current, item.autocontinue,
            item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z,
            item.mission_type)
    scale = 1e7 if is_global_frame(item.frame) else 1e4 if item.frame in LOCAL_FRAMES else 1.0
    return mavlink.MAVLink_mission_item_int_message(
        *target, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, _to_int(item.x, scale),
        _to_int(item.y, scale), item.z, item.mission_type)


def item_from_message(msg):
    """MISSION_ITEM_INT or MISSION_ITEM → `MissionItem`."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM_INT":
        scale = 1e7 if is_global_frame(msg.frame) else 1e4 if msg.frame in LOCAL_FRAMES else 1.0
        x, y = x / scale, y / scale
    return MissionItem(
        seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
        autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
        param3=msg.param3, param4=msg.param4, x=float(x), y=float(y), z=float(msg.z),
        mission_type=getattr(msg, "mission_type", 0))


class MissionUpload(Operation):
    """Upload a list of items.

    Parameters
    ----------
    send : callable
    target : tuple of int
        (system, component).
    rtt : RttEstimator
    items : list of MissionItem
        Sent with seq 0..n-1 in this order.
    mission_type : int
    progress : callable, optional
        ``progress(items_sent, total)`` when a new item is first sent.
    timeout : float
        Longest wait for the vehicle's next request, s.
    retries : int
        Our retransmissions per step (the vehicle's repeated requests spend none); all
        spent on an item start the upload over (at most `MAX_RESTARTS` times).
    """

    class Step(enum.Enum):
        SEND_COUNT = 1
        SEND_ITEMS = 2
        WAIT_ACK = 3

    MAX_RESTARTS = 10  # uploads started over after the vehicle cancelled (or dropped) one
    # s without any MISSION_REQUEST before starting over: longer than a vehicle waits
    # before cancelling (ArduPilot 8 s), so a burst of lost requests is not taken for one
    RESTART_AFTER = 9.0

    def __init__(self, send, target, rtt, items, mission_type=0, progress=None, timeout=1.0,
                 retries=15):
        super().__init__()
        self._send, self._target = send, target
        self.items = [_with_type(it, mission_type) for it in renumber(items)]
        self.mission_type = mission_type
        self._progress = progress
        self._timer = RetryTimer(rtt, timeout, retries)
        self.step = self.Step.SEND_COUNT
        self._highest = -1
        self._last_seq = None
        self._last_int = True
        self._restarts = 0
        self._replaced = False  # an attempt was started over (restart or link cut)
        self._last_now = 0.0
        self._last_request = 0.0

    @property
    def restarts(self):
        """Times the upload started over because the vehicle cancelled or fell silent."""
        return self._restarts

    def start(self, now):
        self._send_count(now, first=True)

    def handle_message(self, msg, now):
        kind = msg.get_type()
        if getattr(msg, "mission_type", 0) != self.mission_type:
            return
        self._last_now = now
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._on_request(msg.seq, kind == "MISSION_REQUEST_INT", now)
        elif kind == "MISSION_ACK":
            self._on_ack(msg.type)

    def handle_timeout(self, now):
        exhausted = self._timer.exhausted
        if self.step is self.Step.SEND_COUNT:
            if exhausted:
                self.fail(MissionTimeout(f"mission upload: no MISSION_REQUEST after MISSION_COUNT "
                                         f"({self._timer.attempts + 1} tries)"))
            else:
                self._send_count(now, first=False)
        elif ((exhausted or now - self._last_request > self.RESTART_AFTER)
              and self._restarts < self.MAX_RESTARTS):
            # A vehicle driving an upload repeats its request every second or so, and one
            # that finished repeats its ACK to our repeated last item; nothing for all our
            # retries, or for longer than ArduPilot's 8 s upload timeout, means it has
            # cancelled (its cancel ACK lost too) and ignores items. MISSION_COUNT is what
            # restarts it. Repeats alone are no sign: on a lossy link they are normal, and a
            # restart begins again at item 0. A vehicle gone for good ends in the
            # MISSION_COUNT retries.
            self._restarts += 1
            self._start_over(now)
        elif exhausted:
            what = ("no MISSION_ACK after the last item" if self.step is self.Step.WAIT_ACK
                    else f"no request after item {self._last_seq}")
            self.fail(MissionTimeout(f"mission upload: {what} ({self._timer.attempts + 1} tries)"))
        else:
            # No request for the next item: the vehicle did not hear this one, or its
            # request was lost. Repeat the item (from the second repeat twice, see
            # REPEAT_COPIES: a vehicle that already holds it answers a copy only once
            # copies outnumber its own requests for it, taking the rest for answers to
            # those, so one copy at a time can pass unanswered).
            for _ in range(_copies(self._timer)):
                self._send_item(self._last_seq, self._last_int)
            self.deadline = _repeated(self._timer, now)

    def link_resumed(self, now):
        """After a link cut: the vehicle has likely cancelled the upload it was driving
        (its item timeout is seconds), so start over with MISSION_COUNT, which restarts it.
        Once the last item went out, the retries of it fetch the vehicle's (repeated) ACK."""
        if self.step is not self.Step.WAIT_ACK:
            self._start_over(now)

    def _start_over(self, now):
        """MISSION_COUNT again, which restarts the vehicle's side at item 0 too."""
        self.step = self.Step.SEND_COUNT
        self._highest = -1
        self._replaced = True
        self._send_count(now, first=True)

    def _send_count(self, now, first):
        self._last_request = now  # the silence clock starts with each MISSION_COUNT
        self._send(mavlink.MAVLink_mission_count_message(
            *self._target, len(self.items), self.mission_type))
        self.deadline = self._timer.sent(now, first)

    def _on_request(self, seq, as_int, now):
        if not self.items:
            return
        self._last_request = now
        if seq >= len(self.items):
            self.fail(MissionProtocolError(
                f"vehicle requested item {seq} of a {len(self.items)}-item upload"))
            return
        if self.step is self.Step.SEND_COUNT:
            if seq != 0:
                return  # a vehicle starts (or, on our MISSION_COUNT, restarts) at item 0:
                # this request is left from the attempt we just replaced
            self.step = self.Step.SEND_ITEMS
        if seq < self._highest:
            # Stale: the vehicle asks only for the item it waits for, which only moves on,
            # so this is a request delayed or duplicated on the link, or the vehicle began
            # again on a late copy of our MISSION_COUNT. Answer it (a duplicate the vehicle
            # drops, or what a restarted vehicle needs), but it moves nothing here: the
            # step, its retries and what a timeout repeats stay with the newest request.
            self._send_item(seq, as_int)
            return
        new = seq > self._highest
        if new:
            self._timer.answered(now)
            self._highest = seq
        self._send_item(seq, as_int)
        self._last_seq, self._last_int = seq, as_int
        # A request of a new item starts a fresh step. The vehicle asking again for the
        # current one (our item or its request was lost) spends none of our retries: it
        # is there and driving the upload, and bounds its own retries. Ours are for a
        # vehicle that has gone quiet.
        self.deadline = self._timer.sent(now, first=True) if new else self._timer.resent(now)
        if new and self._progress is not None:
            self._progress(seq + 1, len(self.items))
        if seq == len(self.items) - 1:
            self.step = self.Step.WAIT_ACK

    def _on_ack(self, result):
        if result == mavlink.MAV_MISSION_OPERATION_CANCELLED and self.step is self.Step.SEND_COUNT \
                and self._replaced:
            return  # the cancel of the attempt we just replaced, delayed on the link: stale
        if (result == mavlink.MAV_MISSION_OPERATION_CANCELLED and self.step is not self.Step.SEND_COUNT
                and self._restarts < self.MAX_RESTARTS):
            # the vehicle gave up waiting for an item (lost on a bad link), perhaps the
            # last one: start over rather than fail; a vehicle that keeps cancelling
            # still ends the upload
            self._restarts += 1
            self._start_over(self._last_now)
            return
        if result == mavlink.MAV_MISSION_INVALID_SEQUENCE:
            # ArduPilot's answer to an item out of order (delayed past a later one, or left
            # from an attempt we restarted): it carries on and asks again, and so do we. A
            # vehicle that really gave up stops asking, and RESTART_AFTER starts over.
            return
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self.fail(MissionRejected("mission upload", result))
        elif self.step is self.Step.WAIT_ACK or not self.items:
            self.finish(len(self.items))
        # an ACCEPTED before the last item was requested is stale: ignore it

    def _send_item(self, seq, as_int):
        self._send(item_to_message(self.items[seq], self._target, as_int))


class MissionDownload(Operation):
    """Download the vehicle's items of one mission type.

    Parameters
    ----------
    send, target, rtt
        As for `MissionUpload`.
    mission_type : int
    progress : callable, optional
        ``progress(items_received, total)``.
    timeout : float
    retries : int
    """

    class Step(enum.Enum):
        REQUEST_LIST = 1
        REQUEST_ITEMS = 2

    def __init__(self, send, target, rtt, mission_type=0, progress=None, timeout=1.0,
                 retries=15):
        super().__init__()
        self._send, self._target = send, target
        self.mission_type = mission_type
        self._progress = progress
        self._timer = RetryTimer(rtt, timeout, retries)
        self.step = self.Step.REQUEST_LIST
        self.count = None
        self.items = []

    def start(self, now):
        self._request_list(now, first=True)

    def handle_message(self, msg, now):
        kind = msg.get_type()
        if getattr(msg, "mission_type", 0) != self.mission_type:
            return
        if kind == "MISSION_COUNT" and self.step is self.Step.REQUEST_LIST:
            self._timer.answered(now)
            self.count = msg.count
            self.step = self.Step.REQUEST_ITEMS
            if self.count == 0:
                self._finish_download()
            else:
                self._request_item(now, first=True)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.step is self.Step.REQUEST_ITEMS:
            if msg.seq != len(self.items):
                return  # a duplicate or an answer to an earlier request
            self._timer.answered(now)
            self.items.append(item_from_message(msg))
            if self._progress is not None:
                self._progress(len(self.items), self.count)
            if len(self.items) == self.count:
                self._finish_download()
            else:
                self._request_item(now, first=True)
        elif kind == "MISSION_ACK" and msg.type != mavlink.MAV_MISSION_ACCEPTED:
            self.fail(MissionRejected("mission download", msg.type))

    def handle_timeout(self, now):
        if self._timer.exhausted:
            what = ("no MISSION_COUNT" if self.step is self.Step.REQUEST_LIST
                    else f"no item {len(self.items)}")
            self.fail(MissionTimeout(f"mission download: {what} ({self._timer.attempts + 1} tries)"))
        elif self.step is self.Step.REQUEST_LIST:
            self._request_list(now, first=False)
        else:
            self._request_item(now, first=False)

    def _request_list(self, now, first):
        for _ in range(1 if first else _copies(self._timer)):
            self._send(mavlink.MAVLink_mission_request_list_message(*self._target, self.mission_type))
        self.deadline = self._timer.sent(now, first) if first else _repeated(self._timer, now)

    def _request_item(self, now, first):
        for _ in range(1 if first else _copies(self._timer)):  # the vehicle answers each
            self._send(mavlink.MAVLink_mission_request_int_message(
                *self._target, len(self.items), self.mission_type))
        self.deadline = self._timer.sent(now, first) if first else _repeated(self._timer, now)

    def _finish_download(self):
        self._send(mavlink.MAVLink_mission_ack_message(
            *self._target, mavlink.MAV_MISSION_ACCEPTED, self.mission_type))
        self.finish(list(self.items))


class MissionClear(Operation):
    """MISSION_CLEAR_ALL for one mission type, waiting for the ACK."""

    def __init__(self, send, target, rtt, mission_type=0, timeout=1.0, retries=5):
        super().__init__()
        self._send, self._target = send, target
        self.mission_type = mission_type
        self._timer = RetryTimer(rtt, timeout, retries)

    def start(self, now):
        self._request(now, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() == "MISSION_ACK" and getattr(msg, "mission_type", 0) == self.mission_type:
            self._timer.answered(now)
            if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                self.finish(None)
            else:
                self.fail(MissionRejected("mission clear", msg.type))

    def handle_timeout(self, now):
        if self._timer.exhausted:
            self.fail(MissionTimeout(
                f"mission clear: no MISSION_ACK ({self._timer.attempts + 1} tries)"))
        else:
            self._request(now, first=False)

    def _request(self, now, first):
        self._send(mavlink.MAVLink_mission_clear_all_message(*self._target, self.mission_type))
        self.deadline = self._timer.sent(now, first)


class MissionClient(ServiceClient):
    """The mission service of one vehicle; one transfer at a time.

    Parameters
    ----------
    channel : Channel
    """

    # how long after a download a repeated last item is answered with a repeated ACK, s
    REACK_WINDOW = 3.0

    def __init__(self, channel):
        super().__init__(channel)
        self._lock = asyncio.Lock()
        self._reack = None  # (mission_type, last seq, until)

    async def upload(self, items, mission_type=0, progress=None, timeout=1.0, retries=15):
        """Upload items (renumbered 0..n-1); returns the number of items.

        Raises
        ------
        MissionRejected, MissionTimeout, MissionProtocolError, LinkLostError
        """
        async with self._lock:
            op = MissionUpload(self.channel.send, self._target, self.channel.rtt, list(items),
                               mission_type, progress, timeout, retries)
            return await run_operation(op, self.channel)

    async def download(self, mission_type=0, progress=None, timeout=1.0, retries=15):
        """Download the vehicle's items; returns a list of `MissionItem`."""
        async with self._lock:
            op = MissionDownload(self.channel.send, self._target, self.channel.rtt,
                                 mission_type, progress, timeout, retries)
            items = await run_operation(op, self.channel)
            if items:
                self._reack = (mission_type, len(items) - 1, self.channel.now() + self.REACK_WINDOW)
            return items

    async def clear(self, mission_type=0, timeout=1.0, retries=5):
        """Clear the vehicle's items of `mission_type`."""
        async with self._lock:
            op = MissionClear(self.channel.send, self._target, self.channel.rtt, mission_type,
                              timeout, retries)
            return await run_operation(op, self.channel)

    def handle_message(self, msg):
        if self._reack is None or msg.get_type() not in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return
        mission_type, seq, until = self._reack
        if self.channel.now() > until:
            self._reack = None
        elif msg.seq == seq and getattr(msg, "mission_type", 0) == mission_type:
            self.channel.send(mavlink.MAVLink_mission_ack_message(
                *self._target, mavlink.MAV_MISSION_ACCEPTED, mission_type))


def _copies(timer):
    """How many copies the repeat `timer` is about to record goes out as."""
    return 1 if timer.attempts == 0 else REPEAT_COPIES


def _repeated(timer, now):
    """`timer` records a repeat; its deadline: one round-trip timeout (at least
    `STEADY_FLOOR` round trips) for the first `STEADY_REPEATS`, then backing off 1.5x
    per repeat."""
    deadline = timer.sent(now, first=False)
    if timer.attempts > STEADY_REPEATS:
        return deadline
    rto = timer.rtt.timeout(timer.ceiling)
    if timer.rtt.srtt is not None:
        rto = min(timer.ceiling, max(rto, STEADY_FLOOR * timer.rtt.srtt))
    return now + rto


def _to_int(value, scale):
    if value is None or not math.isfinite(value):
        return 0
    return int(round(value * scale))


def _with_type(item, mission_type):
    if item.mission_type == mission_type:
        return item
    return replace(item, mission_type=mission_type)
