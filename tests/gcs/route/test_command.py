"""``gcs route plan|check`` and the trajectory → terrain-frame mission conversion."""

import json
import math

import numpy as np
import pytest

from gcs.cli import main
from gcs.errors import RouteError
from gcs.files import read_mission_file
from gcs.link.codec import mavlink
from gcs.route import RouteSpec, plan_route, smooth_route
from gcs.route.command import flown_profile
from gcs.route.mission import mission_items, route_plan
from sim.geodesy import DEFAULT_HOME, lla_to_ned, ned_to_lla
from sim.terrain import Terrain

pytestmark = pytest.mark.timeout(120)

HOME = (math.degrees(DEFAULT_HOME.lat), math.degrees(DEFAULT_HOME.lon), DEFAULT_HOME.alt)
SEED = 9


def _lat_lon(north, east):
    lat, lon, _ = ned_to_lla(north, east, 0.0, DEFAULT_HOME)
    return f"{math.degrees(float(lat)):.8f},{math.degrees(float(lon)):.8f}"


@pytest.fixture(scope="module")
def terrain():
    return Terrain(seed=SEED)


@pytest.mark.timeout(60)
def test_mission_items_reproduce_the_trajectory_above_terrain(terrain):
    traj = smooth_route(plan_route(terrain, [(300.0, 0.0), (1500.0, 1200.0)], RouteSpec(speed_m_s=23.0)))
    items = mission_items(traj, terrain, HOME, spacing_m=100.0)
    assert items[0].command == mavlink.MAV_CMD_DO_CHANGE_SPEED and items[0].param2 == 23.0
    waypoints, loiter = items[1:-1], items[-1]
    assert {it.frame for it in waypoints} == {mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT}
    assert loiter.command == mavlink.MAV_CMD_NAV_LOITER_UNLIM and loiter.param3 == 80.0
    n, e, _ = lla_to_ned(np.radians([it.x for it in waypoints]), np.radians([it.y for it in waypoints]),
                         HOME[2], DEFAULT_HOME)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(n), np.diff(e)))])
    assert np.all(np.diff(s) <= 100.0 + 1e-6) and s[-1] == pytest.approx(traj.route.length, abs=1e-3)
    absolute = terrain.height(n, e) + np.array([it.z for it in waypoints])
    assert np.allclose(absolute, traj.altitude_at(s), atol=0.01)  # z rounded to cm
    assert [it.seq for it in items] == list(range(len(items)))
    # the loiter is high enough for the terrain of its circle and corridor
    top = terrain.max_height_near(float(n[-1]), float(e[-1]), 80.0 + 50.0)
    assert float(terrain.height(n[-1], e[-1])) + loiter.z >= top + 70.0 - 0.01
    plan = route_plan(traj, terrain, HOME)
    assert plan.vehicle_type == mavlink.MAV_TYPE_FIXED_WING and plan.home == HOME
    with pytest.raises(RouteError, match="spacing_m"):
        mission_items(traj, terrain, HOME, spacing_m=0.0)
    with pytest.raises(RouteError, match="home"):
        mission_items(traj, terrain, (95.0, 0.0, 0.0))
    with pytest.raises(RouteError, match="must be a Trajectory"):
        mission_items(traj.route, terrain, HOME)


@pytest.mark.timeout(60)
def test_route_plan_writes_a_plan_and_check_prints_its_clearance_profile(tmp_path, capsys, terrain):
    out = tmp_path / "route.plan"
    code = main(["route", "plan", "--terrain-seed", str(SEED), "--from", _lat_lon(300, 0), "--via",
                 _lat_lon(1700, 300), "--to", _lat_lon(1200, 1700), "--clearance", "60", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert f"wrote {out}" in captured.out
    doc = json.loads(out.read_text())
    assert doc["mission"]["vehicleType"] == mavlink.MAV_TYPE_FIXED_WING
    items = read_mission_file(out)
    assert items[0].frame == mavlink.MAV_FRAME_GLOBAL and items[0].x == pytest.approx(HOME[0])
    assert {it.frame for it in items[2:]} == {mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT}

    assert main(["route", "check", str(out), "--terrain-seed", str(SEED), "--clearance", "60",
                 "--every", "500"]) == 0
    text = capsys.readouterr().out
    legs = flown_profile(items[1:], terrain, HOME)
    lowest = min(float(leg["clearance"].min()) for leg in legs)
    assert lowest >= 70.0 - 0.05
    assert f"lowest clearance {lowest:.1f} m" in text and "(minimum 60 m: ok)" in text
    assert "distance m altitude m terrain m clearance m" in text
    assert len([line for line in text.splitlines() if "-" in line.split()[0]]) == len(legs)

    # asked for more clearance than planned: exit 1 with the figure
    assert main(["route", "check", str(out), "--terrain-seed", str(SEED), "--clearance", "80"]) == 1
    captured = capsys.readouterr()
    assert "BELOW" in captured.out and f"clearance {lowest:.1f} m below the minimum 80 m" in captured.err


@pytest.mark.timeout(60)
@pytest.mark.parametrize("args, words", [
    (["--ceiling", "150"], "route impossible: terrain"),
    (["--clearance", "-5"], "RouteSpec.clearance_m: must be > 0"),
    (["--max-climb", "9"], "RouteSpec.max_climb_m_s"),
    (["--from", "47.4,north"], "--from: expected 2 comma-separated numbers"),
    (["--home", "47,8"], "--home: expected 3 comma-separated numbers"),
    (["--from", "47.397742,8.645594"], "outside the terrain area"),
    (["--terrain-seed", "-3"], "--terrain-seed: must be >= 0"),
])
def test_bad_route_input_is_one_line_and_exit_2_with_nothing_written(tmp_path, capsys, args, words):
    out = tmp_path / "route.plan"
    base = {"--terrain-seed": str(SEED), "--from": _lat_lon(300, 0), "--to": _lat_lon(1200, 1700),
            "--out": str(out)}
    for key, value in zip(args[::2], args[1::2]):
        base[key] = value
    argv = ["route", "plan"] + [x for kv in base.items() for x in kv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


@pytest.mark.timeout(30)
def test_route_without_action_or_with_a_bad_plan_file_is_bad_input(tmp_path, capsys):
    assert main(["route"]) == 2
    bad = tmp_path / "bad.plan"
    bad.write_text("{not json")
    assert main(["route", "check", str(bad), "--terrain-seed", "1"]) == 2
    err = capsys.readouterr().err
    assert "invalid JSON" in err and "Traceback" not in err
