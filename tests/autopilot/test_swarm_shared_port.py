"""One UDP port for a whole swarm: messages routed by target system id (real sockets)."""

from __future__ import annotations

import time

import pytest

from autopilot.mavlink.link import open_link
from autopilot.mavlink.shared_link import SharedTransport
from autopilot.mavlink.wire import mavlink as M
from autopilot.swarm import Swarm, SwarmConfig

from tests.autopilot.mavlink.helpers import free_udp_port
from tests.system.harness import UdpPeer

pytestmark = pytest.mark.timeout(120)


def _command(target: int):
    return M.MAVLink_command_long_message(target, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                          M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)


def _wait(condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)  # polling a socket with a deadline, not synchronising


@pytest.mark.timeout(20)
def test_transport_routes_by_target_and_broadcasts_the_rest():
    port = free_udp_port()
    transport = SharedTransport(open_link(f"udpin:127.0.0.1:{port}", 1))
    views = {s: transport.view(s) for s in (1, 2, 3)}
    client = UdpPeer(port)
    try:
        client.send(_command(2))
        client.send(_command(0))                                  # broadcast
        client.send(_command(9))                                  # nobody
        client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))  # no target field
        got = {}
        t = 0.0

        def arrived():
            nonlocal t
            t += 0.02
            for s, v in views.items():
                got.setdefault(s, []).extend(v.receive(t))
            return sum(len(x) for x in got.values()) >= 7
        _wait(arrived)
        kinds = {s: [(m.get_type(), getattr(m, "target_system", None)) for m in got[s]] for s in got}
        assert kinds[2] == [("COMMAND_LONG", 2), ("COMMAND_LONG", 0), ("HEARTBEAT", None)]
        assert kinds[1] == kinds[3] == [("COMMAND_LONG", 0), ("HEARTBEAT", None)]
        assert transport.unrouted == 1
        # each view sends with its own system id through the one socket (to the peer heard)
        views[3].send(M.MAVLink_heartbeat_message(4, 3, 0, 0, 3, 3), 1.0)
        _wait(lambda: client.read())
        assert [m.get_srcSystem() for m in client.messages] == [3]
    finally:
        for v in views.values():
            v.close()
        client.close()


@pytest.mark.timeout(60)
def test_a_swarm_on_one_port_answers_each_system_id_separately():
    port = free_udp_port()
    swarm = Swarm(SwarmConfig(count=3, sysid_base=40, links=(f"udpin:127.0.0.1:{port}",), shared_port=True,
                              lockstep=True))
    client = UdpPeer(port)
    try:
        client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))  # make ourselves a peer
        for target in (41, 42):
            client.send(_command(target))

        def answered():
            swarm.step()
            acks = [m for m in client.read() if m.get_type() == "COMMAND_ACK"]
            return len(acks) >= 2
        _wait(answered, timeout=20.0)
        acks = [m for m in client.messages if m.get_type() == "COMMAND_ACK"]
        assert sorted(m.get_srcSystem() for m in acks) == [41, 42]      # not 40: it was not asked
        versions = [m.get_srcSystem() for m in client.messages if m.get_type() == "AUTOPILOT_VERSION"]
        assert sorted(versions) == [41, 42]
        _wait(lambda: (swarm.step(), {m.get_srcSystem() for m in client.read()
                                      if m.get_type() == "HEARTBEAT"} == {40, 41, 42})[1], timeout=20.0)
    finally:
        swarm.close()
        client.close()
