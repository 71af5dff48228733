"""Connection strings: parse the MAVProxy/pymavlink spellings into a `LinkSpec`.

Accepted forms (an optional ``//`` after the scheme is allowed, as MAVSDK writes it)::

    udpin:HOST:PORT      listen for datagrams (answers every peer it heard)
    udp:HOST:PORT        same as udpin (pymavlink's meaning)
    udpout:HOST:PORT     send datagrams to HOST:PORT
    tcp:HOST:PORT        connect to a TCP server
    tcpin:HOST:PORT      accept TCP clients
    serial:DEVICE[:BAUD] a serial device; also DEVICE[,BAUD] or DEVICE[:BAUD] with a path
    tlog:PATH[@SPEED]    replay a telemetry log as if live
"""

import socket
from dataclasses import dataclass

from gcs.errors import ConnectionStringError

__all__ = ["LinkSpec", "parse_connection_string", "DEFAULT_BAUD", "free_udp_port"]

DEFAULT_BAUD = 57600
_NET_KINDS = {"udpin": "udpin", "udp": "udpin", "udpout": "udpout", "tcp": "tcp", "tcpin": "tcpin"}


@dataclass(frozen=True)
class LinkSpec:
    """A parsed connection string.

    Attributes
    ----------
    kind : str
        One of ``udpin``, ``udpout``, ``tcp``, ``tcpin``, ``serial``, ``tlog``.
    url : str
        The original string, for messages.
    host, port : str, int
        Network address (network kinds).
    device : str
        Serial device or tlog path.
    baud : int
        Serial baud rate.
    speed : float
        Replay speed factor for ``tlog`` (1 = real time, 0 = as fast as possible).
    """

    kind: str
    url: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = DEFAULT_BAUD
    speed: float = 1.0


def parse_connection_string(url):
    """Parse a connection string.

    Parameters
    ----------
    url : str
        See the module docstring for the forms.

    Returns
    -------
    LinkSpec

    Raises
    ------
    ConnectionStringError
        If the string matches no form or a port/baud is not a number in range.

    Examples
    --------
    >>> parse_connection_string("udpin:0.0.0.0:14550").port
    14550
    >>> parse_connection_string("/dev/ttyUSB0,115200").baud
    115200
    """
    if not isinstance(url, str) or not url.strip():
        raise ConnectionStringError(url, "empty connection string")
    text = url.strip()
    scheme, sep, rest = text.partition(":")
    if sep and rest.startswith("//"):
        rest = rest[2:]
    scheme = scheme.lower()
    if sep and scheme in _NET_KINDS:
        host, port = _parse_host_port(url, rest)
        return LinkSpec(kind=_NET_KINDS[scheme], url=url, host=host, port=port)
    if sep and scheme == "serial":
        device, colon, baud = rest.rpartition(":")
        if not colon or not baud.isdigit():
            device, baud = rest, ""
        return _serial(url, device, baud)
    if sep and scheme == "tlog":
        path, _, speed = rest.rpartition("@") if "@" in rest else (rest, "", "")
        if not path:
            raise ConnectionStringError(url, "tlog needs a path, e.g. tlog:flight.tlog")
        try:
            factor = float(speed) if speed else 1.0
        except ValueError:
            raise ConnectionStringError(url, f"replay speed {speed!r} is not a number") from None
        if factor < 0:
            raise ConnectionStringError(url, "replay speed must be >= 0")
        return LinkSpec(kind="tlog", url=url, device=path, speed=factor)
    if text.startswith(("/", ".")) or text.upper().startswith("COM"):
        for delim in (",", ":"):
            if delim in text:
                device, _, baud = text.rpartition(delim)
                return _serial(url, device, baud)
        return _serial(url, text, "")
    raise ConnectionStringError(
        url, "expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, "
        "serial:DEVICE:BAUD, DEVICE,BAUD or tlog:PATH")


def _parse_host_port(url, rest):
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        # "udpin:14550" means all interfaces on that port
        host, port_text = "", rest
    if not port_text.isdigit():
        raise ConnectionStringError(url, f"port {port_text!r} is not a number")
    port = int(port_text)
    if not 0 < port < 65536:
        raise ConnectionStringError(url, f"port {port} out of range 1..65535")
    return host or "0.0.0.0", port


def _serial(url, device, baud_text):
    if not device:
        raise ConnectionStringError(url, "no serial device given")
    if baud_text and not baud_text.isdigit():
        raise ConnectionStringError(url, f"baud rate {baud_text!r} is not a number")
    baud = int(baud_text) if baud_text else DEFAULT_BAUD
    if baud <= 0:
        raise ConnectionStringError(url, "baud rate must be positive")
    return LinkSpec(kind="serial", url=url, device=device, baud=baud)


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port on ``host`` that nobody is bound to right now (for a ``udpin:`` link)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]
