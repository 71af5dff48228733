"""Byte transports for links, on asyncio: UDP in/out, TCP client/server, serial, replay.

Each transport delivers ``on_data(data, peer, datagram)`` on the event loop and sends
to one peer or to every peer it knows. A UDP or TCP server keeps *all* its peers
(pymavlink's udpin answers only the last sender, which is how multi-vehicle setups get
messages meant for another system).
"""

import asyncio
import contextlib
import os
import socket

from gcs.errors import GcsError, LinkError

__all__ = ["Transport", "open_transport"]

# a TCP client link that drops keeps trying to reconnect at this period, s
_RECONNECT_PERIOD = 1.0
_RECEIVE_BUFFER = 1 << 20


class Transport:
    """Base class: one byte pipe with zero or more peers.

    Attributes
    ----------
    description : str
        Human-readable endpoint, e.g. ``udpin 127.0.0.1:14550``.
    """

    description = ""

    async def open(self, on_data):
        """Start delivering received bytes to ``on_data(data, peer, datagram)``."""
        raise NotImplementedError

    def send(self, data, peer=None):
        """Send `data` to `peer`, or to every known peer when `peer` is None."""
        raise NotImplementedError

    async def close(self):
        """Stop and release the endpoint."""
        raise NotImplementedError

    @property
    def local_address(self):
        """Bound (host, port) for socket transports, else None."""
        return None


async def open_transport(spec, on_data):
    """Create and open the transport for a `LinkSpec`.

    Raises
    ------
    LinkError
        If the endpoint cannot be opened (port in use, host unknown, device missing).
    """
    factories = {
        "udpin": _UdpServer, "udpout": _UdpClient, "tcp": _TcpClient,
        "tcpin": _TcpServer, "serial": _Serial, "tlog": _TlogReplay,
    }
    transport = factories[spec.kind](spec)
    try:
        await transport.open(on_data)
    except LinkError:
        raise
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot open {spec.url}: {_describe_os_error(exc)}") from None
    return transport


class _DatagramProtocol(asyncio.DatagramProtocol):
    def __init__(self, owner):
        self.owner = owner

    def connection_made(self, transport):
        sock = transport.get_extra_info("socket")
        if sock is not None:
            # a parameter list arrives as a burst of hundreds of datagrams
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RECEIVE_BUFFER)

    def datagram_received(self, data, addr):
        self.owner._received(data, addr)

    def error_received(self, exc):
        # ICMP "port unreachable" when the vehicle is not up yet: keep the link
        pass


class _UdpServer(Transport):
    def __init__(self, spec):
        self.spec = spec
        self.description = f"udpin {spec.host}:{spec.port}"
        self._peers = {}
        self._transport = None
        self._on_data = None

    async def open(self, on_data):
        self._on_data = on_data
        loop = asyncio.get_running_loop()
        self._transport, _ = await loop.create_datagram_endpoint(
            lambda: _DatagramProtocol(self), local_addr=(self.spec.host, self.spec.port),
            family=socket.AF_INET)

    def _received(self, data, addr):
        self._peers[addr] = True
        self._on_data(data, addr, True)

    def send(self, data, peer=None):
        if self._transport is None:
            return
        for addr in ([peer] if peer is not None else list(self._peers)):
            self._transport.sendto(data, addr)

    async def close(self):
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    @property
    def local_address(self):
        return self._transport.get_extra_info("sockname") if self._transport else None


class _UdpClient(_UdpServer):
    def __init__(self, spec):
        super().__init__(spec)
        self.description = f"udpout {spec.host}:{spec.port}"

    async def open(self, on_data):
        self._on_data = on_data
        loop = asyncio.get_running_loop()
        # an unconnected socket so replies from any port of the peer are accepted
        self._transport, _ = await loop.create_datagram_endpoint(
            lambda: _DatagramProtocol(self), local_addr=("0.0.0.0", 0), family=socket.AF_INET)
        host = self.spec.host if self.spec.host != "0.0.0.0" else "127.0.0.1"
        infos = await loop.getaddrinfo(host, self.spec.port, family=socket.AF_INET,
                                       type=socket.SOCK_DGRAM)
        self._target = infos[0][4]

    def _received(self, data, addr):
        self._on_data(data, None, True)

    def send(self, data, peer=None):
        if self._transport is not None:
            self._transport.sendto(data, self._target)


class _StreamProtocol(asyncio.Protocol):
    def __init__(self, on_data, on_lost):
        self.on_data = on_data
        self.on_lost = on_lost
        self.transport = None

    def connection_made(self, transport):
        self.transport = transport

    def data_received(self, data):
        self.on_data(data, self, False)

    def connection_lost(self, exc):
        self.on_lost(self)


