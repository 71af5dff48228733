"""Progress of a long command-line operation on stderr: a live bar on a terminal, lines in a log.

`ProgressBar` is shared by ``gcs logs download`` and ``gcs excite``. When its stream is
a terminal it keeps one line up to date in place (carriage return, cleared to the end
of the line, redrawn at most every `REDRAW_INTERVAL` s and at 100 %)::

    download   [##############--------------]  50 %  137.1/274.2 kB  61.3 kB/s

When it is not (a pipe, a file, a CI log) it prints a plain line at every further
10 %, as the commands always did, so a saved log stays readable::

    download: 50 % (137100/274200 B, 61.3 kB/s)

What is counted is the caller's: `BYTES` (kB, kB/s) or `SECONDS` of the vehicle's
clock (the rate is then the vehicle's speed against the wall clock, "×10.0").
"""

import os
import shutil
import sys
import time
from dataclasses import dataclass
from typing import Callable

__all__ = ["ProgressBar", "Quantity", "BYTES", "SECONDS", "REDRAW_INTERVAL"]

REDRAW_INTERVAL = 0.1  # s of wall clock between redraws of the live line
_BAR_MIN, _BAR_MAX = 10, 40  # characters of the bar itself
_TAIL = 44  # characters kept for the percent, amount and rate, so the bar's width stays put


@dataclass(frozen=True)
class Quantity:
    """How one kind of progress is shown.

    Attributes
    ----------
    amount : callable(done, total) -> str
        The live line's "done/total" text.
    exact : callable(done, total) -> str
        The log line's "done/total" text (exact numbers).
    rate : callable(per_second) -> str
        The rate, from done per wall-clock second.
    """

    amount: Callable[[float, float], str]
    exact: Callable[[float, float], str]
    rate: Callable[[float], str]


BYTES = Quantity(amount=lambda done, total: f"{done / 1000:.1f}/{total / 1000:.1f} kB",
                 exact=lambda done, total: f"{int(done)}/{int(total)} B",
                 rate=lambda r: f"{r / 1000:.1f} kB/s")
SECONDS = Quantity(amount=lambda done, total: f"{done:.1f}/{total:g} s",
                   exact=lambda done, total: f"{done:.0f}/{total:g} s",
                   rate=lambda r: f"x{r:.1f}")


class ProgressBar:
    """One operation's progress on `stream` (default stderr); see the module docstring.

    Parameters
    ----------
    label : str
        What is in progress ("download", "excitation").
    quantity : Quantity
    stream : text stream, optional
        Checked once with ``isatty()``: a terminal gets the live line.
    clock : callable, optional
        Wall clock for the rate and the redraw interval (default `time.monotonic`).
    """

    def __init__(self, label, quantity=BYTES, stream=None, clock=time.monotonic):
        self.label = label
        self.quantity = quantity
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        isatty = getattr(self.stream, "isatty", None)
        self.live = bool(isatty and isatty())
        self._start = None
        self._last_draw = None
        self._tenth = -1
        self._drawn = False
        self._last = None    # (done, total, time) of the last update
        self._shown = None   # (done, total) the live line shows

    def __call__(self, done, total):
        """Same as `update`, so a bar is a ``progress(done, total)`` callback."""
        self.update(done, total)

    def update(self, done, total):
        """`done` of `total` (same unit); the first call starts the rate's clock."""
        now = self.clock()
        if self._start is None:
            self._start = now
        self._last = (done, total, now)
        fraction = _fraction(done, total)
        if self.live:
            if self._last_draw is None or now - self._last_draw >= REDRAW_INTERVAL or fraction >= 1.0:
                self._draw(done, total, fraction, now)
            return
        tenth = int(10 * fraction + 1e-9)
        if tenth > self._tenth:
            self._tenth = tenth
            q = self.quantity
            self._write(f"{self.label}: {10 * tenth} % ({q.exact(done, total)}, {q.rate(self._rate(done, now))})\n")

    def close(self):
        """End the live line (its last state drawn, then a newline); nothing for plain lines."""
        if self.live and self._last is not None and self._last[:2] != self._shown:
            done, total, now = self._last
            self._draw(done, total, _fraction(done, total), now)
        if self.live and self._drawn:
            self._write("\n")
            self._drawn = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- internals ---------------------------------------------------------------
    def _rate(self, done, now):
        elapsed = now - self._start
        return done / elapsed if elapsed > 0 else 0.0

    def _draw(self, done, total, fraction, now):
        q = self.quantity
        tail = f" {100 * fraction:3.0f} %  {q.amount(done, total)}  {q.rate(self._rate(done, now))}"
        columns = self._columns()
        width = max(_BAR_MIN, min(_BAR_MAX, columns - len(self.label) - _TAIL - 5))
        filled = int(round(width * fraction))
        bar = "#" * filled + "-" * (width - filled)
        # \r back to the start, \x1b[K clears what a longer previous line left
        self._write(f"\r{self.label}  [{bar}]{tail}\x1b[K")
        self._drawn = True
        self._last_draw = now
        self._shown = (done, total)

    def _columns(self):
        # the stream's own terminal: stdout may be a pipe (``gcs logs download > path``)
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            columns = 0
        return columns or shutil.get_terminal_size((80, 24)).columns

    def _write(self, text):
        self.stream.write(text)
        self.stream.flush()


def _fraction(done, total):
    """Share done, 0…1 (an empty total counts as done)."""
    return min(1.0, max(0.0, done / total)) if total > 0 else 1.0
