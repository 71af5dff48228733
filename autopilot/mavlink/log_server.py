"""Log download server: the MAVLink log protocol over the on-board DataFlash logs.

* LOG_REQUEST_LIST(start, end) → one LOG_ENTRY per log with start ≤ id ≤ end
  (ids from 1, ``num_logs``, ``last_log_num``, ``time_utc`` of the last write,
  ``size``); with no logs, one LOG_ENTRY with id 0 and ``num_logs`` 0, as ArduPilot.
* LOG_REQUEST_DATA(id, ofs, count) → LOG_DATA of up to 90 bytes from ``ofs``,
  paced at ``rate`` messages per second of the vehicle clock. The range is cut at
  the log's size when the request arrives; a range that reaches the end of the log
  ends with a short (possibly empty) LOG_DATA, which is how ArduPilot and MAVProxy
  mark the end of a log. An unknown id or an offset past the end gets one empty
  LOG_DATA at once.
* LOG_REQUEST_END stops the transfer; LOG_ERASE deletes every log (refused with a
  STATUSTEXT while a log is being written).

ArduPilot serves one range at a time and a new request replaces it. Here a request
for the same log that does not cover what remains of the current one is queued
(up to :data:`MAX_QUEUED` distinct ranges), so a ground station can ask for every
gap of a lossy download at once; a client that waits for each range before asking
for the next cannot tell the difference. A request for another log, or one that
covers the rest of the current range, replaces everything.
"""

from __future__ import annotations

from collections import deque
from typing import Callable

from autopilot.mavlink.wire import Clock, Message, Sender, Severity, mavlink
from autopilot.onboard_log.store import LogStore

__all__ = ["LogServer", "LOG_DATA_LEN", "MAX_QUEUED", "DEFAULT_RATE"]

LOG_DATA_LEN = 90        # bytes in one LOG_DATA
MAX_QUEUED = 1024        # ranges of one log waiting behind the current one
DEFAULT_RATE = 2000.0    # LOG_DATA per second of the vehicle clock (180 kB/s)
_LIST_PER_UPDATE = 20    # LOG_ENTRY messages per update
_LAST_ID = 0xFFFF

StatusText = Callable[[int, str], None]


class LogServer:
    """Serves a :class:`~autopilot.onboard_log.store.LogStore` over MAVLink.

    Parameters
    ----------
    store : LogStore or None
        None: a vehicle without logs (lists none, serves nothing).
    send : callable(message)
    clock : callable() -> float
        The endpoint's clock (s); pacing follows it.
    statustext : callable(severity, text)
    flush : callable(), optional
        Flushes the log being written, so sizes and reads see all of it.
    busy : callable() -> bool, optional
        True while a log is being written (erase is refused then).
    rate : float
        LOG_DATA messages per second.
    """

    def __init__(self, store: LogStore | None, send: Sender, clock: Clock, statustext: StatusText,
                 flush: Callable[[], None] | None = None, busy: Callable[[], bool] | None = None,
                 rate: float = DEFAULT_RATE):
        if not rate > 0:
            raise ValueError("log data rate must be positive")
        self.store = store
        self._send = send
        self._clock = clock
        self._statustext = statustext
        self._flush = flush or (lambda: None)
        self._busy = busy or (lambda: False)
        self.rate = float(rate)
        self._entries: deque[Message] = deque()
        self._log_id: int | None = None
        self._ranges: deque[tuple[int, int, bool]] = deque()  # (next ofs, end ofs, reaches EOF)
        self._target = (0, 0)
        self._tokens = 0.0
        self._last = None
        self.sent_data = 0

    @property
    def transferring(self) -> bool:
        return bool(self._ranges)

    # -- handlers ---------------------------------------------------------------
    def handle_log_request_list(self, msg: Message) -> None:
        self._flush()
        logs = self.store.logs() if self.store is not None else []
        last = logs[-1].id if logs else 0
        end = last if msg.end == _LAST_ID else min(msg.end, last)
        chosen = [info for info in logs if msg.start <= info.id <= end]
        self._entries.clear()
        if not chosen:
            self._entries.append(mavlink.MAVLink_log_entry_message(0, 0, 0, 0, 0))
        for info in chosen:
            self._entries.append(mavlink.MAVLink_log_entry_message(
                info.id, len(logs), last, max(0, min(info.time_utc, 0xFFFFFFFF)),
                min(info.size, 0xFFFFFFFF)))

    def handle_log_request_data(self, msg: Message) -> None:
        self._flush()
        self._target = (msg.get_srcSystem(), msg.get_srcComponent())
        info = self.store.info(msg.id) if self.store is not None else None
        if info is None or msg.ofs >= info.size:
            self._send(mavlink.MAVLink_log_data_message(msg.id, msg.ofs, 0, [0] * LOG_DATA_LEN))
            return
        start = int(msg.ofs)
        end = min(info.size, start + int(msg.count))
        rng = (start, end, end >= info.size)
        if self._log_id != msg.id or not self._ranges:
            self._replace(msg.id, rng)
            return
        current_next, current_end, _ = self._ranges[0]
        if start <= current_next and end >= current_end:
            self._replace(msg.id, rng)  # covers what remains: a restart, not a repair
        elif rng not in self._ranges and len(self._ranges) <= MAX_QUEUED:
            self._ranges.append(rng)

    def handle_log_request_end(self, msg: Message) -> None:
        self._ranges.clear()
        self._log_id = None

    def handle_log_erase(self, msg: Message) -> None:
        if self._busy():
            self._statustext(Severity.WARNING, "Log erase refused: a log is being written (disarm first)")
            return
        self._ranges.clear()
        self._log_id = None
        removed = self.store.erase_all() if self.store is not None else 0
        self._statustext(Severity.INFO, f"Erased {removed} logs")

    # -- timer ------------------------------------------------------------------
    def update(self) -> None:
        """Send due LOG_ENTRY and LOG_DATA messages."""
        for _ in range(min(_LIST_PER_UPDATE, len(self._entries))):
            self._send(self._entries.popleft())
        now = self._clock()
        if not self._ranges:
            self._last = now
            self._tokens = 0.0
            return
        elapsed = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        # at most a tenth of a second's worth at once, so a stalled loop cannot flood the link
        self._tokens = min(self._tokens + self.rate * elapsed, max(1.0, 0.1 * self.rate))
        budget = int(self._tokens)
        if budget <= 0:
            return
        self._tokens -= budget
        log_id = self._log_id
        try:
            with open(self.store.path(log_id), "rb") as fh:
                while budget > 0 and self._ranges:
                    ofs, end, eof = self._ranges[0]
                    fh.seek(ofs)
                    data = fh.read(min(LOG_DATA_LEN, end - ofs)) if ofs < end else b""
                    self._send(mavlink.MAVLink_log_data_message(
                        log_id, ofs, len(data), list(data) + [0] * (LOG_DATA_LEN - len(data))))
                    self.sent_data += 1
                    budget -= 1
                    ofs += len(data)
                    if ofs >= end and (not eof or len(data) < LOG_DATA_LEN):
                        self._ranges.popleft()  # done (an EOF range ends with its short packet)
                    else:
                        self._ranges[0] = (ofs, end, eof)
        except OSError:
            self._ranges.clear()  # the log was removed under us

    def reset(self) -> None:
        self._ranges.clear()
        self._entries.clear()
        self._log_id = None

    def _replace(self, log_id: int, rng: tuple[int, int, bool]) -> None:
        self._log_id = log_id
        self._ranges = deque([rng])
