"""Parameter protocol server (mavlink.io/en/services/parameter) over a ParamStore.

* PARAM_REQUEST_LIST streams every PARAM_VALUE, paced by a token bucket on the
  injected clock (``rate`` per second, at most ``burst`` at once) so a UDP
  receive buffer is never overrun; a new request restarts the stream.
* PARAM_REQUEST_READ answers by index, or by name when the index is −1.
* PARAM_SET applies through :meth:`ParamStore.set` and broadcasts the PARAM_VALUE
  echo, which is the only acknowledgement. A refused set echoes the unchanged
  value and sends a STATUSTEXT saying why.

Encoding is C-cast, as ArduPilot's: an integer parameter travels as the float of
its value with its MAV_PARAM_TYPE (INT8/INT16/INT32), REAL32 as is. The
``param_type`` of a PARAM_SET is ignored, as ArduPilot does: pymavlink and
MAVProxy send REAL32 for every parameter, and the store knows the real type.
"""

from __future__ import annotations

from enum import Enum
from typing import Callable

from autopilot.mavlink.wire import Clock, Message, Sender, Severity, encode_text, mavlink
from autopilot.params import ParamError, ParamStore

__all__ = ["Step", "ParamStream", "ParamServer"]

StatusText = Callable[[int, str], None]


class Step(Enum):
    IDLE = "idle"
    STREAMING = "streaming"


class ParamStream:
    """One PARAM_REQUEST_LIST answer: every parameter in index order, paced.

    Parameters
    ----------
    encode : callable(index) -> message
    count : int
    send, clock
        Injected sender and clock.
    rate : float
        Parameters per second of the clock.
    burst : int
        Most parameters sent by one :meth:`update` (also the bucket size).
    """

    def __init__(self, encode: Callable[[int], Message], count: int, send: Sender, clock: Clock,
                 rate: float = 1000.0, burst: int = 50):
        if rate <= 0 or burst < 1:
            raise ValueError("parameter stream rate must be > 0 and burst ≥ 1")
        self._encode = encode
        self._count = count
        self._send = send
        self._clock = clock
        self.rate = rate
        self.burst = burst
        self.step = Step.IDLE
        self.next_index = 0
        self._tokens = 0.0
        self._last = 0.0

    def start(self) -> None:
        """(Re)start from index 0; the first burst goes out on the next update."""
        self.step = Step.STREAMING if self._count else Step.IDLE
        self.next_index = 0
        self._tokens = float(self.burst)
        self._last = self._clock()

    def cancel(self) -> None:
        self.step = Step.IDLE

    def update(self) -> None:
        if self.step is not Step.STREAMING:
            return
        now = self._clock()
        self._tokens = min(float(self.burst), self._tokens + max(0.0, now - self._last) * self.rate)
        self._last = now
        while self._tokens >= 1.0 and self.next_index < self._count:
            self._send(self._encode(self.next_index))
            self.next_index += 1
            self._tokens -= 1.0
        if self.next_index >= self._count:
            self.step = Step.IDLE


class ParamServer:
    """The vehicle's half of the parameter protocol.

    Parameters
    ----------
    store : ParamStore
    send : callable(message)
    clock : callable() -> float
    statustext : callable(severity, text)
        Where refusals are reported to the pilot.
    rate, burst
        Pacing of the full list (see :class:`ParamStream`).
    """

    def __init__(self, store: ParamStore, send: Sender, clock: Clock, statustext: StatusText,
                 rate: float = 1000.0, burst: int = 50):
        self.store = store
        self._send = send
        self._statustext = statustext
        self.stream = ParamStream(self.encode, len(store), send, clock, rate, burst)
        self._setting: str | None = None
        store.subscribe(self._on_change)

    # -- messages -------------------------------------------------------------
    def handle_param_request_list(self, msg: Message) -> None:
        self.stream.start()
        self.stream.update()  # answer at once: the first burst leaves in this poll

    def handle_param_request_read(self, msg: Message) -> None:
        if msg.param_index >= 0:
            if msg.param_index < len(self.store):
                self._send(self.encode(msg.param_index))
            return  # unknown index or name: no answer, as ArduPilot
        name = _param_name(msg.param_id)
        if name in self.store:
            self._send(self.encode(self.store.index_of(name)))

    def handle_param_set(self, msg: Message) -> None:
        name = _param_name(msg.param_id)
        if name not in self.store:
            self._statustext(Severity.WARNING, f"PARAM_SET: unknown parameter {name}")
            return
        self._setting = name
        try:
            self.store.set(name, msg.param_value)
        except ParamError as exc:
            self._statustext(Severity.WARNING, f"rejected: {exc}")
        except OSError as exc:
            # value applied in memory but not saved; the pilot must know
            self._statustext(Severity.ERROR, f"{name}: could not save parameters: {exc.strerror or exc}")
        finally:
            self._setting = None
        self._send(self.encode(self.store.index_of(name)))  # echo: new value, or unchanged on refusal

    def update(self) -> None:
        """Send the next paced part of a running full list."""
        self.stream.update()

    def reset(self) -> None:
        self.stream.cancel()

    # -- encoding -------------------------------------------------------------
    def encode(self, index: int) -> Message:
        """PARAM_VALUE for the parameter at ``index`` (C-cast: integers as floats)."""
        spec, value = self.store.by_index(index)
        return mavlink.MAVLink_param_value_message(
            encode_text(spec.name, 16), float(value), int(spec.type), len(self.store), index)

    def _on_change(self, name: str, value: float) -> None:
        if name != self._setting:  # changes made elsewhere (flight code, file load) are broadcast too
            self._send(self.encode(self.store.index_of(name)))


def _param_name(raw: str | bytes) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0].strip()
