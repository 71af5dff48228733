"""FOLLOW (heli mode 23): a leader seen only through FollowTarget records.

A helicopter in lockstep on the simulator follows a synthetic leader whose
reports the test writes into the vehicle's traffic table, exactly what the
MAVLink side does with a received GLOBAL_POSITION_INT. Positions are checked
against the simulator's truth; figures print with ``-s``.
"""

from __future__ import annotations

import math

import pytest

from autopilot.flight.follow import FOLLOW_TIMEOUT, initial_offsets, leader_in_frame, offset_ned, LeaderState
from autopilot.flight.geo import GeoReference
from autopilot.interface import Outcome
from autopilot.runner import Runner, RunnerConfig
from autopilot.traffic import FollowTarget

pytestmark = pytest.mark.timeout(120)

LEADER = 7


class SyntheticLeader:
    """A moving point reported like a vehicle (position, velocity, heading) about ``home``."""

    def __init__(self, runner: Runner, start=(20.0, 0.0, -10.0), velocity=(0.0, 0.0, 0.0),
                 heading: float | None = 0.0, sysid: int = LEADER):
        h = runner.home
        self.ref = GeoReference(math.degrees(h.lat), math.degrees(h.lon), h.alt)
        self.runner = runner
        self.position = list(start)
        self.velocity = list(velocity)
        self.heading = heading
        self.sysid = sysid
        self.silent = False

    def report(self) -> None:
        t = self.runner.time
        lat, lon, alt = self.ref.to_geodetic(*self.position)
        self.runner.traffic.update(FollowTarget(
            sysid=self.sysid, time=t, sent=t, lat_deg=lat, lon_deg=lon, alt_amsl=alt,
            alt_rel=-self.position[2], velocity_ned=tuple(self.velocity), heading=self.heading))

    def fly(self, seconds: float, period: float = 0.1) -> None:
        """Advance the runner, moving the leader and reporting it every ``period`` s."""
        for _ in range(int(round(seconds / period))):
            for i in range(3):
                self.position[i] += self.velocity[i] * period
            if not self.silent:
                self.report()
            self.runner.run_for(period)


def flying(seed: int = 5, **follow) -> Runner:
    """A helicopter hovering 10 m over home in GUIDED, FOLL_* set from ``follow``."""
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=seed, sysid=1,
                                 estimator="complementary", control_rate=50.0))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    assert fc.arm().ok and fc.takeoff(10.0).ok
    assert runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    for name, value in dict(dict(FOLL_ENABLE=1, FOLL_SYSID=LEADER), **follow).items():
        runner.params.set(name, value)
    return runner


def true_offset(runner: Runner, leader: SyntheticLeader):
    p = runner.true_position_ned
    return tuple(p[i] - leader.position[i] for i in range(3))


def texts(runner: Runner) -> list[str]:
    return [text for _, _, text in runner.flight.messages]


