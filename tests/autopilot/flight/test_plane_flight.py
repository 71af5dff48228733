"""Closed-loop plane flights on the simulator: AUTO rectangle at 25 m/s, RTL and loiter."""

import math

import numpy as np
import pytest

from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.flight.helpers import home_item, horizontal, waypoint

pytestmark = pytest.mark.timeout(120)

CORNERS = [(600.0, 0.0), (600.0, 400.0), (0.0, 400.0), (0.0, 0.0)]
ALTITUDE = 100.0


def airborne(**kwargs) -> Runner:
    config = dict(frame="plane", links=(), lockstep=True, seed=7, airborne=True)
    config.update(kwargs)
    runner = Runner(RunnerConfig(**config))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0), fc.nav.health
    assert fc.home_set and fc.status().flying
    assert fc.arm().ok
    return runner


@pytest.fixture(scope="module", params=["", "steady:5,270+dryden:light"], ids=["calm", "wind"])
def rectangle(request):
    runner = airborne(wind=request.param)
    fc = runner.flight
    home = fc.home
    items = [home_item(home)] + [waypoint(home, n, e, ALTITUDE) for n, e in CORNERS]
    assert fc.set_mission(items).ok
    assert fc.set_mode(10).ok
    reached, log, closest = [], [], {}
    targets = {seq: fc.item_position(items[seq]) for seq in range(1, 5)}
    while runner.time < 150.0:
        runner.step(10)
        status = fc.status()
        reached += [(seq, runner.time) for seq in status.reached]
        log.append((runner.time, status.alt_rel, -runner.true_position_ned[2], fc.nav.airspeed,
                    fc.mode.name, abs(fc.nav.roll)))
        for seq, target in targets.items():
            closest[seq] = min(closest.get(seq, math.inf), horizontal(fc.nav.position_ned, target))
    return dict(runner=runner, reached=reached, log=log, closest=closest, wind=request.param)


def test_every_waypoint_reached(rectangle):
    assert [seq for seq, _ in rectangle["reached"]] == [1, 2, 3, 4]
    # Reached by distance (within WP_RADIUS, turning early) or by crossing the line past it.
    assert all(d < 60.0 for d in rectangle["closest"].values())


def test_altitude_held_after_turns_settle(rectangle):
    log = rectangle["log"]
    first = rectangle["reached"][0][1]
    # Turns done (bank below 10°) for 3 s: the altitude must be within 5 m.
    flown, true, streak = [], [], 0
    for t, alt_rel, true_h, airspeed, mode, bank in log:
        streak = streak + 1 if bank < math.radians(10.0) else 0
        if t > first and streak >= 30:
            flown.append(alt_rel - ALTITUDE)
            true.append(true_h - ALTITUDE)
    flown, true = np.array(flown), np.array(true)
    # The airborne start has no ground reference: the estimated height carries the GPS
    # altitude error of the moment the origin was set, a constant offset.
    offset = float(np.mean(true - flown))
    airspeeds = np.array([row[3] for row in log if row[0] > first])
    print(f"\nplane AUTO rectangle ({rectangle['wind'] or 'calm'}): altitude error after turns "
          f"max {np.abs(flown).max():.2f} m, RMS {np.sqrt(np.mean(flown ** 2)):.2f} m "
          f"(truth {np.abs(true).max():.2f} m max, estimate offset {offset:+.2f} m); airspeed "
          f"{airspeeds.mean():.1f} ± {airspeeds.std():.1f} m/s; closest approach "
          + ", ".join(f"#{k} {v:.1f} m" for k, v in sorted(rectangle["closest"].items())))
    assert np.abs(flown).max() < 5.0
    assert np.abs(true - offset).max() < 5.0
    assert abs(offset) < 4.0
    assert abs(airspeeds.mean() - 25.0) < 1.5


def test_mission_end_switches_to_rtl_and_loiters_over_home(rectangle):
    runner = rectangle["runner"]
    fc = runner.flight
    assert fc.mode.name == "RTL" and fc.mode.loitering
    assert fc.status().mission_finished
    runner.run_for(30.0)  # a full circle
    radius = fc.params.get("WP_LOITER_RAD")
    dists, alts = [], []
    for _ in range(30):
        runner.step(100)
        dists.append(horizontal(fc.nav.position_ned, fc.home_ned))
        alts.append(fc.status().alt_rel)
    # In the 5 m/s wind case the ground speed swings ±20 % round the circle and L1's
    # radius error grows with it (measured 15–18 m with either estimator); calm: < 15 m.
    limit = 20.0 if rectangle["wind"] else 15.0
    assert max(abs(d - radius) for d in dists) < limit
    assert max(abs(a - fc.params.get("RTL_ALTITUDE")) for a in alts) < 8.0  # circling in wind


def test_rtl_from_anywhere_returns_and_circles_home():
    runner = airborne(seed=8)
    fc = runner.flight
    assert fc.set_mode(12).ok  # LOITER where we are first
    runner.run_for(20.0)
    assert fc.return_to_launch().ok
    runner.run_for(80.0)
    assert fc.mode.loitering
    dists = []
    for _ in range(40):
        runner.step(50)
        dists.append(horizontal(runner.true_position_ned, (0.0, 0.0)))
    radius = fc.params.get("WP_LOITER_RAD")
    print(f"\nplane RTL loiter: distance from home {min(dists):.1f}..{max(dists):.1f} m "
          f"(radius {radius:g} m)")
    assert max(abs(d - radius) for d in dists) < 15.0


def test_guided_reposition_loiters_at_the_target():
    runner = airborne(seed=9)
    fc = runner.flight
    lat, lon, _ = fc.home.to_geodetic(400.0, -300.0, 0.0)
    result = fc.reposition(lat, lon, fc.home.alt_amsl + 120.0, None)
    assert result.ok, result.reason
    assert fc.mode.name == "GUIDED"
    runner.run_for(90.0)
    target = fc.mode.nav_target()
    dist = horizontal(fc.nav.position_ned, target)
    assert abs(dist - fc.params.get("WP_LOITER_RAD")) < 15.0
    assert abs(fc.status().alt_rel - 120.0) < 5.0
