"""Plane from the runway: AUTO take-off, waypoints, NAV_LAND (flare, roll-out, disarm); TAKEOFF mode.

The flight code and the simulator are flown together in lockstep from the
plane at rest on its gear. Ground contact, lift-off and touch-down are judged
from the true state (the gear points of the physics), not from the estimate.
The flare path's geometry and TECS's landing time constant are checked as pure
functions at the end.
"""

import math

import numpy as np
import pytest

from autopilot.flight.control.tecs import TECS_PARAMS, Tecs
from autopilot.flight.estimator.base import Health, NavState
from autopilot.flight.modes.plane.behaviours import flare_path, natural_flare_distance
from autopilot.flight.vecmath import dcm_from_quat
from autopilot.interface import MissionItem, Outcome
from autopilot.params import ParamStore
from autopilot.runner import Runner, RunnerConfig
from sim.fixedwing import FixedWingParams
from sim.rigid_body import PD, QW, QZ
from sim.rotations import quat_to_dcm, quat_to_euler

from tests.autopilot.flight.helpers import home_item, horizontal, waypoint

pytestmark = pytest.mark.timeout(120)

TAKEOFF_ALT = 30.0
# Runway north from home; a rectangle that brings the plane back onto a 600 m final.
LEGS = [(500.0, 0.0), (500.0, -300.0), (-600.0, -300.0), (-600.0, 0.0)]
LAND_POINT = (0.0, 0.0)
NAV_TAKEOFF, NAV_LAND, DO_LAND_START = 22, 21, 189
_GEAR = FixedWingParams()


def gear_heights(state) -> list[float]:
    """Height of each wheel's contact point above the ground (m; negative: pressed in)."""
    rot = quat_to_dcm(np.ascontiguousarray(state[QW:QZ + 1]))
    points = [(_GEAR.nose_gear_x, 0.0), (_GEAR.main_gear_x, _GEAR.main_gear_y),
              (_GEAR.main_gear_x, -_GEAR.main_gear_y)]
    return [-(state[PD] + rot[2, 0] * bx + rot[2, 1] * by + rot[2, 2] * _GEAR.gear_z) - _GEAR.ground_altitude
            for bx, by in points]


def on_runway(**kwargs) -> Runner:
    config = dict(frame="plane", links=(), lockstep=True, seed=11)
    config.update(kwargs)
    runner = Runner(RunnerConfig(**config))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=20.0), fc.nav.health
    assert fc.landed and not fc.armed
    return runner


def fly(runner: Runner, seconds: float, stop=lambda r: False) -> list[dict]:
    """Step ``runner`` recording the true state each control period until ``stop`` or time out."""
    fc = runner.flight
    log = []
    end = runner.time + seconds
    while runner.time < end and not stop(runner):
        runner.step()
        x = runner.vehicle.state
        roll, pitch, yaw = quat_to_euler(np.ascontiguousarray(x[QW:QZ + 1]))
        log.append(dict(t=runner.time, pos=runner.true_position_ned, vel=runner.true_velocity_ned,
                        yaw=yaw, roll=roll, est_yaw=fc.nav.yaw, contact=min(gear_heights(x)) <= 0.0,
                        reached=fc.status().reached if runner._ticks % 10 == 0 else (),
                        armed=fc.armed))
    return log


def ground_roll(log) -> tuple[list[dict], dict]:
    """The take-off run (records while on the wheels) and the lift-off record (clear for 1 s)."""
    for i, row in enumerate(log):
        if not row["contact"] and all(not r["contact"] for r in log[i:i + 100]):
            return log[:i], row
    raise AssertionError("never lifted off")


def runway_errors(roll_log) -> tuple[float, float, float]:
    """Largest heading error (true, and estimated against the estimate at the start; deg)
    and offset from the line along the start heading (m) while rolling faster than 1 m/s."""
    start = roll_log[0]
    yaw0, est0, p0 = start["yaw"], start["est_yaw"], start["pos"]
    moving = [row for row in roll_log if math.hypot(*row["vel"][:2]) > 1.0]
    wrap = lambda a: math.degrees(math.atan2(math.sin(a), math.cos(a)))  # noqa: E731
    heading = max(abs(wrap(row["yaw"] - yaw0)) for row in moving)
    tracked = max(abs(wrap(row["est_yaw"] - est0)) for row in moving)
    c, s = math.cos(yaw0), math.sin(yaw0)
    offset = max(abs(-(row["pos"][0] - p0[0]) * s + (row["pos"][1] - p0[1]) * c) for row in roll_log)
    return heading, tracked, offset


def touchdown(log, after: float) -> dict:
    """The first wheel contact after ``after`` (s)."""
    return next(row for row in log if row["t"] > after and row["contact"])


