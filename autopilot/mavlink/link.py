"""MAVLink links: transports opened from connection strings, with robust decoding.

Connection strings (the forms MAVProxy and ArduPilot users know):

``udpout:HOST:PORT``
    send to a ground station listening on HOST:PORT (the default,
    ``udpout:127.0.0.1:14550``); replies come back to our ephemeral port.
``udpin:HOST:PORT`` or ``udp:HOST:PORT``
    listen on HOST:PORT and answer every peer heard recently.
``tcp:HOST:PORT``
    connect to a TCP server, reconnecting when it goes away.
``tcpin:HOST:PORT``
    listen for TCP clients (several at once).
``DEVICE[,BAUD]`` or ``serial:DEVICE[,BAUD]``
    a serial port through pyserial, e.g. ``/dev/ttyUSB0,57600``.

An empty HOST means 127.0.0.1: nothing listens beyond loopback unless asked.
Every transport is non-blocking. Bytes are decoded with the MAVLink 2 parser (it
also accepts MAVLink 1 frames); garbage and corrupt frames are counted in
:class:`LinkStats` and never raise. The transports are written here rather than
taken from ``mavutil`` because those block (TCP connect retries sleep), print, set
process-wide state (dialect, ``MAVLINK20``), and ``tcpin`` serves one client only.
"""

from __future__ import annotations

import errno
import select
import socket
from dataclasses import dataclass
from typing import Iterable

from autopilot.mavlink.errors import LinkConfigError, LinkOpenError
from autopilot.mavlink.wire import COMPONENT_ID, Message, mavlink

__all__ = [
    "DEFAULT_CONNECTION",
    "LinkStats",
    "Link",
    "UdpOutLink",
    "UdpInLink",
    "TcpClientLink",
    "TcpServerLink",
    "SerialLink",
    "open_link",
]

DEFAULT_CONNECTION = "udpout:127.0.0.1:14550"
_FORMS = ("udpout:HOST:PORT, udpin:HOST:PORT, udp:HOST:PORT, tcp:HOST:PORT, "
          "tcpin:HOST:PORT, DEVICE[,BAUD], serial:DEVICE[,BAUD]")
_MAX_DATAGRAMS_PER_READ = 512      # bounds one poll's work on a flooded socket
_MAX_STREAM_BYTES_PER_READ = 1 << 18
_TCP_OUT_LIMIT = 1 << 20           # queued bytes per TCP peer before dropping packets
_TRANSIENT_ERRNOS = frozenset({errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED,
                               errno.ENOBUFS, errno.EHOSTUNREACH, errno.ENETUNREACH,
                               errno.EINTR})


@dataclass
class LinkStats:
    """Counters for one link (packets are MAVLink frames)."""

    rx_packets: int = 0
    rx_bytes: int = 0
    rx_bad: int = 0          # bad prefix, CRC, length or signature
    rx_unknown: int = 0      # valid frame of a message id the dialect lacks
    rx_rejected: int = 0     # valid frame refused by signing (unsigned, forged, replayed)
    tx_packets: int = 0
    tx_bytes: int = 0
    tx_errors: int = 0       # sends that failed or were dropped (buffer full, no peer)


