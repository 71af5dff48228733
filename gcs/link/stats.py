"""Link statistics per sender: packets, loss from sequence gaps, rate, age.

Loss counts only what the sequence numbers prove. Sequence numbers are unwrapped into
a running count (the signed 8-bit step, so wrap-around is a step of +1), and a window
of the last 256 unwrapped numbers separates late arrivals (counted once, taking back
the loss they had been counted as) from duplicates (ignored for loss).
"""

from collections import deque

__all__ = ["SequenceTracker", "SenderStatistics"]

_WINDOW = 256
# a step back by more than this cannot be reordering; the sender restarted
_MAX_REORDER = 64


class SequenceTracker:
    """Loss and duplicate accounting from one sender's 8-bit sequence numbers.

    Attributes
    ----------
    received : int
        Distinct packets received.
    lost : int
        Packets missing from the sequence (net of late arrivals).
    duplicates : int
        Packets received more than once.
    late : int
        Packets that arrived after a later one (reordered).
    """

    def __init__(self):
        self.received = 0
        self.lost = 0
        self.duplicates = 0
        self.late = 0
        self._last = None  # highest unwrapped sequence number seen
        self._first = 0  # lowest unwrapped sequence number of the current run
        self._seen = set()
        self._order = deque()

    def update(self, seq):
        """Account for one packet with sequence number `seq` (0..255).

        Returns
        -------
        str
            ``"new"``, ``"late"`` or ``"duplicate"``.
        """
        if self._last is None:
            self._first = seq
            return self._accept(seq, seq, 0)
        step = ((seq - (self._last & 0xFF) + 128) % 256) - 128
        ext = self._last + step
        if step > 0:
            return self._accept(ext, ext, step - 1)
        if ext in self._seen:
            self.duplicates += 1
            return "duplicate"
        if -step > _MAX_REORDER:
            # sender restarted its counter: start a fresh run without counting loss
            self._seen.clear()
            self._order.clear()
            self._first = seq
            return self._accept(seq, seq, 0)
        self.late += 1
        if ext > self._first:
            self.lost = max(0, self.lost - 1)  # it had been counted as a gap
        else:
            self._first = ext  # before the first packet we saw: never counted lost
        self.received += 1
        self._remember(ext)
        return "late"

    @property
    def loss_fraction(self):
        """Lost over expected packets (0 before anything arrives)."""
        total = self.received + self.lost
        return self.lost / total if total else 0.0

    def _accept(self, ext, last, gap):
        self.lost += gap
        self.received += 1
        self._last = last
        self._remember(ext)
        return "new"

    def _remember(self, ext):
        self._seen.add(ext)
        self._order.append(ext)
        while len(self._order) > _WINDOW:
            self._seen.discard(self._order.popleft())


class SenderStatistics:
    """Statistics for one (system, component) sender.

    Parameters
    ----------
    now : float
        Monotonic time of the first packet, s.

    Attributes
    ----------
    sequence : SequenceTracker
    packets : int
        All packets including duplicates.
    bytes : int
    first_heard, last_heard : float
        Monotonic times, s.
    """

    RATE_WINDOW = 2.0

    def __init__(self, now):
        self.sequence = SequenceTracker()
        self.packets = 0
        self.bytes = 0
        self.first_heard = now
        self.last_heard = now
        self._times = deque()

    def update(self, seq, size, now):
        """Account for one packet; returns the `SequenceTracker.update` verdict."""
        self.packets += 1
        self.bytes += size
        self.last_heard = now
        self._times.append(now)
        self._trim(now)
        return self.sequence.update(seq)

    def rate(self, now):
        """Packets per second over the last `RATE_WINDOW` seconds."""
        self._trim(now)
        span = min(self.RATE_WINDOW, max(now - self.first_heard, 1e-9))
        return len(self._times) / span

    def age(self, now):
        """Seconds since the last packet."""
        return now - self.last_heard

    def _trim(self, now):
        limit = now - self.RATE_WINDOW
        times = self._times
        while times and times[0] < limit:
            times.popleft()
