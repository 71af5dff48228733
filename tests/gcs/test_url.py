import pytest

from gcs.errors import ConnectionStringError
from gcs.link.url import parse_connection_string

pytestmark = pytest.mark.timeout(120)


@pytest.mark.parametrize("url, kind, host, port", [
    ("udpin:0.0.0.0:14550", "udpin", "0.0.0.0", 14550),
    ("udp:127.0.0.1:14550", "udpin", "127.0.0.1", 14550),
    ("udpout:10.0.0.2:14550", "udpout", "10.0.0.2", 14550),
    ("udpin://:14540", "udpin", "0.0.0.0", 14540),
    ("tcp:127.0.0.1:5760", "tcp", "127.0.0.1", 5760),
    ("tcpin:0.0.0.0:5760", "tcpin", "0.0.0.0", 5760),
])
def test_network_forms(url, kind, host, port):
    spec = parse_connection_string(url)
    assert (spec.kind, spec.host, spec.port) == (kind, host, port)


@pytest.mark.parametrize("url, device, baud", [
    ("/dev/ttyUSB0,115200", "/dev/ttyUSB0", 115200),
    ("/dev/ttyACM0:921600", "/dev/ttyACM0", 921600),
    ("/dev/ttyS1", "/dev/ttyS1", 57600),
    ("serial:/dev/ttyUSB1:57600", "/dev/ttyUSB1", 57600),
    ("COM3,115200", "COM3", 115200),
])
def test_serial_forms(url, device, baud):
    spec = parse_connection_string(url)
    assert (spec.kind, spec.device, spec.baud) == ("serial", device, baud)


def test_tlog_replay_speed():
    spec = parse_connection_string("tlog:flight.tlog@4")
    assert (spec.kind, spec.device, spec.speed) == ("tlog", "flight.tlog", 4.0)


@pytest.mark.parametrize("url, words", [
    ("", "empty"), ("udpin:127.0.0.1:port", "not a number"), ("udpout:1.2.3.4:70000", "range"),
    ("bogus:1:2", "expected"), ("/dev/ttyUSB0,fast", "baud"), ("tlog:", "path"),
])
def test_bad_strings_name_the_problem(url, words):
    with pytest.raises(ConnectionStringError) as info:
        parse_connection_string(url)
    assert words in str(info.value)
