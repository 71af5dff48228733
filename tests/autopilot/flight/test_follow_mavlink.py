"""FOLLOW fed over MAVLink: other systems' GLOBAL_POSITION_INT / FOLLOW_TARGET → traffic.

The decoding rules are AP_Follow's; the last test flies two vehicles, each with its
own endpoint on real UDP sockets, the leader's telemetry going straight to the
follower's port (a radio network), and checks the follower keeps its offset.
"""

from __future__ import annotations

import math

import pytest

from autopilot.mavlink import MavlinkEndpoint
from autopilot.mavlink.traffic_server import TrafficReceiver
from autopilot.mavlink.wire import mavlink
from autopilot.runner import Runner, RunnerConfig
from autopilot.traffic import SOURCE_FOLLOW_TARGET, TrafficFeed, TrafficTable

from tests.autopilot.mavlink.helpers import FakeClock, MemoryLink, free_udp_port, from_gcs, packet, make_store

pytestmark = pytest.mark.timeout(120)

M = mavlink


def gpi(t_ms=1000, lat=47.3977420, lon=8.5455940, alt=498.0, rel=10.0, v=(1.0, -2.0, 0.5), hdg=9000):
    return M.MAVLink_global_position_int_message(
        t_ms, int(round(lat * 1e7)), int(round(lon * 1e7)), int(alt * 1000), int(rel * 1000),
        int(v[0] * 100), int(v[1] * 100), int(v[2] * 100), hdg)


def follow_target(t_ms=1000, caps=0b1011, lat=47.3977420, lon=8.5455940, alt=498.0,
                  q=(math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))):
    return M.MAVLink_follow_target_message(
        t_ms, caps, int(round(lat * 1e7)), int(round(lon * 1e7)), alt, [1.5, 0.5, 0.0], [0.0] * 3,
        list(q), [0.0] * 3, [0.0] * 3, 0)


@pytest.mark.timeout(10)
def test_global_position_int_of_another_system_becomes_a_follow_target():
    clock = FakeClock(50.0)
    table = TrafficTable()
    rx = TrafficReceiver(table, clock)
    rx.handle_global_position_int(from_gcs(gpi(), sysid=7, compid=1))
    report = table.get(7)
    assert report.sysid == 7 and report.time == 50.0 and report.sent == 1.0
    assert (report.lat_deg, report.lon_deg) == pytest.approx((47.397742, 8.545594))
    assert (report.alt_amsl, report.alt_rel) == pytest.approx((498.0, 10.0))
    assert report.velocity_ned == pytest.approx((1.0, -2.0, 0.5))
    assert report.heading == pytest.approx(math.pi / 2)
    # no fix, an unknown heading, an older (reordered) report
    rx.handle_global_position_int(from_gcs(gpi(lat=0.0, lon=0.0), sysid=8, compid=1))
    assert table.get(8) is None
    rx.handle_global_position_int(from_gcs(gpi(t_ms=2000, hdg=65535), sysid=9, compid=1))
    assert table.get(9).heading is None
    rx.handle_global_position_int(from_gcs(gpi(t_ms=900, lat=47.5), sysid=7, compid=1))
    assert table.get(7).lat_deg == pytest.approx(47.397742)
    assert table.sysids() == [7, 9]


@pytest.mark.timeout(10)
def test_follow_target_needs_a_position_and_then_wins_over_global_position_int():
    table = TrafficTable()
    rx = TrafficReceiver(table, FakeClock(5.0))
    rx.handle_follow_target(from_gcs(follow_target(caps=0b1010), sysid=20, compid=1))
    assert table.get(20) is None                   # no position bit
    rx.handle_follow_target(from_gcs(follow_target(), sysid=20, compid=1))
    report = table.get(20)
    assert report.source == SOURCE_FOLLOW_TARGET and report.alt_rel is None
    assert report.velocity_ned == pytest.approx((1.5, 0.5, 0.0))
    assert report.heading == pytest.approx(math.pi / 2)  # from attitude_q (yaw 90°)
    rx.handle_global_position_int(from_gcs(gpi(t_ms=5000, lat=47.0), sysid=20, compid=1))
    assert table.get(20).source == SOURCE_FOLLOW_TARGET  # as AP_Follow: FOLLOW_TARGET is kept


@pytest.mark.timeout(10)
def test_the_endpoint_records_others_but_never_itself():
    link = MemoryLink(sysid=3)
    table = TrafficTable()
    ep = MavlinkEndpoint(_Quiet(), make_store(), 3, [link], FakeClock(1.0), traffic=table)
    link.inject(packet(gpi(), sysid=4, compid=1))
    link.inject(packet(gpi(), sysid=3, compid=1))        # our own, looped back
    link.inject(packet(follow_target(), sysid=5, compid=1))
    ep.poll(1.0)
    assert table.sysids() == [4, 5]
    feed = TrafficFeed(table, own_sysid=4)
    assert feed.get(4) is None and feed.get(5) is not None  # a feed never shows its own vehicle


class _Quiet:
    """Flight code that has nothing to say (telemetry off in this test)."""

    def status(self):
        from autopilot.interface import VehicleStatus

        return VehicleStatus()


def _vehicle(sysid: int, links, seed: int) -> Runner:
    runner = Runner(RunnerConfig(frame="heli", sysid=sysid, links=tuple(links), lockstep=True, seed=seed,
                                 estimator="complementary", control_rate=50.0, position_rate=10.0))
    return runner


@pytest.mark.timeout(120)
def test_follower_hears_its_leader_over_udp_and_keeps_the_offset():
    port = free_udp_port()
    follower = _vehicle(2, [f"udpin:127.0.0.1:{port}"], seed=11)
    leader = _vehicle(1, [f"udpout:127.0.0.1:{port}"], seed=12)   # the "radio": straight to the follower
    pair = (leader, follower)
    try:
        def step(seconds):
            for _ in range(int(round(seconds / leader.dt_control))):
                for r in pair:
                    r.step()

        step(3.0)
        for r in pair:
            assert r.flight.arm().ok and r.flight.takeoff(10.0).ok
        step(12.0)
        assert all(not r.flight.mode.taking_off for r in pair)
        assert follower.traffic.get(1) is not None, "no GLOBAL_POSITION_INT from the leader arrived"
        for name, value in dict(FOLL_ENABLE=1, FOLL_SYSID=1, FOLL_OFS_X=-6.0, FOLL_OFS_Y=4.0,
                                FOLL_OFS_Z=-1.0, FOLL_POS_P=0.3).items():
            follower.params.set(name, value)
        result = follower.flight.set_mode(23)
        assert result.ok, result.reason
        h = leader.home  # both start at the same home: true NED positions compare directly
        assert (h.lat, h.lon) == (follower.home.lat, follower.home.lon)
        assert leader.flight.set_position_target(30.0, 20.0, -12.0, None, None, None, None).ok
        step(30.0)
        rel = [f - l for f, l in zip(follower.true_position_ned, leader.true_position_ned)]
        err = math.dist(rel, (-6.0, 4.0, -1.0))
        print(f"\noffset over UDP: {[round(x, 2) for x in rel]} (error {err:.2f} m), "
              f"{follower.endpoint.traffic.received} reports received")
        assert err < 1.5
        assert follower.endpoint.traffic.received >= 10 * 40 * 0.9   # 10 Hz for ~40 s
    finally:
        for r in pair:
            r.close()
