"""Fixtures for the gcs tests: free loopback ports, a ground station, fake vehicles."""

import socket

import pytest

from gcs.api import connect
from tests.gcs.fake_vehicle import FakeVehicle


def free_udp_port():
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def gcs_port():
    return free_udp_port()


@pytest.fixture
def ground_station(gcs_port, tmp_path):
    gs = connect(f"udpin:127.0.0.1:{gcs_port}", tlog=tmp_path)
    yield gs
    gs.close()


@pytest.fixture
def vehicle_peer(gcs_port):
    with FakeVehicle(("127.0.0.1", gcs_port), system_id=1) as peer:
        yield peer