class Link:
    """A bidirectional MAVLink byte transport with its own parser and encoder.

    Subclasses implement :meth:`_read_chunks`, :meth:`_write_bytes` and
    :meth:`close`. Each link keeps its own outgoing sequence number, as an
    ArduPilot channel does.

    Parameters
    ----------
    name : str
        The connection string, for messages.
    sysid, compid : int
        Our MAVLink system and component ids (source of every frame we send).
    datagram : bool
        True when each chunk read is a whole datagram: leftover partial frames are
        then dropped, so one corrupt datagram cannot swallow the next ones.
    """

    def __init__(self, name: str, sysid: int, compid: int = COMPONENT_ID, datagram: bool = False):
        self.name = name
        self.stats = LinkStats()
        self._datagram = datagram
        self._encoder = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._parser = self._new_parser()
        self.signing = None  # a Signing shared by the endpoint's links, once attached

    def attach_signing(self, signing, link_id: int) -> None:
        """Sign what this link sends (as MAVLink link ``link_id``) and verify what it receives."""
        self.signing = signing
        signing.attach(self._encoder, link_id)

    # -- public -------------------------------------------------------------
    def receive(self, now: float) -> list[Message]:
        """Every complete, valid message waiting on the link (never raises on bad bytes)."""
        messages: list[Message] = []
        for chunk in self._read_chunks(now):
            self.stats.rx_bytes += len(chunk)
            messages.extend(self._parse(chunk))
        return messages

    def send(self, msg: Message, now: float) -> None:
        """Encode ``msg`` with this link's sequence number (signed when signing is on) and write it."""
        if self.signing is not None:
            self.signing.stamp(self._encoder)
        buf = msg.pack(self._encoder)
        self._encoder.seq = (self._encoder.seq + 1) % 256
        if self._write_bytes(buf, now):
            self.stats.tx_packets += 1
            self.stats.tx_bytes += len(buf)
        else:
            self.stats.tx_errors += 1

    def close(self) -> None:
        raise NotImplementedError

    # -- for subclasses -----------------------------------------------------
    def _read_chunks(self, now: float) -> Iterable[bytes]:
        raise NotImplementedError

    def _write_bytes(self, data: bytes, now: float) -> bool:
        raise NotImplementedError

    # -- decoding -----------------------------------------------------------
    @staticmethod
    def _new_parser():
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True  # bad bytes become BAD_DATA messages, not exceptions
        return parser

    def _parse(self, chunk: bytes) -> list[Message]:
        out: list[Message] = []
        try:
            decoded = self._parser.parse_buffer(chunk) or []
        except Exception:  # noqa: BLE001 - a parser bug must not take the vehicle down
            self.stats.rx_bad += 1
            self._parser = self._new_parser()
            return out
        for msg in decoded:
            kind = msg.get_type()
            if kind == "BAD_DATA":
                self.stats.rx_bad += 1
            elif kind.startswith("UNKNOWN_"):
                self.stats.rx_unknown += 1
            elif self.signing is not None and self.signing.check(msg) is not None:
                self.stats.rx_rejected += 1
            else:
                self.stats.rx_packets += 1
                out.append(msg)
        if self._datagram and self._parser.buf_len() > 0:
            # a frame never spans datagrams: the rest is a truncated or corrupt frame
            self.stats.rx_bad += 1
            self._parser = self._new_parser()
        return out


class UdpOutLink(Link):
    """Send to a fixed UDP address; read replies on our own (ephemeral) port."""

    def __init__(self, name: str, host: str, port: int, sysid: int, compid: int = COMPONENT_ID):
        super().__init__(name, sysid, compid, datagram=True)
        try:
            # resolve once: a name lookup per packet would stall the vehicle loop
            self.destination = (socket.gethostbyname(host), port)
        except OSError as exc:
            raise LinkOpenError(f"{name}: cannot resolve {host!r}: {exc}") from None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if _is_loopback(host):
                self._sock.bind(("127.0.0.1", 0))  # keep the reply port off other interfaces
            self._sock.setblocking(False)
        except OSError as exc:
            self._sock.close()
            raise LinkOpenError(f"{name}: {exc.strerror or exc}") from None

    @property
    def local_address(self) -> tuple[str, int]:
        return self._sock.getsockname()

    def _read_chunks(self, now: float) -> Iterable[bytes]:
        return _read_datagrams(self._sock, self.stats)

    def _write_bytes(self, data: bytes, now: float) -> bool:
        return _sendto(self._sock, data, self.destination)

    def close(self) -> None:
        self._sock.close()


class UdpInLink(Link):
    """Listen on a UDP port; answer every peer heard within ``peer_timeout`` seconds."""

    def __init__(self, name: str, host: str, port: int, sysid: int, compid: int = COMPONENT_ID,
                 peer_timeout: float = 10.0):
        super().__init__(name, sysid, compid, datagram=True)
        self.peer_timeout = peer_timeout
        self._peers: dict[tuple[str, int], float] = {}
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._sock.bind((host, port))
            self._sock.setblocking(False)
        except OSError as exc:
            self._sock.close()
            raise LinkOpenError(f"{name}: cannot listen on {host}:{port}: {exc.strerror or exc}") from None

    @property
    def local_address(self) -> tuple[str, int]:
        return self._sock.getsockname()

    @property
    def peers(self) -> list[tuple[str, int]]:
        return list(self._peers)

    def _read_chunks(self, now: float) -> Iterable[bytes]:
        chunks = []
        for _ in range(_MAX_DATAGRAMS_PER_READ):
            try:
                data, addr = self._sock.recvfrom(65535)
            except OSError as exc:
                if exc.errno not in _TRANSIENT_ERRNOS:
                    self.stats.rx_bad += 1
                break
            self._peers[addr] = now
            chunks.append(data)
        return chunks

    def _write_bytes(self, data: bytes, now: float) -> bool:
        if not self._peers:
            return False
        newest = max(self._peers, key=self._peers.__getitem__)
        for addr, heard in list(self._peers.items()):
            if addr != newest and now - heard > self.peer_timeout:
                del self._peers[addr]  # a ground station that went away
        ok = True
        for addr in self._peers:
            ok = _sendto(self._sock, data, addr) and ok
        return ok

    def close(self) -> None:
        self._sock.close()


