"""A lossy UDP relay for testing links: drops, duplicates and reorders datagrams.

Side A listens on a port (vehicles or a GCS send there); side B forwards to a fixed
address. Replies travel back to the last address heard on side A. Every impairment
draws from one seeded random generator, so a run's pattern of loss is repeatable
(timing is not). Runs on its own thread.

Examples
--------
>>> relay = LossyRelay(("127.0.0.1", 14551), ("127.0.0.1", 14550), loss=0.3, seed=1)  # doctest: +SKIP
>>> relay.start(); ...; relay.stop()                                                 # doctest: +SKIP
"""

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
    dropped: int = 0
    duplicated: int = 0
    delayed: int = 0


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
    """

    def __init__(self, listen, target, loss=0.3, duplicate=0.05, reorder=0.1, max_depth=3,
                 max_delay=0.02, seed=0):
        self.target = target
        self.loss, self.duplicate, self.reorder = loss, duplicate, reorder
        self.max_depth, self.max_delay = max_depth, max_delay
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
        self._thread.start()
        return self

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
                self._send(*held[2:])
        sel.close()

    def _forward(self, sock, data, addr, counters):
        counters.received += 1
        rng = self._rng
        if rng.random() < self.loss:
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
                self._send(sock, data, addr)
                self._passed(sock)

    def _passed(self, sock):
        for held in [h for h in self._held if h[2] is sock]:
            held[1] -= 1
            if held[1] <= 0:
                self._held.remove(held)
                self._send(*held[2:])

    @staticmethod
    def _send(sock, data, addr):
        try:
            sock.sendto(data, addr)
        except OSError:
            pass  # nobody listening on the far side yet
