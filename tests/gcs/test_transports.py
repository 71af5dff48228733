"""Each transport against a pymavlink (mavutil) peer: heartbeats both ways."""

import threading
import time

import pytest

from gcs.api import connect
from tests.gcs.conftest import free_udp_port

pytestmark = pytest.mark.timeout(120)


def _tcp_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _vehicle(url, got_gcs, stop):
    from pymavlink import mavutil
    conn = None
    deadline = time.monotonic() + 10
    while conn is None and time.monotonic() < deadline:
        try:
            conn = mavutil.mavlink_connection(url, source_system=1, source_component=1,
                                              dialect="ardupilotmega", autoreconnect=True)
        except OSError:
            time.sleep(0.05)  # the GCS server is not listening yet: retry
    while not stop.is_set():
        conn.mav.heartbeat_send(4, 3, 1, 1, 3)  # heli, ArduPilot, custom mode ACRO
        msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if msg is not None and msg.get_srcSystem() == 255 and msg.get_srcComponent() == 190:
            got_gcs.set()
    conn.close()


@pytest.mark.parametrize("gcs_kind, vehicle_kind", [
    ("tcpin", "tcp"), ("tcp", "tcpin"), ("udpout", "udpin"), ("udpin", "udpout")])
def test_heartbeats_both_ways(monkeypatch, gcs_kind, vehicle_kind):
    monkeypatch.setenv("MAVLINK20", "1")
    port = _tcp_port() if "tcp" in gcs_kind else free_udp_port()
    got_gcs, stop = threading.Event(), threading.Event()
    url = f"{vehicle_kind}:127.0.0.1:{port}"
    if gcs_kind == "tcp":
        # the vehicle is the server: it must listen before the GCS connects
        thread = threading.Thread(target=_vehicle, args=(url, got_gcs, stop), daemon=True)
        thread.start()
        deadline = time.monotonic() + 5
        gs = None
        while gs is None:
            try:
                gs = connect(f"{gcs_kind}:127.0.0.1:{port}")
            except Exception:
                if time.monotonic() > deadline:
                    raise
                stop.wait(0.05)  # poll until the vehicle listens
    else:
        gs = connect(f"{gcs_kind}:127.0.0.1:{port}")
        thread = threading.Thread(target=_vehicle, args=(url, got_gcs, stop), daemon=True)
        thread.start()
    try:
        v = gs.vehicle(1, timeout=10)
        assert v.state.mode == "ACRO" and v.state.mav_type == 4
        assert got_gcs.wait(5)
    finally:
        stop.set()
        thread.join(5)
        gs.close()
