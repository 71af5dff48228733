"""On-board terrain following: the database, the climb envelope, terrain-frame items in AUTO."""

import math

import numpy as np
import pytest

from autopilot.flight.control.terrain_follow import TerrainFollower, climb_envelope
from autopilot.flight.geo import GeoReference
from autopilot.flight.modes.plane.terrain import TerrainTrack
from autopilot.flight.terrain_data import TerrainData
from autopilot.interface import MissionItem
from autopilot.runner import Runner, RunnerConfig
from sim.errors import SimConfigError
from tests.autopilot.flight.helpers import HOME, home_item

pytestmark = pytest.mark.timeout(120)

TERRAIN_FRAME = 10


@pytest.mark.timeout(10)
def test_climb_envelope_equals_the_brute_force_look_ahead():
    rng = np.random.default_rng(7)
    s = np.cumsum(rng.uniform(1.0, 20.0, 300))
    floor = rng.normal(100.0, 40.0, 300)
    floor[rng.integers(0, 300, 20)] = np.nan  # no data: constrains nothing
    slope = 0.12
    got = climb_envelope(s, floor, slope)
    f = np.where(np.isnan(floor), -np.inf, floor)
    want = np.array([np.max(f[i:] - slope * (s[i:] - s[i])) for i in range(len(s))])
    assert np.allclose(got, want)
    assert np.all(got[np.isfinite(floor)] >= floor[np.isfinite(floor)] - 1e-9)


def _ridge(north, east):
    """A ridge 150 m high across the track, 1200 m north (heights up)."""
    return 150.0 * np.exp(-0.5 * ((np.asarray(north) - 1200.0) / 60.0) ** 2) + 0.0 * np.asarray(east)


@pytest.mark.timeout(10)
def test_follower_climbs_early_enough_for_a_ridge_and_never_asks_below_the_floor():
    agl, climb, speed = 60.0, 3.0, 25.0
    follower = TerrainFollower([(0.0, 0.0, agl), (2000.0, 0.0, agl)], [agl], _ridge, climb_rate=climb,
                               speed=speed, lookahead=2000.0, spacing=5.0)
    s = np.linspace(0.0, 2000.0, 2001)
    demand = np.array([follower.demand(n, 3.0, lead=0.0) for n in s])
    # on the samples exactly; between them the crest may bulge ≤ f''·h²/8 = 0.13 m above
    assert np.all(demand >= _ridge(s, 0.0) + agl - 0.15)
    assert np.all(demand[::5] >= _ridge(s[::5], 0.0) + agl - 1e-9)
    # a plane climbing at `climb` from wherever the demand first rises stays on or above it
    start = int(np.argmax(demand > agl + 1e-6))
    assert s[start] < 1200.0 - 150.0 / (climb / speed) + 100.0  # starts well before the crest
    flown = np.minimum(demand[start] + (s - s[start]) * climb / speed, 1e9)
    crest = s <= 1200.0
    assert np.all(flown[crest][start:] >= demand[crest][start:] - 1e-6)
    # the lead looks further along the path, never lower than the envelope here
    assert follower.demand(600.0, 0.0, lead=75.0) >= follower.demand(600.0, 0.0, lead=0.0)


@pytest.mark.timeout(10)
def test_follower_path_bends_to_the_next_legs_and_refuses_bad_corners():
    flat = lambda n, e: np.zeros_like(np.asarray(n, dtype=float))  # noqa: E731
    f = TerrainFollower([(0.0, 0.0, 100.0), (500.0, 0.0, 150.0), (500.0, 500.0, 80.0)], [50.0, 50.0], flat,
                        climb_rate=3.0, speed=25.0, lookahead=2000.0, spacing=10.0)
    assert f.demand(250.0, 0.0, lead=0.0) == pytest.approx(125.0)
    # near the destination the lead reaches into the next leg (towards 80 m)
    assert f.demand(500.0, 0.0, lead=250.0) == pytest.approx(115.0)
    assert f.along(-50.0, 0.0) == 0.0 and f.along(900.0, 0.0) == 500.0
    with pytest.raises(ValueError, match="two or more"):
        TerrainFollower([(0.0, 0.0, 1.0)], [], flat, 3.0, 25.0, 100.0, 10.0)
    with pytest.raises(ValueError, match="one height per leg"):
        TerrainFollower([(0.0, 0.0, 1.0), (10.0, 0.0, 1.0)], [1.0, 2.0], flat, 3.0, 25.0, 100.0, 10.0)


@pytest.mark.timeout(10)
def test_terrain_database_is_bilinear_and_has_no_data_off_its_grid():
    axis = np.arange(-200.0, 201.0, 50.0)
    nn, ee = np.meshgrid(axis, axis, indexing="ij")
    data = TerrainData(HOME, axis, axis, 500.0 + 0.1 * nn - 0.05 * ee)  # a plane is exact bilinearly
    ref = GeoReference(*HOME)
    lat, lon, _ = ref.to_geodetic(123.0, -77.0, 0.0)
    assert data.height_amsl(lat, lon) == pytest.approx(500.0 + 12.3 + 3.85, abs=1e-6)
    lat, lon, _ = ref.to_geodetic(260.0, 0.0, 0.0)
    assert data.height_amsl(lat, lon) is None
    assert np.isnan(data.height_grid(np.array([0.0, 300.0]), np.array([0.0, 0.0]))[1])
    # a frame 100 m north and 40 m east of the grid's reference
    frame = GeoReference(*ref.to_geodetic(100.0, 40.0, 0.0))
    assert data.offset_of(frame) == pytest.approx((100.0, 40.0), abs=1e-6)
    with pytest.raises(ValueError, match="shape"):
        TerrainData(HOME[:2], axis, axis[:-1], np.zeros((len(axis), len(axis))))
    with pytest.raises(ValueError, match="finite"):
        TerrainData(HOME[:2], axis, axis, np.full((len(axis), len(axis)), np.nan))
    with pytest.raises(ValueError, match="increase"):
        TerrainData(HOME[:2], axis[::-1], axis, np.zeros((len(axis), len(axis))))


