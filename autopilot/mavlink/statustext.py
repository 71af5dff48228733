"""STATUSTEXT: a bounded queue of pilot messages, split into 50-character chunks.

MAVLink 2 reassembles long texts from chunks sharing a non-zero ``id`` with
increasing ``chunk_seq``; the last chunk is shorter than 50 characters (an empty
one is added when the text is an exact multiple). Older ground stations simply
show each chunk as a line. A text that repeats one still waiting in the queue (the
same words, or a part of them) is not sent twice.
"""

from __future__ import annotations

from collections import deque

from autopilot.mavlink.wire import Message, Sender, Severity, encode_text, mavlink

__all__ = ["TEXT_LENGTH", "build_statustext", "StatusTextQueue"]

TEXT_LENGTH = 50
_MIN_REPEAT = 8  # a shorter text counts as a repeat only when identical


def build_statustext(severity: int, text: str, text_id: int = 0) -> list[Message]:
    """The STATUSTEXT messages carrying ``text`` (one when it fits)."""
    data = encode_text(text, 1 << 16)
    severity = max(Severity.EMERGENCY, min(Severity.DEBUG, int(severity)))
    if len(data) <= TEXT_LENGTH:
        return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
    chunks = [data[i:i + TEXT_LENGTH] for i in range(0, len(data), TEXT_LENGTH)]
    if len(chunks[-1]) == TEXT_LENGTH:
        chunks.append(b"")  # the terminating (null) chunk
    return [mavlink.MAVLink_statustext_message(severity, chunk, text_id, seq)
            for seq, chunk in enumerate(chunks[:256])]


class StatusTextQueue:
    """Queue texts now, send a few per poll so a burst cannot flood the link.

    Parameters
    ----------
    send : callable(message)
    capacity : int
        Texts kept; when full the oldest is dropped (counted in :attr:`dropped`).
    per_flush : int
        STATUSTEXT messages sent per :meth:`flush`.
    """

    def __init__(self, send: Sender, capacity: int = 64, per_flush: int = 8):
        self._send = send
        self._pending: deque[Message] = deque()
        # [messages left to send, text] per queued text, to drop whole texts and spot repeats
        self._texts: deque[list] = deque()
        self.capacity = capacity
        self.per_flush = per_flush
        self.dropped = 0
        self.repeats = 0
        self._next_id = 1

    def add(self, severity: int, text: str) -> None:
        """Queue ``text``, unless a text still waiting to be sent already says it.

        A refused command is explained once: the flight code logs "mode change
        refused: RTL: vehicle is landed" and the command server then gives the
        reason "RTL: vehicle is landed" for the same request, in the same poll.
        """
        if any(text == queued or (len(text) >= _MIN_REPEAT and text in queued)
               for _, queued in self._texts):
            self.repeats += 1
            return
        text_id = 0
        if len(encode_text(text, 1 << 16)) > TEXT_LENGTH:
            text_id = self._next_id
            self._next_id = self._next_id % 65535 + 1
        messages = build_statustext(severity, text, text_id)
        while len(self._texts) >= self.capacity:
            for _ in range(self._texts.popleft()[0]):
                self._pending.popleft()
            self.dropped += 1
        self._pending.extend(messages)
        self._texts.append([len(messages), text])

    def flush(self) -> None:
        budget = self.per_flush
        while self._pending and budget > 0:
            self._send(self._pending.popleft())
            budget -= 1
            self._texts[0][0] -= 1
            if self._texts[0][0] == 0:
                self._texts.popleft()

    def __len__(self) -> int:
        return len(self._pending)