class _TcpPeer:
    """One connected TCP socket with a bounded outgoing buffer."""

    def __init__(self, sock: socket.socket):
        self.sock = sock
        self.out = bytearray()
        self.alive = True
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def read(self) -> bytes:
        data = bytearray()
        while len(data) < _MAX_STREAM_BYTES_PER_READ:
            try:
                chunk = self.sock.recv(65536)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINTR):
                    self.alive = False
                break
            if not chunk:
                self.alive = False  # orderly shutdown by the peer
                break
            data += chunk
        return bytes(data)

    def write(self, data: bytes) -> bool:
        if len(self.out) + len(data) > _TCP_OUT_LIMIT:
            return False
        self.out += data
        self.flush()
        return self.alive

    def flush(self) -> None:
        while self.out and self.alive:
            try:
                sent = self.sock.send(self.out)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINTR):
                    self.alive = False
                return
            del self.out[:sent]

    def close(self) -> None:
        self.alive = False
        self.sock.close()


class TcpClientLink(Link):
    """Connect to a TCP server without blocking; reconnect every ``retry_interval`` s."""

    def __init__(self, name: str, host: str, port: int, sysid: int, compid: int = COMPONENT_ID,
                 retry_interval: float = 1.0):
        super().__init__(name, sysid, compid)
        self.address = (host, port)
        self.retry_interval = retry_interval
        self._peer: _TcpPeer | None = None
        self._connecting: socket.socket | None = None
        self._next_attempt = float("-inf")

    @property
    def connected(self) -> bool:
        return self._peer is not None

    def _service(self, now: float) -> None:
        if self._peer is not None and not self._peer.alive:
            self._peer.close()
            self._peer = None
            self._parser = self._new_parser()
            self._next_attempt = now + self.retry_interval
        if self._peer is None and self._connecting is None and now >= self._next_attempt:
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setblocking(False)
            code = sock.connect_ex(self.address)
            if code in (0, errno.EINPROGRESS, errno.EWOULDBLOCK):
                self._connecting = sock
            else:
                sock.close()
                self._next_attempt = now + self.retry_interval
        if self._connecting is not None:
            _, writable, _ = select.select([], [self._connecting], [], 0)
            if writable:
                code = self._connecting.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
                if code == 0:
                    self._peer = _TcpPeer(self._connecting)
                else:
                    self._connecting.close()
                    self._next_attempt = now + self.retry_interval
                self._connecting = None

    def _read_chunks(self, now: float) -> Iterable[bytes]:
        self._service(now)
        if self._peer is None:
            return []
        self._peer.flush()
        data = self._peer.read()
        return [data] if data else []

    def _write_bytes(self, data: bytes, now: float) -> bool:
        if self._peer is None:
            return False
        return self._peer.write(data)

    def close(self) -> None:
        if self._peer is not None:
            self._peer.close()
        if self._connecting is not None:
            self._connecting.close()


class TcpServerLink(Link):
    """Listen for TCP clients; every connected client gets every message."""

    def __init__(self, name: str, host: str, port: int, sysid: int, compid: int = COMPONENT_ID):
        super().__init__(name, sysid, compid)
        self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._listen.bind((host, port))
            self._listen.listen(8)
            self._listen.setblocking(False)
        except OSError as exc:
            self._listen.close()
            raise LinkOpenError(f"{name}: cannot listen on {host}:{port}: {exc.strerror or exc}") from None
        self._peers: list[_TcpPeer] = []
        self._parsers: dict[int, object] = {}

    @property
    def local_address(self) -> tuple[str, int]:
        return self._listen.getsockname()

    @property
    def client_count(self) -> int:
        return len(self._peers)

    def receive(self, now: float) -> list[Message]:
        # one parser per client: interleaved streams must not mix partial frames
        self._accept()
        messages: list[Message] = []
        for peer in list(self._peers):
            peer.flush()
            data = peer.read()
            if data:
                self.stats.rx_bytes += len(data)
                self._parser = self._parsers[id(peer)]
                messages.extend(self._parse(data))
                self._parsers[id(peer)] = self._parser
            if not peer.alive:
                self._drop(peer)
        return messages

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self._listen.accept()
            except OSError:
                return
            peer = _TcpPeer(sock)
            self._peers.append(peer)
            self._parsers[id(peer)] = self._new_parser()

    def _drop(self, peer: _TcpPeer) -> None:
        peer.close()
        self._peers.remove(peer)
        self._parsers.pop(id(peer), None)

    def _read_chunks(self, now: float) -> Iterable[bytes]:  # receive() is overridden
        return []

    def _write_bytes(self, data: bytes, now: float) -> bool:
        if not self._peers:
            return False
        ok = True
        for peer in list(self._peers):
            ok = peer.write(data) and ok
            if not peer.alive:
                self._drop(peer)
        return ok

    def close(self) -> None:
        for peer in list(self._peers):
            self._drop(peer)
        self._listen.close()