# -- geometry (pure functions) ---------------------------------------------------------
@pytest.mark.timeout(10)
def test_offsets_in_ned_and_relative_to_the_leader_heading():
    assert offset_ned((-5.0, 2.0, -1.0), 0, math.pi / 2) == (-5.0, 2.0, -1.0)
    n, e, d = offset_ned((-5.0, 2.0, -1.0), 1, math.pi / 2)  # leader facing east: behind = west
    assert (n, e, d) == pytest.approx((-2.0, -5.0, -1.0))
    assert offset_ned((-5.0, 0.0, 0.0), 1, None) is None        # relative needs a heading
    leader = LeaderState(LEADER, (10.0, 0.0, -10.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi / 2, 0.0, 0.0)
    ofs = initial_offsets((10.0, -4.0, -12.0), leader, 1)      # 4 m west of an east-facing leader
    assert ofs == pytest.approx((-4.0, 0.0, -2.0))
    assert offset_ned(ofs, 1, math.pi / 2) == pytest.approx((0.0, -4.0, -2.0))


@pytest.mark.timeout(10)
def test_leader_altitude_relative_or_absolute():
    ref = GeoReference(47.0, 8.0, 500.0)
    lat, lon, alt = ref.to_geodetic(10.0, 5.0, -30.0)            # 530 m AMSL
    report = FollowTarget(LEADER, 0.0, 0.0, lat, lon, alt, alt_rel=12.0, velocity_ned=(0.0, 0.0, 0.0),
                          heading=None)
    # FOLL_ALT_TYPE 1: 12 m above *our* home (at 505 m AMSL) → 517 m → down −17 about the origin
    assert leader_in_frame(report, ref, 505.0, 1) == pytest.approx((10.0, 5.0, -17.0), abs=1e-6)
    assert leader_in_frame(report, ref, 505.0, 0) == pytest.approx((10.0, 5.0, -30.0), abs=1e-6)


# -- flying ---------------------------------------------------------------------------------
@pytest.mark.timeout(120)
@pytest.mark.parametrize("ofs_type, heading, expect", [
    (0, math.pi / 2, (-8.0, 6.0, -2.0)),      # NED: the heading does not matter
    (1, math.pi / 2, (-6.0, -8.0, -2.0)),     # relative: 8 m behind an east-facing leader is west
])
def test_follow_keeps_the_offset_of_a_moving_leader(ofs_type, heading, expect):
    runner = flying(FOLL_OFS_TYPE=ofs_type, FOLL_OFS_X=-8.0, FOLL_OFS_Y=6.0, FOLL_OFS_Z=-2.0,
                    FOLL_POS_P=0.3)
    leader = SyntheticLeader(runner, start=(0.0, 10.0, -12.0), velocity=(0.0, 2.0, 0.0), heading=heading)
    leader.fly(0.5)
    result = runner.flight.set_mode(23)
    assert result.ok, result.reason
    leader.fly(25.0)                              # settle behind the moving leader
    errors = []
    for _ in range(20):
        leader.fly(0.5)
        off = true_offset(runner, leader)
        errors.append(math.dist(off, expect))
    print(f"\nOFS_TYPE {ofs_type}: offset error mean {sum(errors) / len(errors):.2f} m, "
          f"max {max(errors):.2f} m")
    assert max(errors) < 1.0                       # the thesis' formation: −1 to 2 m
    assert sum(errors) / len(errors) < 0.7
    assert not runner.flight.mode.holding


@pytest.mark.timeout(120)
def test_silent_leader_makes_the_follower_hold_after_3_s():
    runner = flying(FOLL_OFS_X=-5.0, FOLL_POS_P=0.3)
    leader = SyntheticLeader(runner, start=(5.0, 0.0, -10.0), velocity=(1.5, 0.0, 0.0))
    leader.fly(0.5)
    assert runner.flight.set_mode(23).ok
    leader.fly(10.0)
    leader.silent = True
    t_silent = runner.time
    leader.fly(FOLLOW_TIMEOUT - 0.5)
    assert not runner.flight.mode.holding, "held before the 3 s timeout"
    leader.fly(1.0)
    assert runner.flight.mode.holding
    lost = [(t, text) for t, _, text in runner.flight.messages if "lost leader" in text]
    assert lost and lost[0][1] == f"Follow: lost leader {LEADER}, holding"
    assert FOLLOW_TIMEOUT - 0.1 <= lost[0][0] - t_silent <= FOLLOW_TIMEOUT + 0.2
    runner.run_for(5.0)                             # braked: the hold point stays put
    here = runner.true_position_ned
    runner.run_for(5.0)
    drift = math.dist(here, runner.true_position_ned)
    speed = math.hypot(*runner.true_velocity_ned[:2])
    print(f"\nhold: drift {drift:.2f} m in 5 s, speed {speed:.2f} m/s")
    assert drift < 1.0 and speed < 0.5
    assert runner.flight.mode.mode_number == 23    # still FOLLOW, waiting
    leader.silent = False                           # back: following again
    leader.fly(1.0)
    assert not runner.flight.mode.holding
    assert f"Follow: leader {LEADER} regained" in texts(runner)


@pytest.mark.timeout(120)
def test_leader_beyond_dist_max_is_refused_and_stops_following():
    runner = flying(FOLL_OFS_X=-5.0, FOLL_DIST_MAX=50.0)
    far = SyntheticLeader(runner, start=(80.0, 0.0, -10.0))
    far.fly(0.5)
    result = runner.flight.set_mode(23)
    assert result.outcome == Outcome.DENIED
    assert "beyond FOLL_DIST_MAX 50 m" in result.reason
    assert any("refused" in t and "FOLL_DIST_MAX" in t for t in texts(runner))  # STATUSTEXT
    assert runner.flight.mode.mode_number == 4
    # accepted while near; a leader outrunning us (25 m/s) past FOLL_DIST_MAX makes it hold
    near = SyntheticLeader(runner, start=(5.0, 0.0, -10.0), velocity=(25.0, 0.0, 0.0), sysid=LEADER)
    near.fly(0.5)
    assert runner.flight.set_mode(23).ok
    near.fly(8.0)
    assert runner.flight.mode.holding
    assert any("FOLL_DIST_MAX 50), holding" in t for t in texts(runner))


@pytest.mark.timeout(120)
def test_offset_longer_than_dist_max_is_refused():
    runner = flying(FOLL_OFS_X=80.0, FOLL_OFS_Y=80.0, FOLL_DIST_MAX=100.0)
    SyntheticLeader(runner, start=(5.0, 0.0, -10.0)).fly(0.5)
    result = runner.flight.set_mode(23)
    assert result.outcome == Outcome.DENIED
    assert result.reason == "FOLLOW: offset 113 m is beyond FOLL_DIST_MAX 100 m"


@pytest.mark.timeout(120)
@pytest.mark.parametrize("params, words", [
    (dict(FOLL_SYSID=42), "no position from system 42 (FOLL_SYSID) in the last 3 s"),
    (dict(FOLL_SYSID=1), "FOLL_SYSID 1 is this vehicle's own system id"),
    (dict(FOLL_ENABLE=0), "Set FOLL_ENABLE = 1"),
])
def test_unknown_or_invalid_leader_is_refused(params, words):
    runner = flying(**params)
    SyntheticLeader(runner).fly(0.5)               # system 7 reports; the others never do
    result = runner.flight.set_mode(23)
    assert not result.ok and words in result.reason
    assert runner.flight.mode.mode_number == 4     # still GUIDED, not following
    assert any("refused" in t and words in t for t in texts(runner))


@pytest.mark.timeout(120)
def test_stale_leader_is_unknown_and_first_heard_is_taken_with_sysid_0():
    runner = flying(FOLL_SYSID=0, FOLL_OFS_X=-5.0)
    old = SyntheticLeader(runner, start=(5.0, 0.0, -10.0), sysid=9)
    old.fly(0.2)
    runner.run_for(FOLLOW_TIMEOUT + 0.5)            # system 9 went silent long ago
    result = runner.flight.set_mode(23)
    assert not result.ok and "any other vehicle (FOLL_SYSID 0)" in result.reason
    fresh = SyntheticLeader(runner, start=(5.0, 5.0, -10.0), sysid=12)
    fresh.fly(0.5)
    assert runner.flight.set_mode(23).ok
    assert runner.flight.mode.leader_id == 12
    assert "Follow: following system 12" in texts(runner)


@pytest.mark.timeout(120)
def test_zero_offsets_are_loaded_from_the_present_position_and_cleared_on_exit():
    runner = flying()
    leader = SyntheticLeader(runner, start=(6.0, -8.0, -10.0))
    leader.fly(0.5)
    assert runner.flight.set_mode(23).ok
    assert "N-E-D follow offset loaded" in texts(runner)
    p = runner.flight.nav.position_ned              # the offset is taken in the estimator frame
    lead = runner.flight.mode.tracker.state(runner.traffic.get(LEADER)).position
    ofs = [runner.params.get(n) for n in ("FOLL_OFS_X", "FOLL_OFS_Y", "FOLL_OFS_Z")]
    assert ofs == pytest.approx([p[i] - lead[i] for i in range(3)], abs=0.05)
    assert math.dist(ofs, true_offset(runner, leader)) < 1.5
    before = runner.true_position_ned
    leader.fly(5.0)                                 # the leader hovers: so does the follower
    assert math.dist(before, runner.true_position_ned) < 1.5
    assert runner.flight.set_mode(5).ok
    assert [runner.params.get(n) for n in ("FOLL_OFS_X", "FOLL_OFS_Y", "FOLL_OFS_Z")] == [0.0, 0.0, 0.0]