@pytest.fixture(scope="module", params=["", "steady:4,270+dryden:light"], ids=["calm", "crosswind"])
def mission_flight(request):
    runner = on_runway(wind=request.param)
    fc = runner.flight
    home = fc.home
    items = ([home_item(home), waypoint(home, 0.0, 0.0, TAKEOFF_ALT, command=NAV_TAKEOFF, param1=10.0)]
             + [waypoint(home, n, e, TAKEOFF_ALT) for n, e in LEGS]
             + [waypoint(home, *LAND_POINT, 0.0, command=NAV_LAND)])
    assert fc.set_mission(items).ok
    assert fc.arm().ok
    assert fc.set_mode(10).ok
    log = fly(runner, 260.0, stop=lambda r: not r.flight.armed)
    # Waypoints are placed about home, which is the truth origin (to the GPS error).
    closest = {seq: min(horizontal(row["pos"], ne) for row in log) for seq, ne in enumerate(LEGS, start=2)}
    reached = [seq for row in log for seq in row["reached"]] + list(fc.status().reached)
    return dict(runner=runner, log=log, items=items, closest=closest, reached=reached,
                wind=request.param or "calm")


def test_ground_roll_holds_the_runway_heading(mission_flight):
    roll_log, liftoff = ground_roll(mission_flight["log"])
    heading_error, tracked, drift = runway_errors(roll_log)
    print(f"\n{mission_flight['wind']}: ground roll heading error max {heading_error:.1f} deg "
          f"(estimated {tracked:.1f} deg), off the line {drift:.1f} m; lift-off after "
          f"{liftoff['pos'][0]:.0f} m at t={liftoff['t']:.1f} s, groundspeed "
          f"{math.hypot(*liftoff['vel'][:2]):.1f} m/s")
    calm = mission_flight["wind"] == "calm"
    # Crosswind: the gusts yaw the plane before the wheels' side force and the rudder
    # catch it (and it weathervanes a little while parked, before the roll starts).
    assert heading_error < (2.0 if calm else 10.0)
    assert drift < (1.0 if calm else 3.0)
    assert 30.0 < liftoff["pos"][0] < 250.0


def test_climbs_to_the_takeoff_altitude_then_flies_every_waypoint(mission_flight):
    reached = mission_flight["reached"]
    assert reached == list(range(1, len(mission_flight["items"])))  # take-off, legs, landing
    log = mission_flight["log"]
    assert max(-row["pos"][2] for row in log) > TAKEOFF_ALT - 2.0
    closest = mission_flight["closest"]
    print(f"\n{mission_flight['wind']}: closest approach " +
          ", ".join(f"#{k} {v:.1f} m" for k, v in sorted(closest.items())))
    assert all(d < 60.0 for d in closest.values())


def test_lands_near_the_land_point_gently_and_disarms(mission_flight):
    runner, log = mission_flight["runner"], mission_flight["log"]
    fc = runner.flight
    _, liftoff = ground_roll(log)
    touch = touchdown(log, liftoff["t"] + 10.0)
    stop = log[-1]
    error = horizontal(touch["pos"], LAND_POINT)
    sink = touch["vel"][2]
    print(f"\n{mission_flight['wind']}: touch-down {touch['pos'][0]:+.1f} m along, "
          f"{touch['pos'][1]:+.1f} m across the land point ({error:.1f} m) at t={touch['t']:.1f} s, "
          f"sink {sink:.2f} m/s, groundspeed {math.hypot(*touch['vel'][:2]):.1f} m/s, bank "
          f"{math.degrees(touch['roll']):+.1f} deg; stopped {stop['pos'][0]:.0f} m along, "
          f"{stop['pos'][1]:+.1f} m across, disarmed at t={stop['t']:.1f} s")
    # The flare-aware glide slope puts the wheels down near the land point.
    assert -20.0 < touch["pos"][0] < 60.0 and abs(touch["pos"][1]) < 5.0
    assert 0.0 < sink < 1.0
    assert abs(math.degrees(touch["roll"])) < 5.0
    # Roll-out steered along the runway, then the land detector disarmed.
    rollout = [row for row in log if row["t"] >= touch["t"]]
    assert max(abs(row["pos"][1]) for row in rollout) < 5.0
    assert not fc.armed and fc.landed
    assert fc.status().mission_finished
    assert any("Disarmed (landed)" in text for _, _, text in fc.messages)


def test_takeoff_mode_from_rest_climbs_and_loiters():
    runner = on_runway(seed=12, heading=math.radians(60.0))
    fc = runner.flight
    fc.params.set("TKOFF_ALT", 40.0, persist=False)
    assert fc.arm().ok
    assert fc.set_mode(13).ok
    log = fly(runner, 70.0)
    roll_log, liftoff = ground_roll(log)
    heading_error, tracked, drift = runway_errors(roll_log)
    print(f"\nTAKEOFF mode: ground roll heading error max {heading_error:.1f} deg (estimated "
          f"{tracked:.1f} deg), off the line {drift:.1f} m; lift-off after "
          f"{math.hypot(*liftoff['pos'][:2]):.0f} m; height at the end {-log[-1]['pos'][2]:.1f} m")
    # The steering holds the ground course; the estimated heading drifts while the plane
    # accelerates (the estimator's tilt error under acceleration leaks into the compass
    # heading off north), so it is reported, not judged.
    assert heading_error < 2.0
    assert drift < 2.0
    assert fc.mode.name == "TAKEOFF" and not fc.mode.taking_off  # levelled off: loitering
    heights = [-row["pos"][2] for row in log[-2000:]]
    assert min(heights) > 40.0 - 6.0 and max(heights) < 40.0 + 6.0


