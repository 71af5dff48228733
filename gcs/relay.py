"""A lossy UDP relay for testing links: loss (random or in bursts), duplication,
reordering, delay with jitter, and link cuts.

Side A listens on a port (vehicles or a GCS send there); side B forwards to a fixed
address. Replies travel back to the last address heard on side A. Every impairment
draws from one seeded random generator, so a run's pattern of loss is repeatable
(timing is not). Runs on its own thread; ``gcs relay`` runs one from the shell.

Bursty loss is the Gilbert model (a two-state Gilbert–Elliott chain whose bad state
drops everything and good state nothing): bursts last ``burst`` datagrams on average
and the long-run loss is still ``loss``. Delay is ``delay`` plus a uniform draw in
0..``jitter`` per datagram, so a jitter larger than the spacing of packets reorders
them as a real network path does. A cut drops everything both ways for ``cut_for``
seconds from ``cut_at`` seconds after `start` (or from a `cut` call).

Examples
--------
>>> relay = LossyRelay(("127.0.0.1", 14551), ("127.0.0.1", 14550), loss=0.3, seed=1)  # doctest: +SKIP
>>> relay.start(); ...; relay.stop()                                                 # doctest: +SKIP
"""

import heapq
import itertools
import random
import selectors
import socket
import threading
import time
from dataclasses import dataclass

__all__ = ["LossyRelay", "RelayCounters"]


@dataclass
class RelayCounters:
    """What the relay did, per direction (``a_to_b``, ``b_to_a``)."""

    received: int = 0
    dropped: int = 0       # every datagram not forwarded (random, burst and cut losses)
    duplicated: int = 0
    delayed: int = 0       # held back for reordering
    burst_dropped: int = 0
    cut: int = 0
    bursts: int = 0        # times the Gilbert chain entered its bad state


