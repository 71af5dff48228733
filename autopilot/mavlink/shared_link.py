"""One transport shared by several vehicles of one process, routed by system id.

A swarm on one port (``autopilot --count N --shared-port``): one socket (any
:class:`~autopilot.mavlink.link.Link`), read once per poll time; every message
goes to the vehicle its ``target_system`` names, or to all of them when it has
no target or targets system 0 (HEARTBEAT, broadcast commands). Each vehicle
gets a :class:`SharedLinkView`, a :class:`Link` with its own encoder (its own
system id and sequence numbers, its own signing if attached) writing through
the one socket. The transport closes when its last view does.
"""

from __future__ import annotations

from collections import deque
from typing import Iterable

from autopilot.mavlink.link import Link
from autopilot.mavlink.wire import COMPONENT_ID, Message

__all__ = ["SharedTransport", "SharedLinkView"]

_INBOX_LIMIT = 4096  # messages queued per vehicle before the oldest are dropped


class SharedTransport:
    """The shared socket and the routing table (system id → view).

    Parameters
    ----------
    link : Link
        The opened transport (its own parser decodes; its encoder is unused).
    """

    def __init__(self, link: Link):
        self.link = link
        self.views: dict[int, "SharedLinkView"] = {}
        self._pumped_at: float | None = None
        self.unrouted = 0  # messages for a system id none of the views has

    def view(self, sysid: int, compid: int = COMPONENT_ID) -> "SharedLinkView":
        """The link one vehicle uses; one per system id."""
        if sysid in self.views:
            raise ValueError(f"system id {sysid} already has a view of {self.link.name}")
        view = SharedLinkView(self, sysid, compid)
        self.views[sysid] = view
        return view

    def pump(self, now: float) -> None:
        """Read the socket once per ``now`` and route what arrived."""
        if self._pumped_at == now:
            return
        self._pumped_at = now
        for msg in self.link.receive(now):
            target = getattr(msg, "target_system", None)
            if target is None or target == 0:
                for view in self.views.values():
                    view._deliver(msg)
            else:
                view = self.views.get(target)
                if view is None:
                    self.unrouted += 1
                else:
                    view._deliver(msg)

    def release(self, sysid: int) -> None:
        self.views.pop(sysid, None)
        if not self.views:
            self.link.close()


class SharedLinkView(Link):
    """One vehicle's side of a :class:`SharedTransport`."""

    def __init__(self, transport: SharedTransport, sysid: int, compid: int = COMPONENT_ID):
        super().__init__(f"{transport.link.name} (sysid {sysid})", sysid, compid, datagram=False)
        self.transport = transport
        self.sysid = sysid
        self._inbox: deque[Message] = deque(maxlen=_INBOX_LIMIT)
        self._closed = False

    def _deliver(self, msg: Message) -> None:
        self._inbox.append(msg)

    def receive(self, now: float) -> list[Message]:
        if self._closed:
            return []
        self.transport.pump(now)
        out: list[Message] = []
        while self._inbox:
            msg = self._inbox.popleft()
            if self.signing is not None and self.signing.check(msg) is not None:
                self.stats.rx_rejected += 1
                continue
            self.stats.rx_packets += 1
            out.append(msg)
        return out

    def _read_chunks(self, now: float) -> Iterable[bytes]:  # receive() is overridden
        return ()

    def _write_bytes(self, data: bytes, now: float) -> bool:
        if self._closed:
            return False
        return self.transport.link._write_bytes(data, now)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.transport.release(self.sysid)
