"""Formation input checks (pure) and the simulated clock learnt from vehicle time stamps."""

import math

import pytest

from gcs.formation.clock import SimClock
from gcs.formation.formation import follower_target
from gcs.formation.geometry import ned_offset, rotate_offset
from gcs.formation.spec import FormationInputError, FormationSpec, parse_ids, parse_offsets

pytestmark = pytest.mark.timeout(30)


def spec(**kw):
    args = dict(leader=None, leader_sysid=250, followers=(2, 3), offsets=((-5, 0, 0), (0, -5, 0)))
    args.update(kw)
    return FormationSpec(**args)


def test_ids_and_offsets_parse():
    assert parse_ids("2,3") == (2, 3)
    assert parse_ids("2-5, 9") == (2, 3, 4, 5, 9)
    assert parse_offsets("-5,0,0; 0,-5,-2") == ((-5.0, 0.0, 0.0), (0.0, -5.0, -2.0))


@pytest.mark.parametrize("text, words", [("2,x", "'x' is not a system id"), ("5-2", "backwards")])
def test_bad_ids(text, words):
    with pytest.raises(FormationInputError, match=words):
        parse_ids(text, "--followers")


@pytest.mark.parametrize("text, words", [("1,2", "expected x,y,z"), ("1,2,a", "not three numbers"),
                                         ("1,2,nan", "finite"), (" ; ", "no offsets")])
def test_bad_offsets(text, words):
    with pytest.raises(FormationInputError, match=words):
        parse_offsets(text)


@pytest.mark.parametrize("kw, words", [
    (dict(followers=(2, 3, 2), offsets=((1, 0, 0),) * 3), "duplicate follower system id"),
    (dict(leader=2, leader_sysid=2), r"the leader \(2\) is also listed as a follower"),
    (dict(leader_sysid=3), r"virtual leader's id \(3\) is also listed"),
    (dict(offsets=((1, 0, 0),)), "2 followers but 1 offsets"),
    (dict(followers=(2, 255)), "system id 255 outside 1..254"),
    (dict(offsets=((-150, 0, 0), (0, 1, 0))), "FOLL_OFS_X -150 m outside"),
    (dict(frame="body"), "frame 'body'"),
    (dict(dist_max=6.0, offsets=((-5, -5, 0), (1, 0, 0))), "beyond FOLL_DIST_MAX 6 m"),
])
def test_impossible_formations_are_refused_in_one_line(kw, words):
    with pytest.raises(FormationInputError, match=words) as err:
        spec(**kw)
    assert "\n" not in str(err.value)


def test_dist_max_check_per_vehicle_and_the_params_to_set():
    s = spec(frame="relative", yaw_behave=2)
    s.check_dist_max({2: 5.0, 3: 100.0})  # exactly at the limit passes
    with pytest.raises(FormationInputError, match="follower 3: offset 0,-5,0 is 5.0 m"):
        s.check_dist_max({3: 4.0})
    assert s.follow_params(3) == {"FOLL_ENABLE": 1, "FOLL_SYSID": 250, "FOLL_OFS_TYPE": 1,
                                  "FOLL_OFS_X": 0, "FOLL_OFS_Y": -5, "FOLL_OFS_Z": 0,
                                  "FOLL_ALT_TYPE": 0, "FOLL_YAW_BEHAVE": 2}


def test_targets_in_ned_and_relative_frames():
    lat, lon = 47.4, 8.5
    # NED: 10 m north, 5 m below
    t = follower_target(lat, lon, 20.0, 1.0, (10.0, 0.0, 5.0), "ned")
    assert ned_offset(t[0], t[1], lat, lon) == pytest.approx((10.0, 0.0), abs=1e-3)
    assert t[2] == 15.0
    # relative: 10 m behind a leader heading east is 10 m west
    t = follower_target(lat, lon, 20.0, math.pi / 2, (-10.0, 0.0, 0.0), "relative")
    assert ned_offset(t[0], t[1], lat, lon) == pytest.approx((0.0, -10.0), abs=1e-3)
    assert rotate_offset(0.0, 5.0, math.pi) == pytest.approx((0.0, -5.0))


class FakeWall:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_clock_runs_at_a_fixed_speedup_without_samples():
    wall = FakeWall()
    clock = SimClock(speedup=20.0, wall=wall)
    wall.t += 0.5
    assert clock.now() == pytest.approx(10.0)
    assert clock.wall_delay(2.0) == pytest.approx(0.1)


def test_clock_follows_the_least_delayed_samples_and_learns_the_rate():
    wall = FakeWall()
    clock = SimClock(wall=wall)
    sim0 = 30.0  # the vehicle booted 30 simulated s ago; it runs 8x
    delays = [0.004, 0.001, 0.010, 0.002, 0.0]
    for k in range(60):  # 10 Hz of vehicle time stamps, each delayed a little
        sent = 100.0 + k * 0.05
        wall.t = sent + delays[k % len(delays)]
        clock.observe(sim0 + 8.0 * (sent - 100.0))
    assert clock.rate == pytest.approx(8.0, rel=0.01)
    wall.t = 100.0 + 3.0 + 0.025
    truth = sim0 + 8.0 * 3.025
    assert clock.now() == pytest.approx(truth, abs=0.02)  # within the smallest latency × rate
    previous = clock.now()
    clock.observe(truth - 5.0)  # a late duplicate from the past must not move time back
    assert clock.now() >= previous


def test_clock_waits_for_a_stalled_vehicle():
    wall = FakeWall()
    clock = SimClock(speedup=10.0, wall=wall)
    for k in range(20):
        wall.t = 100.0 + 0.01 * k
        clock.observe(50.0 + 0.1 * k)  # 10 Hz of vehicle time at 10x
    wall.t += 2.0  # the vehicle stalls for 20 s of its time
    assert clock.now() == pytest.approx(51.9 + 0.3)  # a few samples ahead, no more
    assert clock.now() == pytest.approx(52.2)
    for k in range(1, 4):  # it resumes: the clock holds until the vehicle has caught up
        wall.t += 0.01
        clock.observe(51.9 + 0.1 * k)
        assert clock.now() == pytest.approx(52.2)
    for k in range(4, 8):  # and then runs with it again
        wall.t += 0.01
        clock.observe(51.9 + 0.1 * k)
        assert clock.now() == pytest.approx(51.9 + 0.1 * k)


def test_clock_restarts_when_the_vehicle_reboots():
    wall = FakeWall()
    clock = SimClock(speedup=1.0, wall=wall)
    clock.observe(500.0)
    wall.t += 1.0
    clock.observe(1.0)
    assert clock.now() == pytest.approx(1.0)