class _TcpClient(Transport):
    def __init__(self, spec):
        self.spec = spec
        self.description = f"tcp {spec.host}:{spec.port}"
        self._protocol = None
        self._task = None
        self._closing = False
        self._lost = None

    async def open(self, on_data):
        self._on_data = on_data
        await self._connect()  # the first attempt must succeed: report a bad address now
        self._task = asyncio.get_running_loop().create_task(self._keep_connected())

    async def _connect(self):
        loop = asyncio.get_running_loop()
        self._lost = loop.create_future()
        host = self.spec.host if self.spec.host != "0.0.0.0" else "127.0.0.1"
        _, self._protocol = await loop.create_connection(
            lambda: _StreamProtocol(lambda d, p, g: self._on_data(d, None, g), self._dropped),
            host, self.spec.port)

    def _dropped(self, protocol):
        if self._lost is not None and not self._lost.done():
            self._lost.set_result(None)

    async def _keep_connected(self):
        while not self._closing:
            await self._lost
            self._protocol = None
            while not self._closing:
                await asyncio.sleep(_RECONNECT_PERIOD)
                with contextlib.suppress(OSError):
                    await self._connect()
                    break

    def send(self, data, peer=None):
        if self._protocol is not None and self._protocol.transport is not None:
            self._protocol.transport.write(data)

    async def close(self):
        self._closing = True
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        if self._protocol is not None and self._protocol.transport is not None:
            self._protocol.transport.close()


class _TcpServer(Transport):
    def __init__(self, spec):
        self.spec = spec
        self.description = f"tcpin {spec.host}:{spec.port}"
        self._clients = set()
        self._server = None

    async def open(self, on_data):
        loop = asyncio.get_running_loop()
        self._server = await loop.create_server(
            lambda: self._track(_StreamProtocol(on_data, self._clients.discard)),
            self.spec.host, self.spec.port, family=socket.AF_INET)

    def _track(self, protocol):
        self._clients.add(protocol)
        return protocol

    def send(self, data, peer=None):
        for client in ([peer] if peer is not None else list(self._clients)):
            if client.transport is not None and not client.transport.is_closing():
                client.transport.write(data)

    async def close(self):
        for client in list(self._clients):
            if client.transport is not None:
                client.transport.close()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()

    @property
    def local_address(self):
        return self._server.sockets[0].getsockname() if self._server else None


class _Serial(Transport):
    def __init__(self, spec):
        self.spec = spec
        self.description = f"serial {spec.device} @ {spec.baud}"
        self._port = None

    async def open(self, on_data):
        import serial  # pyserial; imported here so network-only use does not need a tty

        if not os.path.exists(self.spec.device) and not self.spec.device.upper().startswith("COM"):
            raise LinkError(f"cannot open {self.spec.url}: no such device {self.spec.device}")
        try:
            self._port = serial.Serial(self.spec.device, self.spec.baud, timeout=0,
                                       write_timeout=0)
        except serial.SerialException as exc:
            raise LinkError(f"cannot open {self.spec.url}: {exc}") from None
        self._on_data = on_data
        asyncio.get_running_loop().add_reader(self._port.fileno(), self._readable)

    def _readable(self):
        try:
            data = self._port.read(4096)
        except Exception:  # a vanished USB adapter; stop reading rather than spin
            asyncio.get_running_loop().remove_reader(self._port.fileno())
            return
        if data:
            self._on_data(data, None, False)

    def send(self, data, peer=None):
        if self._port is not None:
            with contextlib.suppress(Exception):
                self._port.write(data)

    async def close(self):
        if self._port is not None:
            with contextlib.suppress(Exception):
                asyncio.get_running_loop().remove_reader(self._port.fileno())
            self._port.close()
            self._port = None


class _TlogReplay(Transport):
    """Feeds a .tlog's packets at their recorded pace; sending is discarded."""

    def __init__(self, spec):
        self.spec = spec
        self.description = f"tlog {spec.device}"
        self._task = None
        self.finished = None
        self.error = None  # a FileFormatError met while playing, if any

    async def open(self, on_data):
        from gcs.files.tlog import iter_tlog_packets  # files is a leaf package

        path = self.spec.device
        if not os.path.isfile(path):
            raise LinkError(f"cannot open {self.spec.url}: no such file {path}")
        records = iter_tlog_packets(path)
        loop = asyncio.get_running_loop()
        self.finished = loop.create_future()
        self._task = loop.create_task(self._play(records, on_data))

    async def _play(self, records, on_data):
        loop = asyncio.get_running_loop()
        start_wall = loop.time()
        start_log = None
        try:
            for stamp, packet in records:
                if start_log is None:
                    start_log = stamp
                if self.spec.speed > 0:
                    due = start_wall + (stamp - start_log) / self.spec.speed
                    delay = due - loop.time()
                    if delay > 0:
                        await asyncio.sleep(delay)
                on_data(packet, None, True)
                if self.spec.speed == 0:
                    await asyncio.sleep(0)  # let the rest of the loop run
        except GcsError as exc:  # a corrupt record: playback ends there
            self.error = exc
        finally:
            if not self.finished.done():
                self.finished.set_result(None)

    def send(self, data, peer=None):
        pass

    async def close(self):
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._task


def _describe_os_error(exc):
    if isinstance(exc, OSError):
        if exc.errno and exc.errno > 0 and not isinstance(exc, socket.gaierror):
            # asyncio's "Connect call failed ('127.0.0.1', 1)" hides the reason
            return os.strerror(exc.errno).lower()
        if exc.strerror:
            return exc.strerror.lower()
    return str(exc)
