"""Closed-loop helicopter flights on the simulator (lockstep, seeded, default estimator).

Figures are printed (run with ``-s``) so regressions in precision are visible.
"""

import math

import numpy as np
import pytest

from autopilot.interface import MissionItem
from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.flight.helpers import home_item, horizontal, waypoint

pytestmark = pytest.mark.timeout(120)


def ready_runner(**kwargs) -> Runner:
    config = dict(frame="heli", links=(), lockstep=True, seed=3)
    config.update(kwargs)
    runner = Runner(RunnerConfig(**config))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0), fc.nav.health
    return runner


@pytest.fixture(scope="module")
def hover():
    """Arm, take off to 10 m in GUIDED, then hold LOITER for 30 s in light turbulence."""
    runner = ready_runner(wind="dryden:light")
    fc = runner.flight
    assert fc.set_mode(4).ok
    assert fc.arm().ok
    assert fc.takeoff(10.0).ok
    climbed = runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    takeoff_time = runner.time
    assert fc.set_mode(5).ok
    runner.run_for(5.0)  # settle on the hold point
    target = fc.mode.nav_target()
    truth, est = [], []
    for _ in range(300):
        runner.step(10)
        truth.append(runner.true_position_ned)
        est.append(fc.nav.position_ned)
    return dict(runner=runner, climbed=climbed, takeoff_time=takeoff_time, target=target,
                truth=np.array(truth), est=np.array(est))


def test_takeoff_reaches_ten_metres_in_guided(hover):
    assert hover["climbed"]
    truth = hover["truth"]
    assert abs(-truth[:, 2].mean() - 10.0) < 0.5


def test_loiter_holds_position_in_light_turbulence(hover):
    truth, est, target = hover["truth"], hover["est"], hover["target"]
    # The hold precision: truth about its mean (the GPS drift biases where, not how well).
    dev = np.hypot(truth[:, 0] - truth[:, 0].mean(), truth[:, 1] - truth[:, 1].mean())
    rms = float(np.sqrt(np.mean(dev ** 2)))
    # Against the hold target in the estimator frame (what the controller sees).
    err = np.hypot(est[:, 0] - target[0], est[:, 1] - target[1])
    rms_est = float(np.sqrt(np.mean(err ** 2)))
    offset = float(np.hypot(*(truth[:, :2] - est[:, :2]).mean(axis=0)))
    print(f"\nLOITER 30 s, dryden:light: truth RMS about mean {rms:.3f} m, estimate vs target "
          f"RMS {rms_est:.3f} m, mean estimate offset (GPS drift) {offset:.2f} m, "
          f"height std {truth[:, 2].std():.3f} m")
    assert rms < 0.5
    assert rms_est < 0.5


def test_loiter_altitude_held(hover):
    truth = hover["truth"]
    assert np.max(np.abs(-truth[:, 2] - 10.0)) < 1.0


@pytest.fixture(scope="module")
def mission():
    """Take-off, three waypoints, land, flown in AUTO in light turbulence."""
    runner = ready_runner(wind="dryden:light", seed=4)
    fc = runner.flight
    runner.params.set("LAND_ALT_LOW", 4.0, persist=False)
    home = fc.home
    radii = (1.5, 2.0, 1.5)
    items = [home_item(home), MissionItem(command=22, frame=3, alt=8.0),
             waypoint(home, 25.0, 0.0, 8.0, radius=radii[0]),
             waypoint(home, 25.0, 20.0, 10.0, radius=radii[1]),
             waypoint(home, 0.0, 20.0, 8.0, radius=radii[2]),
             MissionItem(command=21, frame=3, alt=0.0)]
    assert fc.set_mission(items).ok
    assert fc.set_mode(5).ok and fc.arm().ok
    assert fc.set_mode(3).ok
    reached, closest, restart = [], {}, None
    targets = {seq: fc.item_position(items[seq]) for seq in (2, 3, 4)}
    while runner.time < 200.0 and (fc.armed or not fc.landed):
        runner.step(5)
        status = fc.status()
        reached += status.reached
        if restart is None and 2 in reached:
            # a client's MISSION_START while the mission runs (MAVSDK sends one after
            # switching to AUTO) must leave it running, as ArduPilot does
            restart = (fc.mission_start(), fc.executor.current)
        for seq, target in targets.items():
            d = math.dist(fc.nav.position_ned, target)
            closest[seq] = min(closest.get(seq, math.inf), d)
    return dict(runner=runner, reached=reached, closest=closest, radii=radii, status=fc.status(),
                restart=restart)


def test_mission_reaches_every_waypoint_within_its_radius(mission):
    print(f"\nAUTO mission: reached {mission['reached']}, closest approach (m) "
          + ", ".join(f"#{k} {v:.2f}" for k, v in sorted(mission["closest"].items()))
          + f", finished at t={mission['runner'].time:.1f} s")
    assert mission["reached"] == [1, 2, 3, 4, 5]
    outcome, current = mission["restart"]
    assert outcome.ok and current == 3
    for seq, radius in zip((2, 3, 4), mission["radii"]):
        assert mission["closest"][seq] <= radius


def test_mission_lands_and_disarms(mission):
    runner = mission["runner"]
    fc = runner.flight
    assert fc.landed and not fc.armed
    assert mission["status"].mission_finished
    assert horizontal(runner.true_position_ned, (0.0, 20.0)) < 3.0
    assert abs(runner.true_position_ned[2]) < 0.2
    assert any("Disarmed (landed)" in text for _, _, text in fc.messages)


def test_land_mode_lands_and_disarms():
    runner = ready_runner(seed=5)
    fc = runner.flight
    fc.arm()
    assert fc.takeoff(4.0).ok
    runner.run_until(lambda r: not fc.mode.taking_off, timeout=20.0)
    assert fc.land().ok and fc.mode.name == "LAND"
    assert runner.run_until(lambda r: not fc.armed, timeout=30.0)
    assert fc.landed
    assert fc.status().landed_state == 1


def test_rtl_returns_home_and_lands():
    runner = ready_runner(seed=6)
    fc = runner.flight
    runner.params.set("RTL_ALT", 8.0, persist=False)
    runner.params.set("RTL_LOIT_TIME", 1.0, persist=False)
    runner.params.set("LAND_ALT_LOW", 3.0, persist=False)
    fc.arm()
    fc.takeoff(5.0)
    runner.run_until(lambda r: not fc.mode.taking_off, timeout=20.0)
    assert fc.set_position_target(15.0, -10.0, -6.0, None, None, None, None).ok
    runner.run_until(lambda r: fc.mode.nav_target() is not None and
                     math.dist(fc.nav.position_ned, fc.mode.nav_target()) < 1.0, timeout=30.0)
    assert fc.return_to_launch().ok
    assert runner.run_until(lambda r: not fc.armed, timeout=90.0)
    assert horizontal(runner.true_position_ned, (0.0, 0.0)) < 2.0
