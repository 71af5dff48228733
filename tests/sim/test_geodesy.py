"""Local NED ↔ WGS-84 latitude, longitude and altitude; great-circle helpers."""

import math

import numpy as np
import pytest

from sim.errors import SimConfigError
from sim.geodesy import (
    DEFAULT_HOME, EARTH_MEAN_RADIUS, WGS84_A, WGS84_F, GeodeticPoint, ecef_to_lla, haversine_distance,
    initial_bearing, lla_to_ecef, lla_to_ned, meridian_arc, ned_to_lla,
)

pytestmark = pytest.mark.timeout(60)

HOMES = [DEFAULT_HOME, GeodeticPoint(lat=math.radians(-35.36), lon=math.radians(149.17), alt=584.0),
         GeodeticPoint(lat=math.radians(78.2), lon=math.radians(-179.99), alt=10.0)]


@pytest.mark.parametrize("method", ["curvilinear", "tangent"])
@pytest.mark.parametrize("home", HOMES)
def test_round_trip_within_a_millimetre_at_10_km(method, home):
    rng = np.random.default_rng(1)
    north, east = rng.uniform(-10_000, 10_000, (2, 20, 30))
    down = rng.uniform(-1000, 100, (20, 30))
    lat, lon, alt = ned_to_lla(north, east, down, home, method=method)
    assert lat.shape == (20, 30)
    back = lla_to_ned(lat, lon, alt, home, method=method)
    assert np.max(np.abs(np.array(back) - np.array([north, east, down]))) < 1e-3


def test_ecef_round_trip_and_reference_points():
    assert np.allclose(lla_to_ecef(0.0, 0.0, 0.0), [WGS84_A, 0.0, 0.0])
    assert np.allclose(lla_to_ecef(math.pi / 2, 0.0, 0.0), [0.0, 0.0, WGS84_A * (1 - WGS84_F)], atol=1e-6)
    lat = np.radians([0.0, 30.0, -60.0, 89.9])
    lon = np.radians([10.0, -120.0, 45.0, 0.0])
    alt = np.array([0.0, 1000.0, -50.0, 9000.0])
    back = ecef_to_lla(lla_to_ecef(lat, lon, alt))
    assert np.allclose(back[0], lat, atol=1e-12) and np.allclose(back[1], lon, atol=1e-12)
    assert np.allclose(back[2], alt, atol=1e-6)


def test_meridian_arc_quarter_and_the_curvilinear_north_axis():
    assert meridian_arc(math.pi / 2) == pytest.approx(10_001_965.729, abs=1e-3)
    home = GeodeticPoint(lat=0.7, lon=0.1, alt=0.0)
    lat, lon, alt = ned_to_lla(5000.0, 0.0, -30.0, home)
    assert meridian_arc(lat) - meridian_arc(home.lat) == pytest.approx(5000.0, abs=1e-6)
    assert float(lon) == pytest.approx(home.lon, abs=1e-15)
    assert float(alt) == pytest.approx(30.0, abs=1e-12)


def test_the_two_mappings_agree_nearby_and_tangent_sees_curvature():
    home = HOMES[1]
    lat_c, lon_c, _ = ned_to_lla(700.0, -400.0, 0.0, home, method="curvilinear")
    n, e, _ = lla_to_ned(lat_c, lon_c, home.alt, home, method="tangent")
    assert (float(n), float(e)) == pytest.approx((700.0, -400.0), abs=0.01)
    _, _, alt = ned_to_lla(10_000.0, 0.0, 0.0, home, method="tangent")
    assert float(alt) - home.alt == pytest.approx(10_000.0**2 / (2 * 6.37e6), rel=0.02)


def test_haversine_and_bearing():
    one_degree = haversine_distance(0.0, 0.0, math.radians(1.0), 0.0)
    assert one_degree == pytest.approx(EARTH_MEAN_RADIUS * math.pi / 180, rel=1e-12)
    assert initial_bearing(0.0, 0.0, 0.0, 0.01) == pytest.approx(math.pi / 2)
    assert initial_bearing(0.0, 0.0, 0.01, 0.0) == pytest.approx(0.0)
    assert initial_bearing(0.0, 0.0, -0.01, 0.0) == pytest.approx(math.pi)
    lat, lon, _ = ned_to_lla(np.array([3000.0, 0.0]), np.array([0.0, -3000.0]), 0.0, DEFAULT_HOME)
    d = haversine_distance(DEFAULT_HOME.lat, DEFAULT_HOME.lon, lat, lon)
    assert d == pytest.approx([3000.0, 3000.0], rel=5e-3)  # sphere vs ellipsoid
    b = initial_bearing(DEFAULT_HOME.lat, DEFAULT_HOME.lon, lat, lon)
    assert b == pytest.approx([0.0, 1.5 * math.pi], abs=1e-3)


@pytest.mark.parametrize("make, field_name", [
    (lambda: ned_to_lla(0.0, 0.0, 0.0, DEFAULT_HOME, method="flat"), "method"),
    (lambda: lla_to_ned(0.0, 0.0, 0.0, DEFAULT_HOME, method="ecef"), "method"),
    (lambda: GeodeticPoint(lat=2.0), "lat"),
    (lambda: GeodeticPoint(lon=float("nan")), "lon"),
])
def test_bad_input_names_the_field(make, field_name):
    with pytest.raises(SimConfigError) as err:
        make()
    assert err.value.field == field_name
