"""Parameter client: download all, read one, set with echo verification, diff.

Download is PARAM_REQUEST_LIST followed by selective repair: once the stream pauses,
every missing index is re-requested with PARAM_REQUEST_READ through a small sliding
window with adaptive timeouts, so a lossy link finishes instead of stalling. Each
request goes out twice, and the timeouts follow the round trip as it is measured (a
real-time vehicle answers at its 50 Hz poll, so every idle wait is many round trips).
Duplicates and reordering are harmless (values are kept by index). Integer parameters
travel C-cast (ArduPilot: the float holds the integer's value) or bytewise (PX4,
MAVSDK: the float's bytes hold the integer); `ParamEncoding` picks one per vehicle.
"""

import enum
import math
import struct
from dataclasses import dataclass

from gcs.errors import GcsError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.services.channel import Operation, RetryTimer, run_operation, ServiceClient

__all__ = [
    "ParamEncoding", "ParamResult", "Param", "ParamError", "ParamTimeout", "ParamNotFound",
    "ParamSetRejected", "ParamValueError", "ParamDifference", "ParamDownload", "ParamRead",
    "ParamSet", "ParamClient", "encode_param_value", "decode_param_value", "diff_params",
    "detect_param_encoding", "is_integer_type",
]

_NO_INDEX = 65535  # param_index of an unsolicited PARAM_VALUE (after a set)
_INT_FORMATS = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i",
}
_TYPE_NAMES = {v: k[len("MAV_PARAM_TYPE_"):] for k, v in vars(mavlink).items()
               if k.startswith("MAV_PARAM_TYPE_") and isinstance(v, int)}


class ParamEncoding(enum.Enum):
    """How an integer parameter is carried in PARAM_VALUE's float field."""

    C_CAST = "c_cast"
    BYTEWISE = "bytewise"


class ParamResult(enum.Enum):
    """Outcome of a parameter operation."""

    SUCCESS = "success"
    TIMEOUT = "timeout"
    NOT_FOUND = "not found"
    REJECTED = "rejected"
    WRONG_VALUE = "wrong value"


class ParamError(GcsError):
    """Base class of parameter errors; ``result`` is a `ParamResult`."""

    result = ParamResult.TIMEOUT


class ParamTimeout(ParamError, OperationTimeout):
    """The vehicle did not answer within the retries."""


class ParamNotFound(ParamError, KeyError):
    """The vehicle has no parameter of that name."""

    result = ParamResult.NOT_FOUND

    def __str__(self):
        return str(self.args[0]) if self.args else "parameter not found"


class ParamSetRejected(ParamError):
    """The vehicle echoed a different value than the one set.

    Attributes
    ----------
    name : str
    requested : int or float
    actual : int or float
        What the vehicle kept.
    """

    result = ParamResult.REJECTED

    def __init__(self, name, requested, actual):
        self.name, self.requested, self.actual = name, requested, actual
        super().__init__(f"vehicle rejected {name} = {requested}: it kept {actual}")


class ParamValueError(ParamError, ValueError):
    """The value cannot be represented in the parameter's type."""

    result = ParamResult.WRONG_VALUE


@dataclass(frozen=True)
class Param:
    """One parameter as the vehicle reports it.

    Attributes
    ----------
    name : str
    value : int or float
        int for integer types, float otherwise.
    type : int
        MAV_PARAM_TYPE.
    index : int
        Position in the vehicle's list (65535 if unknown).
    """

    name: str
    value: float
    type: int
    index: int = _NO_INDEX

    @property
    def type_name(self):
        """MAV_PARAM_TYPE without its prefix, e.g. ``INT32``."""
        return _TYPE_NAMES.get(self.type, str(self.type))


@dataclass(frozen=True)
class ParamDifference:
    """One difference found by `diff_params` (None where a side lacks the name)."""

    name: str
    left: object
    right: object


def is_integer_type(param_type):
    """True for MAV_PARAM_TYPE integer types."""
    return param_type in _INT_FORMATS