def _airborne_with(items_after_home) -> Runner:
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=13, airborne=True))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    assert fc.arm().ok
    home = fc.home
    assert fc.set_mission([home_item(home)] + [f(home) for f in items_after_home]).ok
    return runner


def test_gcs_land_without_a_landing_sequence_is_refused():
    runner = _airborne_with([lambda h: waypoint(h, 500.0, 0.0, 100.0)])
    fc = runner.flight
    result = fc.land()
    assert result.outcome == Outcome.DENIED
    assert "landing sequence" in result.reason


def test_gcs_land_jumps_to_do_land_start_and_approaches_from_here():
    runner = _airborne_with([
        lambda h: waypoint(h, 800.0, 0.0, 100.0),
        lambda h: waypoint(h, 800.0, 800.0, 100.0),
        lambda h: MissionItem(command=DO_LAND_START, frame=0),
        lambda h: waypoint(h, -400.0, 0.0, 30.0),
        lambda h: waypoint(h, 0.0, 0.0, 0.0, command=NAV_LAND),
    ])
    fc = runner.flight
    assert fc.set_mode(10).ok
    runner.run_for(5.0)
    assert fc.executor.current == 1
    result = fc.land()
    assert result.ok, result.reason
    assert fc.mode.name == "AUTO"
    assert fc.executor.current == 4  # the approach waypoint after DO_LAND_START


# -- the landing's pure parts ----------------------------------------------------

@pytest.mark.timeout(10)
@pytest.mark.parametrize("distance", [30.0, 83.0, 110.0])
def test_flare_path_meets_the_ground_at_the_aim_at_the_landing_sink(distance):
    speed, sink = 20.0, 0.5
    path = flare_path(3.0, distance, speed, sink)
    xs = np.linspace(0.0, distance, 200)
    heights = [path.height(x) for x in xs]
    sinks = [path.gradient(x) * speed for x in xs]
    assert heights[0] == pytest.approx(3.0)
    assert heights[-1] == pytest.approx(0.0, abs=1e-9)
    assert sinks[-1] == pytest.approx(sink)
    # a round-out: always descending, ever more gently (steeper the shorter the distance)
    assert np.all(np.diff(heights) < 0.0) and np.all(np.diff(sinks) <= 1e-12)
    assert sinks[0] > (3.0 / distance) * speed


@pytest.mark.timeout(10)
def test_natural_flare_distance_enters_at_the_approach_sink():
    distance = natural_flare_distance(3.0, 20.0, 1.0, 0.5)
    assert distance == pytest.approx(3.0 * 20.0 * math.log(2.0) / 0.5)
    path = flare_path(3.0, distance, 20.0, 0.5)
    assert path.gradient(0.0) * 20.0 == pytest.approx(1.0)


@pytest.mark.timeout(10)
def test_flare_path_too_far_for_a_round_out_is_the_straight_landing_sink():
    path = flare_path(3.0, 500.0, 20.0, 0.5)  # LAND_SINK all the way is down after 120 m
    assert path.gradient(0.0) * 20.0 == pytest.approx(0.5)
    assert path.height(120.0) == pytest.approx(0.0)


def _level_flight(pitch: float = 0.05, speed: float = 20.0, height: float = 30.0) -> NavState:
    q = (math.cos(pitch / 2.0), 0.0, math.sin(pitch / 2.0), 0.0)
    return NavState(time=0.0, position_ned=(0.0, 0.0, -height), velocity_ned=(speed, 0.0, 0.0),
                    quaternion=q, roll=0.0, pitch=pitch, yaw=0.0, rates=(0.0, 0.0, 0.0),
                    accel_ned=(0.0, 0.0, 0.0), dcm=dcm_from_quat(q), airspeed=speed, origin=None,
                    health=Health(True, True))


@pytest.mark.timeout(10)
def test_tecs_landing_time_constant_engages_without_a_step_and_tightens_the_height_loop():
    store = ParamStore([TECS_PARAMS])
    assert store.get("TECS_LAND_TCONST") < store.get("TECS_TIME_CONST")
    nav = _level_flight()
    tecs = Tecs(store)
    tecs.reset(nav, throttle=0.5)
    cruise = tecs.update(nav, 30.0, 20.0, 0.01, spdweight=0.0)
    landing = tecs.update(nav, 30.0, 20.0, 0.01, spdweight=0.0, landing=True)
    assert landing.pitch == pytest.approx(cruise.pitch, abs=1e-4)  # bumpless hand-over
    # A metre high: the landing loop asks for more nose-down than the cruise one.
    low = _level_flight(height=31.0)
    pitches = {}
    for flag in (False, True):
        t = Tecs(store)
        t.reset(low, throttle=0.5)
        for _ in range(30):
            out = t.update(low, 30.0, 20.0, 0.01, spdweight=0.0, landing=flag)
        pitches[flag] = out.pitch
    assert pitches[True] < pitches[False] < 0.05
