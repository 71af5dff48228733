"""``autopilot --count 4`` as a real process: four MAVLink systems, on their own ports or one.

Each vehicle is asked over real UDP on loopback; the answers must come from the
system id asked, on the port it owns (per-vehicle ports) or routed by target
system id (``--shared-port``). Bad swarm input exits with status 2 and one line.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from .harness import REPO, M, UdpPeer, free_udp_port_block, wait_until

pytestmark = pytest.mark.timeout(120)

def _ask_until_acked(peer: UdpPeer, target: int) -> None:
    def acked():
        peer.heartbeat()
        peer.request_version(target)
        return target in peer.sources("COMMAND_ACK")
    wait_until(acked, 20.0, f"COMMAND_ACK from system {target}", interval=0.2)


def test_count_4_answers_on_its_own_ports_with_distinct_sysids(start_autopilot):
    base = free_udp_port_block(4)
    ap = start_autopilot(args=["--count", "4", "--sysid-base", "11", "--mavlink", f"udpin:127.0.0.1:{base}"],
                         sysid=11)
    wait_until(lambda: {m.get_srcSystem() for m in ap.monitor.messages("HEARTBEAT")} >= {11, 12, 13, 14},
               20.0, "heartbeats of systems 11..14 on the shared udpout link")
    peers = [UdpPeer(base + i) for i in range(4)]
    try:
        for i, peer in enumerate(peers):
            _ask_until_acked(peer, 11 + i)
        for i, peer in enumerate(peers):
            assert peer.sources("HEARTBEAT") | peer.sources("COMMAND_ACK") == {11 + i}, \
                f"port {base + i} must carry system {11 + i} only"
        # a command for system 12 sent to system 11's port is not answered: system 11 handles
        # it (in order) before the request that follows it, whose ACK is then awaited
        peers[0].send(M.MAVLink_command_long_message(12, 1, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                                                     0, 1, 0, 0, 0, 0, 0, 0))
        seen = len(peers[0].read())
        peers[0].request_version(11)
        wait_until(lambda: any(m.get_type() == "COMMAND_ACK" for m in peers[0].read()[seen:]), 20.0,
                   "the ACK of the request after the misaddressed one")
        assert not [m for m in peers[0].read() if m.get_type() == "COMMAND_ACK"
                    and m.command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES]
        assert "4 heli vehicles, sysid 11..14" in ap.stderr()
    finally:
        for p in peers:
            p.close()


def test_count_4_on_one_shared_port_routes_by_system_id(start_autopilot):
    base = free_udp_port_block(1)
    ap = start_autopilot(args=["--count", "4", "--shared-port", "--mavlink", f"udpin:127.0.0.1:{base}"])
    peer = UdpPeer(base)
    try:
        for target in (1, 2, 3, 4):
            _ask_until_acked(peer, target)
        wait_until(lambda: (peer.heartbeat(), peer.sources("HEARTBEAT") == {1, 2, 3, 4})[1], 20.0,
                   "heartbeats of systems 1..4 on one port", interval=0.2)
        acks = [m for m in peer.read() if m.get_type() == "COMMAND_ACK"]
        versions = [m for m in peer.read() if m.get_type() == "AUTOPILOT_VERSION"]
        assert {m.get_srcSystem() for m in acks} == {m.get_srcSystem() for m in versions} == {1, 2, 3, 4}
        assert "sysid 1..4 on shared udpout" in ap.stderr() and f"udpin:127.0.0.1:{base}" in ap.stderr()
    finally:
        peer.close()


@pytest.mark.parametrize("setup, words", [
    ("dup", "line 3: duplicate sysid 2 (also line 2)"),
    ("range", "system ids 252..256 do not fit 1..255"),
])
def test_bad_swarm_input_exits_2_with_one_line(tmp_path, setup, words):
    if setup == "dup":
        path = tmp_path / "place.csv"
        path.write_text("sysid,north,east\n2,0,0\n2,10,0\n")
        argv = ["--placement", str(path)]
    else:
        argv = ["--count", "5", "--sysid-base", "252"]
    proc = subprocess.run([sys.executable, "-m", "autopilot.cli", *argv], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autopilot: error: ") and words in lines[0]