class LossyRelay:
    """Relay datagrams between a listening side A and a target B with impairments.

    Parameters
    ----------
    listen : tuple
        (host, port) for side A; port 0 picks a free one (see `listen_address`).
    target : tuple
        (host, port) of side B.
    loss : float
        Probability of dropping each datagram, each way.
    duplicate : float
        Probability of sending a datagram twice.
    reorder : float
        Probability of holding a datagram back until 1 to `max_depth` later datagrams
        have passed it (or `max_delay` seconds, whichever comes first): reordering as
        links do it, a few packets deep.
    max_depth : int
    max_delay : float
        s.
    seed : int
    delay, jitter : float
        Fixed one-way delay and the width of its uniform random addition, s.
    burst : float or None
        Mean burst length in datagrams (Gilbert model, see the module docstring); None
        for independent losses.
    cut_at, cut_for : float or None
        A link cut: everything dropped from ``cut_at`` s after `start` for ``cut_for`` s.
    """

    def __init__(self, listen, target, loss=0.3, duplicate=0.05, reorder=0.1, max_depth=3,
                 max_delay=0.02, seed=0, delay=0.0, jitter=0.0, burst=None, cut_at=None,
                 cut_for=0.0):
        for name, value in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be 0..1, got {value}")
        if delay < 0 or jitter < 0 or cut_for < 0 or (cut_at is not None and cut_at < 0):
            raise ValueError("delay, jitter, cut_at and cut_for must not be negative")
        if burst is not None and burst < 1.0:
            raise ValueError(f"burst (mean burst length, datagrams) must be >= 1, got {burst}")
        if burst is not None and loss >= 1.0:
            raise ValueError("burst needs loss below 1")
        self.target = target
        self.loss, self.duplicate, self.reorder = loss, duplicate, reorder
        self.max_depth, self.max_delay = max_depth, max_delay
        self.delay, self.jitter, self.burst = delay, jitter, burst
        self.cut_at, self.cut_for = cut_at, cut_for
        self._cut_window = None  # (start, end) monotonic
        # Gilbert chain: leave the bad state with p = 1/burst; enter it so that the
        # stationary bad fraction equals loss: p_enter = p_leave * loss / (1 - loss)
        self._p_leave = 1.0 / burst if burst else 0.0
        self._p_enter = self._p_leave * loss / (1.0 - loss) if burst else 0.0
        self._bad = {}  # per direction (counters object id) -> in the bad state
        self._due = []  # heap of (due, n, sock, data, addr) for delayed sends
        self._order = itertools.count()
        self._rng = random.Random(seed)
        self._a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for sock in (self._a, self._b):
            # bursts (a parameter list) must not overflow the kernel buffer: the only
            # loss should be the loss we draw
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self._a.bind(listen)
        self._b.bind(("127.0.0.1", 0))
        self._a_peer = None
        self._held = []  # [due time, datagrams still to pass, socket, data, address]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lossy-relay", daemon=True)
        self.a_to_b = RelayCounters()
        self.b_to_a = RelayCounters()

    @property
    def listen_address(self):
        """(host, port) side A is bound to."""
        return self._a.getsockname()

    def start(self):
        """Start relaying on a background thread."""
        if self.cut_at is not None and self.cut_for > 0:
            t0 = time.monotonic() + self.cut_at
            self._cut_window = (t0, t0 + self.cut_for)
        self._thread.start()
        return self

    def cut(self, seconds):
        """Cut the link (both ways) for `seconds` from now."""
        now = time.monotonic()
        self._cut_window = (now, now + seconds)

    @property
    def cutting(self):
        """True while a cut is in force."""
        w = self._cut_window
        return w is not None and w[0] <= time.monotonic() < w[1]

    def stop(self):
        """Stop and close the sockets."""
        self._stop.set()
        self._thread.join(timeout=2)
        self._a.close()
        self._b.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _run(self):
        sel = selectors.DefaultSelector()
        sel.register(self._a, selectors.EVENT_READ, "a")
        sel.register(self._b, selectors.EVENT_READ, "b")
        while not self._stop.is_set():
            timeout = 0.05
            if self._held:
                due = min(h[0] for h in self._held)
                timeout = max(0.0, min(timeout, due - time.monotonic()))
            if self._due:
                timeout = max(0.0, min(timeout, self._due[0][0] - time.monotonic()))
            for key, _ in sel.select(timeout):
                try:
                    data, addr = key.fileobj.recvfrom(65535)
                except OSError:
                    continue
                if key.data == "a":
                    self._a_peer = addr
                    self._forward(self._b, data, self.target, self.a_to_b)
                elif self._a_peer is not None:
                    self._forward(self._a, data, self._a_peer, self.b_to_a)
            now = time.monotonic()
            for held in [h for h in self._held if h[0] <= now]:
                self._held.remove(held)
                self._emit(*held[2:])
            while self._due and self._due[0][0] <= now:
                _, _, sock, data, addr = heapq.heappop(self._due)
                self._send(sock, data, addr)
        sel.close()

    def _lost(self, counters):
        """Draw this datagram's fate from the loss model."""
        rng = self._rng
        if self.burst is None:
            return rng.random() < self.loss
        key = id(counters)
        bad = self._bad.get(key, False)
        if bad:
            bad = rng.random() >= self._p_leave
        else:
            bad = rng.random() < self._p_enter
            counters.bursts += bad
        self._bad[key] = bad
        counters.burst_dropped += bad
        return bad

    def _forward(self, sock, data, addr, counters):
        counters.received += 1
        rng = self._rng
        if self.cutting:
            counters.cut += 1
            counters.dropped += 1
            return
        if self._lost(counters):
            counters.dropped += 1
            return
        copies = 2 if rng.random() < self.duplicate else 1
        counters.duplicated += copies - 1
        for _ in range(copies):
            if rng.random() < self.reorder:
                counters.delayed += 1
                self._held.append([time.monotonic() + self.max_delay,
                                   rng.randint(1, self.max_depth), sock, data, addr])
            else:
                self._emit(sock, data, addr)
                self._passed(sock)

    def _passed(self, sock):
        for held in [h for h in self._held if h[2] is sock]:
            held[1] -= 1
            if held[1] <= 0:
                self._held.remove(held)
                self._emit(*held[2:])

    def _emit(self, sock, data, addr):
        """Send now, or after the path's delay and jitter."""
        if self.delay <= 0 and self.jitter <= 0:
            self._send(sock, data, addr)
            return
        due = time.monotonic() + self.delay + self._rng.uniform(0.0, self.jitter)
        heapq.heappush(self._due, (due, next(self._order), sock, data, addr))

    @staticmethod
    def _send(sock, data, addr):
        try:
            sock.sendto(data, addr)
        except OSError:
            pass  # nobody listening on the far side yet