def detect_param_encoding(autopilot, capabilities=None):
    """Choose the integer encoding for a vehicle.

    Parameters
    ----------
    autopilot : int
        HEARTBEAT.autopilot.
    capabilities : int, optional
        AUTOPILOT_VERSION.capabilities, if known (its flags win).
    """
    if capabilities is not None:
        if capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST:
            return ParamEncoding.C_CAST
        if capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE:
            return ParamEncoding.BYTEWISE
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ParamEncoding.C_CAST
    return ParamEncoding.BYTEWISE


def encode_param_value(value, param_type, encoding):
    """Value → the float sent in PARAM_SET.

    Raises
    ------
    ParamValueError
        Non-integral or out-of-range value for an integer type, or non-finite float.
    """
    if not is_integer_type(param_type):
        value = float(value)
        if not math.isfinite(value):
            raise ParamValueError(f"value {value} is not finite")
        return _f32(value)
    if float(value) != int(value):
        raise ParamValueError(f"value {value} is not an integer (type {_TYPE_NAMES[param_type]})")
    ivalue = int(value)
    fmt = _INT_FORMATS[param_type]
    try:
        packed = struct.pack(fmt, ivalue)
    except struct.error:
        raise ParamValueError(
            f"value {ivalue} out of range for type {_TYPE_NAMES[param_type]}") from None
    if encoding is ParamEncoding.C_CAST:
        return _f32(float(ivalue))
    return struct.unpack("<f", packed.ljust(4, b"\0"))[0]


def decode_param_value(raw, param_type, encoding):
    """The float received in PARAM_VALUE → int (integer types) or float."""
    if not is_integer_type(param_type):
        return float(raw)
    if encoding is ParamEncoding.C_CAST:
        return int(round(raw)) if math.isfinite(raw) else 0
    fmt = _INT_FORMATS[param_type]
    data = struct.pack("<f", raw)[:struct.calcsize(fmt)]
    return struct.unpack(fmt, data)[0]


def diff_params(left, right, *, tolerance=0.0):
    """Differences between two name → value mappings.

    Floats are compared at float32 precision (what travels over MAVLink), plus
    `tolerance` (relative).

    Returns
    -------
    list of ParamDifference
        Sorted by name; a side is None where the name is missing.
    """
    out = []
    for name in sorted(set(left) | set(right)):
        a, b = left.get(name), right.get(name)
        if a is None or b is None or not _same(a, b, tolerance):
            out.append(ParamDifference(name, a, b))
    return out


