"""One link: a transport, its framers, its encoder and the system → peer routes."""

from gcs.link.codec import Encoder, Framer, FramerCounters
from gcs.link.transport import open_transport
from gcs.link.url import parse_connection_string

__all__ = ["Link"]


class Link:
    """A MAVLink link over one transport.

    Use `Link.open`; the constructor does no I/O.

    Parameters
    ----------
    spec : LinkSpec
    encoder : Encoder
    on_message : callable
        ``on_message(msg, link)`` for every checked message received.

    Attributes
    ----------
    counters : FramerCounters
        Garbage thrown away on this link.
    packets_sent, packets_received : int
    """

    def __init__(self, spec, encoder, on_message):
        self.spec = spec
        self.encoder = encoder
        self.counters = FramerCounters()
        self.packets_sent = 0
        self.packets_received = 0
        self._on_message = on_message
        self._framers = {}
        self._routes = {}  # system id -> peer it was last heard from
        self.transport = None
        self.signing = None

    def attach_signing(self, signing, link_id):
        """Sign what this link sends and verify what it receives with `signing`."""
        self.signing = signing
        self.encoder.attach_signing(signing, link_id)
        for framer in self._framers.values():
            framer.signing = signing

    @classmethod
    async def open(cls, url, encoder, on_message):
        """Parse `url`, open its transport and return the running link.

        Raises
        ------
        ConnectionStringError, LinkError
        """
        spec = parse_connection_string(url)
        link = cls(spec, encoder, on_message)
        link.transport = await open_transport(spec, link._received)
        return link

    @property
    def name(self):
        """The connection string this link was opened from."""
        return self.spec.url

    def has_system(self, system_id):
        """True if `system_id` has been heard on this link."""
        return system_id in self._routes

    def peer_of(self, system_id):
        """The peer `system_id` was last heard from on this link, or None (several
        systems may share one peer: a swarm process on one port)."""
        return self._routes.get(system_id)

    def send(self, msg):
        """Encode `msg` and send it towards its target system.

        A message with a known target goes only to the peer that system was heard
        from; broadcasts and unknown targets go to every peer.

        Returns
        -------
        bytes
            The packet as sent (for the telemetry log).
        """
        data = self.encoder.pack(msg)
        self.send_raw(data, getattr(msg, "target_system", 0))
        return data

    def send_raw(self, data, target_system=0):
        """Send already-encoded bytes, routed like `send`."""
        peer = self._routes.get(target_system) if target_system else None
        self.transport.send(data, peer)
        self.packets_sent += 1

    async def close(self):
        """Close the transport."""
        if self.transport is not None:
            await self.transport.close()

    def _received(self, data, peer, datagram):
        framer = self._framers.get(peer)
        if framer is None:
            framer = self._framers[peer] = Framer(self.counters, self.signing)
        for msg in framer.feed(data, datagram=datagram):
            self.packets_received += 1
            self._routes[msg.get_srcSystem()] = peer
            self._on_message(msg, self)