class SerialLink(Link):
    """A serial port (telemetry radio, USB) through pyserial, non-blocking."""

    def __init__(self, name: str, device: str, baud: int, sysid: int, compid: int = COMPONENT_ID):
        super().__init__(name, sysid, compid)
        try:
            import serial
        except ImportError:  # pragma: no cover - pyserial is a dependency
            raise LinkOpenError(f"{name}: pyserial is not installed") from None
        try:
            self._port = serial.Serial(device, baud, timeout=0, write_timeout=0,
                                       dsrdtr=False, rtscts=False, xonxoff=False)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise LinkOpenError(f"{name}: cannot open serial port {device}: {exc}") from None
        self._serial_errors = (serial.SerialException, OSError)
        self._tail = b""  # the unwritten end of a frame the port took only part of

    def _read_chunks(self, now: float) -> Iterable[bytes]:
        try:
            waiting = self._port.in_waiting
            return [self._port.read(min(waiting, _MAX_STREAM_BYTES_PER_READ))] if waiting else []
        except self._serial_errors:
            return []

    def _write_bytes(self, data: bytes, now: float) -> bool:
        # write_timeout=0 never blocks, but the port may take only part of a frame: keep
        # the rest and finish it first, so only whole packets are ever dropped (a cut
        # frame would reach the ground station as garbage).
        try:
            if self._tail:
                self._tail = self._tail[self._port.write(self._tail) or 0:]
                if self._tail:
                    return False
            written = self._port.write(data) or 0
        except self._serial_errors:
            return False
        self._tail = data[written:]
        return True

    def close(self) -> None:
        self._port.close()


def open_link(connection: str, sysid: int, compid: int = COMPONENT_ID) -> Link:
    """Open a link from a connection string (see the module docstring for the forms).

    Raises
    ------
    LinkConfigError
        for a malformed string; the message lists the accepted forms.
    LinkOpenError
        when the socket or device cannot be opened.
    """
    text = connection.strip()
    scheme, sep, rest = text.partition(":")
    if sep and scheme in ("udpout", "udpin", "udp", "tcp", "tcpin"):
        host, port = _host_port(text, rest, allow_zero=scheme in ("udpin", "udp", "tcpin"))
        if scheme == "udpout":
            return UdpOutLink(text, host, port, sysid, compid)
        if scheme in ("udpin", "udp"):
            return UdpInLink(text, host, port, sysid, compid)
        if scheme == "tcp":
            return TcpClientLink(text, host, port, sysid, compid)
        return TcpServerLink(text, host, port, sysid, compid)
    if scheme == "serial" and sep:
        text_device = rest
    elif text.startswith("/") or text.upper().startswith("COM"):
        text_device = text
    else:
        raise LinkConfigError(f"cannot understand connection {connection!r}; use one of {_FORMS}")
    device, _, baud_text = text_device.partition(",")
    try:
        baud = int(baud_text) if baud_text else 115200
    except ValueError:
        raise LinkConfigError(f"{connection!r}: baud rate {baud_text!r} is not a number") from None
    if not device or baud <= 0:
        raise LinkConfigError(f"{connection!r}: expected DEVICE[,BAUD], e.g. /dev/ttyUSB0,57600")
    return SerialLink(text, device, baud, sysid, compid)


# -- helpers ------------------------------------------------------------------
def _host_port(text: str, rest: str, allow_zero: bool) -> tuple[str, int]:
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        raise LinkConfigError(f"{text!r}: expected HOST:PORT after the scheme, e.g. udpout:127.0.0.1:14550")
    try:
        port = int(port_text)
    except ValueError:
        raise LinkConfigError(f"{text!r}: port {port_text!r} is not a number") from None
    if not (0 if allow_zero else 1) <= port <= 65535:
        raise LinkConfigError(f"{text!r}: port {port} outside 1..65535")
    return host or "127.0.0.1", port


def _is_loopback(host: str) -> bool:
    return host == "localhost" or host.startswith("127.")


def _read_datagrams(sock: socket.socket, stats: LinkStats) -> list[bytes]:
    chunks = []
    for _ in range(_MAX_DATAGRAMS_PER_READ):
        try:
            data, _ = sock.recvfrom(65535)
        except OSError as exc:
            if exc.errno not in _TRANSIENT_ERRNOS:
                stats.rx_bad += 1
            break
        chunks.append(data)
    return chunks


def _sendto(sock: socket.socket, data: bytes, addr: tuple[str, int]) -> bool:
    try:
        sock.sendto(data, addr)
        return True
    except OSError:
        return False  # full buffer or unreachable peer: UDP is lossy anyway