def _airborne(**config):
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, airborne=True, seed=2, **config))
    assert runner.flight.arm(force=True).ok
    return runner


def _terrain_item(north, east, agl, command=16, frame=TERRAIN_FRAME):
    lat, lon, _ = GeoReference(*HOME).to_geodetic(north, east, 0.0)
    return MissionItem(command=command, frame=frame, lat_deg=lat, lon_deg=lon, alt=agl)


@pytest.mark.timeout(60)
def test_auto_flies_terrain_frame_items_above_the_onboard_terrain():
    runner = _airborne(terrain=9)
    fc = runner.flight
    home = GeoReference(*HOME)
    items = [home_item(home), _terrain_item(800.0, 0.0, 80.0), _terrain_item(1600.0, 0.0, 90.0),
             _terrain_item(1600.0, 1600.0, 70.0, command=17)]
    assert fc.set_mission(items).ok
    assert runner.run_until(lambda r: r.flight.set_mode(10).ok, 20.0)
    runner.run_for(1.0)
    action = fc.mode._action
    assert isinstance(action, TerrainTrack) and action.follower is not None
    n, e, d = action.destination
    true_ground = float(runner.terrain.height(n - fc.home_ned[0], e - fc.home_ned[1]))
    origin_up = fc.nav.origin.alt_amsl - HOME[2]  # estimator frame vs home's level
    # the target is the terrain at the item plus 80 m (database at 30 m spacing: within a few m)
    assert -d + origin_up == pytest.approx(true_ground + 80.0, abs=3.0)
    # the look-ahead holds the next waypoint and the loiter as corners
    assert len(action.follower.corner_height) == 4
    assert not any("Terrain:" in m[2] for m in runner.messages)


@pytest.mark.timeout(60)
def test_terrain_items_without_data_fly_above_home_with_a_notice():
    runner = _airborne()  # no terrain database
    fc = runner.flight
    home = GeoReference(*HOME)
    assert fc.set_mission([home_item(home), _terrain_item(800.0, 0.0, 80.0)]).ok
    assert runner.run_until(lambda r: r.flight.set_mode(10).ok, 20.0)
    runner.run_for(0.5)
    action = fc.mode._action
    assert not isinstance(action, TerrainTrack)
    assert action.destination[2] == pytest.approx(fc.home_ned[2] - 80.0)
    assert any("Terrain: no terrain data; #1 altitude taken above home" in m[2] for m in runner.messages)


@pytest.mark.timeout(60)
def test_terrain_disabled_or_off_the_grid_falls_back_to_home_relative():
    runner = _airborne(terrain=9)
    fc = runner.flight
    home = GeoReference(*HOME)
    assert fc.set_mission([home_item(home), _terrain_item(5000.0, 0.0, 80.0)]).ok
    assert runner.run_until(lambda r: r.flight.set_mode(10).ok, 20.0)
    runner.run_for(0.5)
    assert not isinstance(fc.mode._action, TerrainTrack)
    assert any("#1 is off the terrain database" in m[2] for m in runner.messages)
    runner.params.set("TERRAIN_ENABLE", 0, persist=False)
    assert fc.set_mission([home_item(home), _terrain_item(800.0, 0.0, 80.0)]).ok
    runner.run_for(0.5)
    assert not isinstance(fc.mode._action, TerrainTrack)
    assert fc.mode._action.destination[2] == pytest.approx(fc.home_ned[2] - 80.0)


@pytest.mark.timeout(30)
def test_spacing_reloads_the_database_and_bad_terrain_seeds_are_refused():
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, airborne=True, terrain=4))
    assert runner.flight.terrain.step_north == pytest.approx(30.0)
    runner.params.set("TERRAIN_SPACING", 50.0, persist=False)
    assert runner.flight.terrain.step_north == pytest.approx(50.0)
    assert math.isfinite(runner.true_height_above_terrain)
    assert math.isnan(Runner(RunnerConfig(frame="plane", links=(), lockstep=True)).true_height_above_terrain)
    for bad in (-1, 2.5, True, "3"):
        with pytest.raises(SimConfigError, match="terrain seed"):
            RunnerConfig(frame="plane", links=(), terrain=bad)


@pytest.mark.timeout(30)
def test_autopilot_cli_refuses_a_bad_terrain_seed_in_one_line(capsys):
    from autopilot.cli import build_parser, main

    with pytest.raises(SystemExit) as info:
        main(["--frame", "plane", "--terrain", "-2"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--terrain: seed must be >= 0" in err and "Traceback" not in err
    assert build_parser().parse_args(["--terrain", "9"]).terrain == 9
