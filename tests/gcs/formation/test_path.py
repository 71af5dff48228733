"""The virtual leader's paths: shapes at constant speed, waypoint files, refusals."""

import json
import math

import numpy as np
import pytest

from gcs.errors import FileFormatError
from gcs.formation.path import PathError, WaypointPath, parse_shape, read_path

pytestmark = pytest.mark.timeout(30)


def speed_at(path, t, dt=1e-3):
    a, b = path.sample(t - dt).position, path.sample(t + dt).position
    return math.dist(a, b) / (2 * dt)


def test_figure8_flies_at_its_speed_after_a_ramp_from_rest():
    path = parse_shape("figure8:speed=3,size=30,alt=12,accel=1")
    assert path.sample(0.0).position == (0.0, 0.0, -12.0)
    assert path.sample(0.0).velocity == (0.0, 0.0, 0.0)
    assert speed_at(path, 1.5) == pytest.approx(1.5, rel=0.02)  # a = 1 m/s² ramp
    for t in np.linspace(4.0, 200.0, 57):
        s = path.sample(t)
        assert math.hypot(*s.velocity[:2]) == pytest.approx(3.0, rel=1e-9)
        assert speed_at(path, t) == pytest.approx(3.0, rel=0.01)  # position moves at that speed
        assert s.position[2] == -12.0
    # the Gerono lemniscate of half-length 30 m: reaches ±30 north, ±15 east, closes
    north = [path.sample(t).position[0] for t in np.arange(3.0, 3.0 + path.length / 3, 0.05)]
    east = [path.sample(t).position[1] for t in np.arange(3.0, 3.0 + path.length / 3, 0.05)]
    assert max(north) == pytest.approx(30.0, abs=0.1) and min(north) == pytest.approx(-30.0, abs=0.1)
    assert max(east) == pytest.approx(15.0, abs=0.1) and min(east) == pytest.approx(-15.0, abs=0.1)
    lap = path.length / 3.0
    assert path.sample(10.0 + lap).position == pytest.approx(path.sample(10.0).position, abs=1e-6)


def test_velocity_is_the_tangent_of_the_position():
    path = parse_shape("circle:radius=20,speed=4")
    for t in (6.0, 17.3, 40.0):
        s = path.sample(t)
        a, b = path.sample(t - 0.01).position, path.sample(t + 0.01).position
        numeric = [(bb - aa) / 0.02 for aa, bb in zip(a, b)]
        assert list(s.velocity) == pytest.approx(numeric, abs=0.01)
        centre = (0.0, 20.0)
        assert math.dist(s.position[:2], centre) == pytest.approx(20.0, abs=0.01)


def test_hover_stays_at_the_origin():
    path = parse_shape("hover:alt=7")
    assert path.sample(100.0).position == (0.0, 0.0, -7.0)
    assert path.sample(100.0).velocity == (0.0, 0.0, 0.0)


def test_waypoints_are_joined_smoothly_and_held_at_the_end(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("# leader path\nt,north,east,up\n0,0,0,10\n10,30,0,10\n20,30,30,15\n")
    path = read_path(str(f))
    assert isinstance(path, WaypointPath) and path.duration == 20.0
    assert path.sample(10.0).position == pytest.approx((30.0, 0.0, -10.0))
    assert path.sample(25.0).position == pytest.approx((30.0, 30.0, -15.0))
    assert path.sample(25.0).velocity == (0.0, 0.0, 0.0)
    # PCHIP: no overshoot between points, velocity continuous through a waypoint
    assert all(path.sample(t).position[0] <= 30.0 + 1e-9 for t in np.linspace(0, 20, 201))
    assert path.sample(9.999).velocity == pytest.approx(path.sample(10.001).velocity, abs=0.01)


def test_json_waypoints_and_json_shape(tmp_path):
    w = tmp_path / "w.json"
    w.write_text(json.dumps({"waypoints": [{"t": 0, "north": 0, "east": 0, "up": 5},
                                           {"t": 5, "north": 10, "east": 0, "up": 5}]}))
    assert read_path(str(w)).sample(5.0).position == pytest.approx((10.0, 0.0, -5.0))
    s = tmp_path / "s.json"
    s.write_text(json.dumps({"shape": "figure8", "speed": 2, "size": 20, "alt": 8}))
    shape = read_path(str(s))
    assert shape.speed == 2.0 and shape.altitude == 8.0


@pytest.mark.parametrize("spec, words", [
    ("figure9", "unknown path shape 'figure9'"),
    ("figure8:speed=fast", "speed='fast' is not a number"),
    ("figure8:colour=red", "bad option 'colour=red'"),
    ("figure8:size=0", "size must be > 0"),
    ("circle:speed=-1", "speed must be >= 0"),
])
def test_bad_shape_specs_are_refused_in_one_line(spec, words):
    with pytest.raises(PathError) as err:
        parse_shape(spec)
    assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("text, words", [
    ("north,east,up\n0,0,0\n", "missing t"),
    ("t,north,east,up\n0,0,0,10\n", "at least two waypoints"),
    ("t,north,east,up\n0,0,0,10\n0,1,1,10\n", "field 't': time 0 does not increase"),
    ("t,north,east,up\n0,0,0,10\n1,x,1,10\n", "line 3, field 'north': 'x' is not a number"),
])
def test_bad_waypoint_files_name_the_line_and_field(tmp_path, text, words):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(FileFormatError) as err:
        read_path(str(f))
    assert words in str(err.value)


def test_bad_json_is_refused(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text('{"waypoints": [{"t": 0, "north": 0, "east": 0}]}')
    with pytest.raises(FileFormatError, match="at least two"):
        read_path(str(f))
    f.write_text('{"waypoints": [{"t": 0, "north": 0, "east": 0, "up": 1}, {"t": 1, "north": 0, "east": 0}]}')
    with pytest.raises(FileFormatError, match=r"waypoints\[1\]\.up"):
        read_path(str(f))
    f.write_text("{not json")
    with pytest.raises(FileFormatError, match="not JSON"):
        read_path(str(f))
