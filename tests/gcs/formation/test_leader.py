"""The virtual leader over real loopback UDP: what a follower receives from it.

Scripted vehicles (tests.gcs.fake_vehicle) send to the ground station's port and
record every datagram they get back; the leader runs on the ground station's loop on
a clock at 5x, so its 10 Hz (simulated) broadcasts arrive at 50 a wall second.
"""

import math
import statistics

import pytest

from gcs.api import connect
from gcs.formation.clock import SimClock
from gcs.formation.geometry import ned_offset
from gcs.formation.leader import VirtualLeader
from gcs.formation.path import parse_shape
from gcs.link.codec import mavlink
from tests.gcs.conftest import free_udp_port
from tests.system.gcs.support import wait_until
from tests.gcs.fake_vehicle import FakeVehicle

pytestmark = pytest.mark.timeout(60)
ORIGIN = (47.397742, 8.545594, 488.0)



def from_leader(vehicle, kind, sysid=250):
    return [m for m in vehicle.received_of(kind) if m.get_srcSystem() == sysid]


@pytest.fixture
def station():
    port = free_udp_port()
    gs = connect(f"udpin:127.0.0.1:{port}", stream_rate=None, heartbeat_period=0.1)
    vehicles = [FakeVehicle(("127.0.0.1", port), system_id=s).start() for s in (2, 3, 4)]
    try:
        wait_until(lambda: gs.vehicles() == [2, 3, 4], 10, "three vehicles")
        yield gs, vehicles
    finally:
        for v in vehicles:
            v.stop()
        gs.close()


def start_leader(gs, targets, path="figure8:speed=3,size=30,alt=10"):
    async def make():
        leader = VirtualLeader(gs.core.hub, parse_shape(path), ORIGIN, targets,
                               clock=SimClock(speedup=5.0), rate=10.0)
        leader.start()
        leader.begin()
        return leader
    return gs.call(make())


def test_followers_receive_a_vehicle_like_leader_on_the_vehicles_clock(station):
    gs, (v2, v3, v4) = station
    leader = start_leader(gs, targets=(2, 3))
    wait_until(lambda: len(from_leader(v2, "GLOBAL_POSITION_INT")) >= 60, 20, "60 positions")
    gs.call(leader.stop())

    beat = from_leader(v2, "HEARTBEAT")[0]
    assert (beat.type, beat.autopilot) == (mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_GENERIC)
    assert beat.get_srcComponent() == 1
    positions = from_leader(v2, "GLOBAL_POSITION_INT")
    stamps = [m.time_boot_ms for m in positions]
    assert statistics.median(b - a for a, b in zip(stamps, stamps[1:])) == pytest.approx(100, abs=10)
    # about one heartbeat per simulated second
    beats = from_leader(v2, "HEARTBEAT")
    assert len(beats) == pytest.approx((stamps[-1] - stamps[0]) / 1000.0, abs=2)

    path = parse_shape("figure8:speed=3,size=30,alt=10")
    begin = leader.history[0].time - leader.history[0].path_time
    for m in positions[20:]:
        expect = path.sample(m.time_boot_ms / 1000.0 - begin)
        north, east = ned_offset(m.lat * 1e-7, m.lon * 1e-7, ORIGIN[0], ORIGIN[1])
        assert (north, east) == pytest.approx(expect.position[:2], abs=0.02)
        assert m.relative_alt == 10000 and m.alt == 498000
        assert (m.vx / 100, m.vy / 100) == pytest.approx(expect.velocity[:2], abs=0.011)
        course = math.degrees(math.atan2(expect.velocity[1], expect.velocity[0])) % 360
        assert m.hdg / 100 == pytest.approx(course, abs=0.5)
    follow = from_leader(v2, "FOLLOW_TARGET")[-1]
    assert follow.est_capabilities == 1 | 2 | 8
    assert follow.alt == pytest.approx(498.0)
    assert math.hypot(*follow.vel[:2]) == pytest.approx(3.0, abs=0.01)
    # sent to the followers' peers only
    assert from_leader(v3, "GLOBAL_POSITION_INT") and not from_leader(v4, "GLOBAL_POSITION_INT")


def test_a_stopped_leader_is_silent(station):
    gs, (v2, _, _) = station
    leader = start_leader(gs, targets=(2,), path="hover:alt=5")
    wait_until(lambda: len(from_leader(v2, "GLOBAL_POSITION_INT")) >= 5, 10, "positions")
    gs.call(leader.stop())
    count = len(from_leader(v2, "GLOBAL_POSITION_INT"))
    beats = len([m for m in v2.received_of("HEARTBEAT") if m.get_srcSystem() == 255])
    # the ground station keeps sending its own 10 Hz heartbeat: wait for three more of them
    wait_until(lambda: len([m for m in v2.received_of("HEARTBEAT") if m.get_srcSystem() == 255])
               >= beats + 3, 10, "ground-station heartbeats")
    assert len(from_leader(v2, "GLOBAL_POSITION_INT")) == count
    assert not leader.running


def test_leader_id_must_be_a_vehicle_id(station):
    gs, _ = station
    with pytest.raises(ValueError, match="1..254"):
        VirtualLeader(gs.core.hub, parse_shape("hover"), ORIGIN, system_id=255)
