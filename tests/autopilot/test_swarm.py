"""Many vehicles in one process: placement, ids and ports, batched physics, internal routing."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autopilot.cli import main
from autopilot.flight.geo import GeoReference
from autopilot.runner import DEFAULT_HOME, Runner, RunnerConfig
from autopilot.swarm import (Swarm, SwarmConfig, SwarmConfigError, grid_placement, load_placement,
                             vehicle_links)

pytestmark = pytest.mark.timeout(120)


# -- placement -------------------------------------------------------------------------
@pytest.mark.timeout(10)
def test_grid_placement_is_row_major_north_then_east():
    ref = GeoReference(*DEFAULT_HOME)
    places = grid_placement(5, 11, 10.0)
    assert [p.sysid for p in places] == [11, 12, 13, 14, 15]
    ned = [ref.to_ned(p.lat_deg, p.lon_deg, p.alt_amsl) for p in places]
    assert np.allclose(ned, [(0, 0, 0), (0, 10, 0), (0, 20, 0), (10, 0, 0), (10, 10, 0)], atol=1e-6)


@pytest.mark.timeout(10)
def test_placement_files_csv_and_json(tmp_path):
    ref = GeoReference(*DEFAULT_HOME)
    csv_file = tmp_path / "swarm.csv"
    csv_file.write_text("# north/east about home\nsysid,north,east,alt,heading\n3,0,0,,\n4,25,-5,2,90\n")
    a, b = load_placement(csv_file)
    assert (a.sysid, b.sysid) == (3, 4)
    assert ref.to_ned(b.lat_deg, b.lon_deg, b.alt_amsl) == pytest.approx((25.0, -5.0, -2.0), abs=1e-6)
    assert b.heading == pytest.approx(math.pi / 2)
    json_file = tmp_path / "swarm.json"
    json_file.write_text(json.dumps({"vehicles": [{"sysid": 9, "lat": 47.4, "lon": 8.55, "alt": 500},
                                                  {"sysid": 10, "north": 5, "east": 5}]}))
    c, d = load_placement(json_file)
    assert (c.lat_deg, c.lon_deg, c.alt_amsl, d.sysid) == (47.4, 8.55, 500.0, 10)


@pytest.mark.timeout(10)
@pytest.mark.parametrize("name, text, words", [
    ("dup.csv", "sysid,north,east\n1,0,0\n1,10,0\n", "dup.csv line 3: duplicate sysid 1 (also line 2)"),
    ("bad.csv", "sysid,north,east\n1,0,0\n2,ten,0\n", "bad.csv line 3: north 'ten' is not a number"),
    ("frac.csv", "sysid,north,east\n1.5,0,0\n", "frac.csv line 2: sysid '1.5' is not a whole number"),
    ("big.csv", "sysid,north,east\n300,0,0\n", "big.csv line 2: sysid 300 outside 1..255"),
    ("extra.csv", "sysid,north,east\n1,0,0,7\n", "extra.csv line 2: more fields than the header"),
    ("nohead.csv", "1,0,0\n2,5,5\n", "nohead.csv: the first line must be a header with sysid"),
    ("noalt.csv", "sysid,lat,lon\n1,47.4,8.5\n", "noalt.csv line 2: lat,lon rows need alt"),
    ("lat.csv", "sysid,lat,lon,alt\n1,95,8.5,400\n", "lat.csv line 2: latitude 95 outside -89..89"),
    ("close.csv", "sysid,north,east\n1,0,0\n2,0.3,0.4\n", "system ids 1 and 2 are placed 0.5 m apart"),
    ("empty.csv", "sysid,north,east\n", "empty.csv: no vehicles"),
    ("pos.json", '[{"sysid": 1, "north": 0}]', "pos.json entry 1: need sysid with north,east or lat,lon,alt"),
    ("list.json", '{"sysid": 1}', "list.json: expected a list of vehicles"),
    ("broken.json", '[{"sysid": 1,', "broken.json: not JSON"),
    ("swarm.txt", "sysid,north,east\n", "swarm.txt: use a .csv or .json file"),
])
def test_bad_placement_files_are_refused_naming_the_line(tmp_path, name, text, words):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(SwarmConfigError) as err:
        load_placement(path)
    assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.timeout(10)
def test_system_ids_must_fit_and_be_unique():
    with pytest.raises(SwarmConfigError, match=r"system ids 250\.\.259 do not fit 1\.\.255"):
        SwarmConfig(count=10, sysid_base=250)
    with pytest.raises(SwarmConfigError, match="--count must be 1..255"):
        SwarmConfig(count=0)
    dup = grid_placement(2, 5, 10.0) + grid_placement(1, 6, 10.0)   # ids 5, 6 and 6 again
    with pytest.raises(SwarmConfigError, match="duplicate system id 6"):
        SwarmConfig(placement=dup)
    with pytest.raises(SwarmConfigError, match=r"put \{sysid\} in the name"):
        SwarmConfig(count=3, params_template="vehicle.param")


# -- ports -----------------------------------------------------------------------------------
@pytest.mark.timeout(10)
def test_listening_ports_are_offset_per_vehicle_and_destinations_shared():
    links = vehicle_links(["udpin:127.0.0.1:14560", "udpout:127.0.0.1:14550", "tcpin:0.0.0.0:5760"], 3)
    assert links[2] == ["udpin:127.0.0.1:14562", "udpout:127.0.0.1:14550", "tcpin:0.0.0.0:5762"]
    assert vehicle_links(["/dev/ttyUSB0,57600"], 1) == [["/dev/ttyUSB0,57600"]]


@pytest.mark.timeout(10)
@pytest.mark.parametrize("links, words", [
    (["/dev/ttyUSB0"], "cannot be shared by 3 vehicles; use --shared-port"),
    (["udpin:127.0.0.1:65534"], "ports 65534..65536 go beyond 65535"),
    (["udpin:127.0.0.1:14560", "udpin:127.0.0.1:14561"], "port 14561 would be used by vehicles 2 and 1"),
    (["udpin:127.0.0.1:0"], "port 0 cannot be offset per vehicle"),
])
def test_bad_port_layouts_are_refused(links, words):
    with pytest.raises(SwarmConfigError, match=words.replace("(", r"\(").replace(".", r"\.")):
        vehicle_links(links, 3)


# -- running ---------------------------------------------------------------------------------
def _hovering(swarm_or_runners, step):
    step(3.0)
    for r in swarm_or_runners:
        assert r.flight.arm().ok and r.flight.takeoff(8.0).ok
    step(10.0)


@pytest.mark.timeout(120)
def test_batched_physics_flies_exactly_as_separate_runners():
    """Same seeds, calm air: a swarm vehicle's trajectory is the single runner's, bit for bit."""
    swarm = Swarm(SwarmConfig(count=3, links=(), lockstep=True, seed=4))
    single = [Runner(RunnerConfig(frame="heli", sysid=r.config.sysid, home=r.config.home, links=(),
                                  lockstep=True, seed=r.config.seed, estimator="complementary",
                                  control_rate=50.0)) for r in swarm.runners]

    def step_single(seconds):
        for r in single:
            r.run_for(seconds)

    _hovering(swarm.runners, swarm.run_for)
    _hovering(single, step_single)
    for a, b in zip(swarm.runners, single):
        assert a.time == b.time
        np.testing.assert_array_equal(a.vehicle.state, b.vehicle.state)
    assert all(-r.true_position_ned[2] > 7.0 for r in swarm.runners)
    swarm.close()


@pytest.mark.timeout(120)
def test_each_vehicle_hears_the_others_inside_the_process():
    swarm = Swarm(SwarmConfig(count=4, sysid_base=21, links=(), lockstep=True, grid_spacing=15.0))
    swarm.run_for(2.0)
    assert swarm.sysids == [21, 22, 23, 24]
    assert sorted(swarm.traffic.sysids()) == [21, 22, 23, 24]
    feed = swarm.runner(22).flight.traffic
    assert feed.get(22) is None                          # never itself
    ref = GeoReference(*swarm.runner(22).config.home)
    other = feed.get(24)
    # 2 × 2 grid: 22 at (0, 15), 24 at (15, 15) about 21's home
    assert ref.to_ned(other.lat_deg, other.lon_deg, other.alt_amsl)[:2] == pytest.approx((15.0, 0.0), abs=2.0)
    assert 2.0 - other.time < 0.15                        # 10 Hz: the newest is at most 0.1 s old
    assert swarm.runner(21).endpoint.telemetry.interval(33) == pytest.approx(0.1)
    swarm.close()


@pytest.mark.timeout(120)
def test_follow_another_swarm_member_without_a_ground_station():
    swarm = Swarm(SwarmConfig(count=2, links=(), lockstep=True, grid_spacing=10.0, seed=8))
    _hovering(swarm.runners, swarm.run_for)
    leader, follower = swarm.runners
    for name, value in dict(FOLL_ENABLE=1, FOLL_SYSID=1, FOLL_OFS_X=-5.0, FOLL_OFS_Y=5.0,
                            FOLL_POS_P=0.3).items():
        follower.params.set(name, value)
    assert follower.flight.set_mode(23).ok
    assert leader.flight.set_position_target(30.0, 20.0, -10.0, None, None, None, None).ok
    swarm.run_for(35.0)
    p = swarm.true_positions_ned()
    err = math.dist(p[1, :2] - p[0, :2], (-5.0, 5.0))
    print(f"\nswarm follow: horizontal offset error {err:.2f} m")
    assert err < 1.5
    swarm.close()


# -- the command line (in process: arguments refused before anything starts) ------------------
@pytest.mark.timeout(30)
@pytest.mark.parametrize("argv, words", [
    (["--count", "4", "--sysid-base", "253"], "system ids 253..256 do not fit 1..255"),
    (["--count", "300"], "vehicle count must be 1..255"),
    (["--count", "3", "--params", "one.param"], "put {sysid} in the name"),
    (["--count", "2", "--mavlink", "/dev/ttyS0"], "cannot be shared by 2 vehicles"),
    (["--count", "2", "--signing-key", "k.key"], "--signing-key is for one vehicle"),
])
def test_cli_refuses_bad_swarm_arguments_with_an_error_line(capsys, argv, words):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: usage, then the error line
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    last = err.splitlines()[-1]
    assert last.startswith("autopilot: error: ") and words in last and "Traceback" not in err


@pytest.mark.timeout(30)
def test_cli_refuses_a_placement_with_duplicate_sysids(tmp_path, capsys):
    path = tmp_path / "p.csv"
    path.write_text("sysid,north,east\n4,0,0\n4,9,9\n")
    assert main(["--placement", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"autopilot: error: placement {path} line 3: duplicate sysid 4 (also line 2)"