class ParamDownload(Operation):
    """Download every parameter.

    Parameters
    ----------
    send : callable
    target : tuple of int
        (system, component).
    rtt : RttEstimator
    encoding : ParamEncoding
    progress : callable, optional
        ``progress(received, total)`` after each new parameter.
    timeout : float
        Longest wait for one answer, s.
    retries : int
        Re-requests allowed per missing index (and for the initial list request).
    window : int
        Re-requests in flight at once.
    """

    class Step(enum.Enum):
        REQUEST_LIST = 1
        STREAMING = 2
        REPAIRING = 3

    # Copies of each PARAM_REQUEST_LIST and PARAM_REQUEST_READ sent at once. Each copy is
    # answered, so two get a round trip through 30 % loss each way 74 % of the time (one
    # 49 %); duplicate answers are harmless (values are kept by index), and a vehicle
    # that hears the list request twice at most restarts its stream.
    COPIES = 2

    def __init__(self, send, target, rtt, encoding, progress=None, timeout=1.0, retries=15,
                 window=10):
        super().__init__()
        self._send, self._target, self._rtt = send, target, rtt
        self._encoding, self._progress = encoding, progress
        self._timeout, self._retries, self._window = timeout, retries, window
        self.step = self.Step.REQUEST_LIST
        self.count = None
        self.params = {}  # index -> Param
        self._timer = RetryTimer(rtt, timeout, retries)
        self._last_arrival = None
        self._interval = None
        self._max_gap = 0.0  # longest wait between two PARAM_VALUEs so far, s
        self._in_flight = {}  # index -> when its latest request went out
        self._attempts = {}
        self._queue = []

    def start(self, now):
        self._request_list(now, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() != "PARAM_VALUE" or msg.param_index == _NO_INDEX:
            return
        if self.step is self.Step.REQUEST_LIST:
            self._timer.answered(now)
            self.step = self.Step.STREAMING
        if msg.param_count != self.count:
            self._set_count(msg.param_count)
        if msg.param_index >= self.count:
            return
        index = msg.param_index
        new = index not in self.params
        self.params[index] = Param(msg.param_id, decode_param_value(
            msg.param_value, msg.param_type, self._encoding), msg.param_type, index)
        sent = self._in_flight.pop(index, None)
        if sent is not None and self._attempts.get(index, 0) == 1:
            self._rtt.sample(now - sent)
        if self._last_arrival is not None:
            gap = now - self._last_arrival
            self._interval = gap if self._interval is None else 0.8 * self._interval + 0.2 * gap
            self._max_gap = max(self._max_gap, gap)
        self._last_arrival = now
        if new and self._progress is not None:
            self._progress(len(self.params), self.count)
        if len(self.params) >= self.count:
            self.finish([self.params[i] for i in range(self.count)])
        elif self.step is self.Step.STREAMING:
            self.deadline = now + self._gap_timeout()
        else:
            self._fill_window(now)

    def handle_timeout(self, now):
        if self.step is self.Step.REQUEST_LIST:
            if self._timer.exhausted:
                self.fail(ParamTimeout(
                    f"no PARAM_VALUE after {self._retries + 1} PARAM_REQUEST_LIST"))
            else:
                self._request_list(now, first=False)
            return
        if self.step is self.Step.STREAMING:
            # the stream paused: repair what is missing
            self.step = self.Step.REPAIRING
            self._queue = [i for i in range(self.count) if i not in self.params]
        for index in [i for i in self._in_flight if self._due(i) <= now]:
            del self._in_flight[index]
            self._queue.append(index)
        self._fill_window(now)

    def _request_list(self, now, first):
        for _ in range(self.COPIES):
            self._send(mavlink.MAVLink_param_request_list_message(*self._target))
        self.deadline = self._timer.sent(now, first)

    def _set_count(self, count):
        self.count = count
        for index in [i for i in self.params if i >= count]:
            del self.params[index]
        self._queue = [i for i in self._queue if i < count]

    def _gap_timeout(self):
        if self._rtt.srtt is None and self._max_gap > 0:
            # No round trip measured (the list request was repeated, Karn's rule): the
            # stream's own pacing says when it has paused, not the 1 s ceiling. Too
            # early costs only requests for indices still on their way.
            return min(self._timeout, max(0.05, 3 * self._max_gap))
        base = self._rtt.timeout(self._timeout)
        if self._interval is not None:
            base = max(base, min(self._timeout, 4 * self._interval))
        return base

    def _due(self, index):
        """When the request in flight for `index` counts as lost: the round-trip timeout
        as measured now, not when it was sent (the first repair requests go out before
        any round trip is known, and would hold the window for the 1 s ceiling), grown
        1.5x per earlier request for this index."""
        backoff = 1.5 ** (self._attempts[index] - 1)
        return self._in_flight[index] + min(self._timeout, self._rtt.timeout(self._timeout) * backoff)

    def _fill_window(self, now):
        queue = self._queue
        while queue and len(self._in_flight) < self._window:
            index = queue.pop(0)
            if index in self.params or index in self._in_flight:
                continue
            attempts = self._attempts.get(index, 0)
            if attempts > self._retries:
                missing = self.count - len(self.params)
                self.fail(ParamTimeout(
                    f"parameter index {index} not received after {attempts} requests "
                    f"({missing} of {self.count} missing)"))
                return
            self._attempts[index] = attempts + 1
            self._in_flight[index] = now
            for _ in range(self.COPIES):
                self._send(mavlink.MAVLink_param_request_read_message(*self._target, b"", index))
        if self._in_flight:
            self.deadline = min(self._due(i) for i in self._in_flight)
        elif not self.done:
            self.deadline = now + self._gap_timeout()


class ParamRead(Operation):
    """Read one parameter by name.

    Parameters
    ----------
    send, target, rtt, encoding
        As for `ParamDownload`.
    name : str
    timeout : float
    retries : int
    """

    def __init__(self, send, target, rtt, encoding, name, timeout=1.0, retries=5):
        super().__init__()
        self._send, self._target, self._encoding = send, target, encoding
        self.name = name
        self._timer = RetryTimer(rtt, timeout, retries)

    def start(self, now):
        self._request(now, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() == "PARAM_VALUE" and msg.param_id == self.name:
            self._timer.answered(now)
            self.finish(Param(msg.param_id, decode_param_value(
                msg.param_value, msg.param_type, self._encoding), msg.param_type,
                msg.param_index))

    def handle_timeout(self, now):
        if self._timer.exhausted:
            self.fail(ParamNotFound(
                f"no parameter {self.name!r}: no answer after {self._timer.attempts + 1} requests"))
        else:
            self._request(now, first=False)

    def _request(self, now, first):
        self._send(mavlink.MAVLink_param_request_read_message(
            *self._target, self.name.encode(), -1))
        self.deadline = self._timer.sent(now, first)


class ParamSet(Operation):
    """Set one parameter and wait for the echo that confirms it.

    A mismatching echo may be a stale PARAM_VALUE still in flight, so the set is
    repeated; only `mismatches` mismatching echoes in a row count as a rejection.
    The first `stale` mismatching echoes are not even counted: they are the answers
    still due to earlier requests for this name (a read's retries, an earlier set's
    repeats), which the vehicle sends before it answers this set.

    Parameters
    ----------
    send, target, rtt, encoding
        As for `ParamDownload`.
    name : str
    value : int or float
    param_type : int
        MAV_PARAM_TYPE of the parameter on the vehicle.
    timeout : float
    retries : int
    mismatches : int
    stale : int
        Answers still due to earlier requests for this parameter.
    """

    def __init__(self, send, target, rtt, encoding, name, value, param_type, timeout=1.0,
                 retries=5, mismatches=3, stale=0):
        super().__init__()
        self._send, self._target, self._encoding = send, target, encoding
        self.name, self.type = name, param_type
        self.raw = encode_param_value(value, param_type, encoding)
        self.value = decode_param_value(self.raw, param_type, encoding)
        self._timer = RetryTimer(rtt, timeout, retries)
        self._mismatch_limit = mismatches
        self._mismatches = 0
        self._stale = stale

    def start(self, now):
        self._request(now, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() != "PARAM_VALUE" or msg.param_id != self.name:
            return
        echoed = decode_param_value(msg.param_value, msg.param_type, self._encoding)
        if _same(echoed, self.value, 0.0):
            self._timer.answered(now)
            self.finish(Param(msg.param_id, echoed, msg.param_type, msg.param_index))
            return
        if self._stale > 0:
            self._stale -= 1  # an answer to an earlier request; ours is still to come
            return
        self._mismatches += 1
        if self._mismatches >= self._mismatch_limit:
            self.fail(ParamSetRejected(self.name, self.value, echoed))
        else:
            self._request(now, first=False)

    def handle_timeout(self, now):
        if self._timer.exhausted:
            self.fail(ParamTimeout(
                f"no echo for {self.name} after {self._timer.attempts + 1} PARAM_SET"))
        else:
            self._request(now, first=False)

    def _request(self, now, first):
        self._send(mavlink.MAVLink_param_set_message(
            *self._target, self.name.encode(), self.raw, self.type))
        self.deadline = self._timer.sent(now, first)


class ParamClient(ServiceClient):
    """The parameter service of one vehicle.

    Keeps a cache of every PARAM_VALUE seen (downloads, reads, set echoes and the
    vehicle's own broadcasts).

    Parameters
    ----------
    channel : Channel
    encoding : ParamEncoding
    """

    def __init__(self, channel, encoding=ParamEncoding.C_CAST):
        super().__init__(channel)
        self.encoding = encoding
        self.cache = {}
        self._due = {}  # name -> PARAM_VALUE answers still due to our reads and sets

    def _sender(self, name):
        """``channel.send`` that counts the requests for ``name`` awaiting an answer."""
        def send(msg):
            self._due[name] = self._due.get(name, 0) + 1
            self.channel.send(msg)
        return send

    async def download(self, progress=None, timeout=1.0, retries=15):
        """Download every parameter.

        Parameters
        ----------
        progress : callable, optional
            ``progress(received, total)``.
        timeout : float
            Longest wait for one answer, s.
        retries : int
            Re-requests per missing index.

        Returns
        -------
        dict of str to Param
        """
        op = ParamDownload(self.channel.send, self._target, self.channel.rtt, self.encoding,
                           progress, timeout, retries)
        params = await run_operation(op, self.channel)
        for p in params:
            self.cache[p.name] = p
        return {p.name: p for p in params}

    async def read(self, name, timeout=1.0, retries=5):
        """Read one parameter from the vehicle (not the cache).

        Raises
        ------
        ParamNotFound
        """
        op = ParamRead(self._sender(name), self._target, self.channel.rtt, self.encoding,
                       name, timeout, retries)
        param = await run_operation(op, self.channel)
        self.cache[param.name] = param
        return param

    async def get(self, name):
        """The parameter's value, from the cache or read from the vehicle."""
        param = self.cache.get(name)
        if param is None:
            param = await self.read(name)
        return param.value

    async def set(self, name, value, timeout=1.0, retries=5):
        """Set a parameter and return it as the vehicle confirmed it.

        Raises
        ------
        ParamNotFound, ParamValueError, ParamSetRejected, ParamTimeout
        """
        known = self.cache.get(name)
        if known is None:
            known = await self.read(name)
        op = ParamSet(self._sender(name), self._target, self.channel.rtt, self.encoding,
                      name, value, known.type, timeout, retries, stale=self._due.get(name, 0))
        param = await run_operation(op, self.channel)
        self.cache[name] = Param(name, param.value, param.type, known.index)
        return self.cache[name]

    async def set_many(self, values, progress=None):
        """Set several parameters; returns the confirmed `Param` per name.

        Stops at the first failure (its exception names the parameter).
        """
        out = {}
        for i, (name, value) in enumerate(values.items()):
            out[name] = await self.set(name, value)
            if progress is not None:
                progress(i + 1, len(values))
        return out

    def values(self):
        """Cached name → value mapping."""
        return {name: p.value for name, p in self.cache.items()}

    def handle_message(self, msg):
        if msg.get_type() != "PARAM_VALUE":
            return
        due = self._due.get(msg.param_id, 0)
        if due > 1:
            self._due[msg.param_id] = due - 1
        elif due:
            del self._due[msg.param_id]
        old = self.cache.get(msg.param_id)
        index = msg.param_index if msg.param_index != _NO_INDEX or old is None else old.index
        self.cache[msg.param_id] = Param(msg.param_id, decode_param_value(
            msg.param_value, msg.param_type, self.encoding), msg.param_type, index)


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _same(a, b, tolerance):
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    try:
        fa, fb = _f32(float(a)), _f32(float(b))
    except (OverflowError, ValueError, TypeError):
        return a == b
    if fa == fb:
        return True
    return tolerance > 0 and abs(fa - fb) <= tolerance * max(abs(fa), abs(fb))
