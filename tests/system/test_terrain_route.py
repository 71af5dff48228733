"""The terrain route end to end: plan and smooth over seeded terrain, write a ``.plan``, fly it.

* In process (lockstep :class:`~autopilot.runner.Runner`, the code the ``autopilot``
  process runs): the plane flies the planned terrain-frame mission in AUTO over a
  240 m hill, with its on-board terrain database from the same seed, and the true
  height above the terrain below it (simulator truth) never drops under the minimum.
* Across processes: ``gcs route plan`` writes the ``.plan``, the gcs library uploads it
  to a real ``autopilot --terrain`` process over UDP, which accepts it and flies AUTO.
"""

import math

import numpy as np
import pytest

from autopilot.interface import MissionItem as VehicleItem
from autopilot.runner import Runner, RunnerConfig
from gcs.api import connect
from gcs.cli import main as gcs_main
from gcs.files import read_mission_file
from gcs.files.plan import write_plan
from gcs.route import RouteSpec, clearance, plan_route, smooth_route
from gcs.route.mission import route_plan
from sim.geodesy import DEFAULT_HOME as HOME_POINT, lla_to_ned, ned_to_lla
from sim.terrain import Terrain
from tests.system.harness import HOME

pytestmark = pytest.mark.timeout(120)

SEED = 9                      # a 240 m hill on the way, flat at the start
POINTS = [(300.0, 0.0), (1700.0, 300.0), (1200.0, 1700.0)]
SPEC = RouteSpec(clearance_m=60.0, margin_m=10.0)
LOITER_TIME = 20.0            # s flown around the goal after the last waypoint


def _lat_lon(north, east):
    lat, lon, _ = ned_to_lla(north, east, 0.0, HOME_POINT)
    return f"{math.degrees(float(lat)):.8f},{math.degrees(float(lon)):.8f}"


def _vehicle_items(items):
    return [VehicleItem(command=it.command, frame=it.frame, param1=it.param1, param2=it.param2,
                        param3=it.param3, param4=it.param4, lat_deg=it.x, lon_deg=it.y, alt=it.z)
            for it in items]


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    terrain = Terrain(seed=SEED)
    trajectory = smooth_route(plan_route(terrain, POINTS, SPEC))
    path = tmp_path_factory.mktemp("route") / "route.plan"
    write_plan(path, route_plan(trajectory, terrain, HOME))
    return terrain, trajectory, path


@pytest.mark.timeout(120)
def test_plane_flies_the_terrain_route_in_auto_above_the_minimum_clearance(planned):
    terrain, trajectory, path = planned
    items = read_mission_file(path)                     # home + speed + waypoints + loiter
    assert {it.frame for it in items[2:]} == {10}       # MAV_FRAME_GLOBAL_TERRAIN_ALT
    assert float(np.min(clearance(trajectory, terrain))) >= SPEC.floor_m - 1e-6
    assert terrain.max_height(-50.0, 350.0, -60.0, 60.0) < 100.0 - SPEC.clearance_m  # the start is clear

    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, airborne=True, seed=SEED,
                                 terrain=SEED))
    fc = runner.flight
    assert fc.arm(force=True).ok
    assert fc.set_mission(_vehicle_items(items)).ok
    assert runner.run_until(lambda r: r.flight.set_mode(10).ok, 20.0), runner.messages[-3:]
    last = len(items) - 1
    rows, loitering_since = [], None
    deadline = runner.time + trajectory.duration + 120.0
    while runner.time < deadline:
        runner.step(5)
        n, e, d = runner.true_position_ned
        rows.append((runner.time, n, e, -d, runner.true_height_above_terrain, fc.executor.current))
        assert fc.mode.mode_number == 10, runner.messages[-5:]
        if fc.executor.current == last and loitering_since is None:
            loitering_since = runner.time
        if loitering_since is not None and runner.time - loitering_since >= LOITER_TIME:
            break
    assert loitering_since is not None, f"the route was not finished: at item {fc.executor.current}/{last}"
    rows = np.array(rows)
    t, north, east, altitude, agl, item = rows.T
    worst = int(np.argmin(agl))
    assert agl[worst] >= SPEC.clearance_m, (
        f"clearance {agl[worst]:.1f} m at t={t[worst]:.1f} s, item {int(item[worst])}, "
        f"north {north[worst]:.0f} east {east[worst]:.0f}")
    # it followed the terrain: up and over the hill, not at one height
    hill = terrain.max_height(900.0, 1700.0, 300.0, 1500.0)
    assert hill > 200.0 and altitude.max() > hill + SPEC.clearance_m
    # the same items flown as heights above home would have gone into the hill
    waypoints = items[2:-1]
    n, e, _ = lla_to_ned(np.radians([it.x for it in waypoints]), np.radians([it.y for it in waypoints]),
                         HOME[2], HOME_POINT)
    assert np.min(np.array([it.z for it in waypoints]) - terrain.height(n, e)) < 0.0


@pytest.mark.timeout(120)
def test_planned_plan_is_uploaded_to_the_autopilot_process_and_auto_starts(start_autopilot, udp_port, tmp_path,
                                                                          capsys):
    out = tmp_path / "route.plan"
    code = gcs_main(["route", "plan", "--terrain-seed", str(SEED), "--from", _lat_lon(*POINTS[0]),
                     "--via", _lat_lon(*POINTS[1]), "--to", _lat_lon(*POINTS[2]), "--clearance", "60",
                     "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert gcs_main(["route", "check", str(out), "--terrain-seed", str(SEED), "--clearance", "60"]) == 0
    assert "lowest clearance" in capsys.readouterr().out
    items = read_mission_file(out)

    ap = start_autopilot("plane", client_ports=[udp_port], args=["--airborne", "--terrain", str(SEED)])
    gs = connect(f"udpin:127.0.0.1:{udp_port}")
    try:
        v = gs.vehicle(1, timeout=15)
        assert v.mission.upload(items) == len(items)
        ap.monitor.wait_text(r"mission of \d+ items received")
        v.arm(force=True)
        v.set_mode("AUTO")
        # past the first terrain waypoint, still in AUTO, climbing towards the route's height
        state = v.wait_for(lambda s: (s.mission_current or 0) >= 4, 60, "mission item 4")
        assert state.mode == "AUTO"
        ap.monitor.wait_text(r"Reached command #2")
    finally:
        gs.close()
    assert not [text for text in ap.monitor.statustexts() if "Terrain:" in text]  # data on board
