"""The terrain route's planner and RBF smoother on seeded terrains (real scipy, real trim)."""

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator

from gcs.errors import GcsError, RouteError
from gcs.route import RouteSpec, clearance, plan_route, smooth_route
from gcs.route.performance import check_rates, climb_limits
from sim.fixedwing import trim_level
from sim.terrain import Terrain, TerrainConfig

pytestmark = pytest.mark.timeout(120)

SEEDS = (0, 1, 2, 3, 5, 8)
POINTS = [(-1500.0, -1500.0), (1500.0, 1200.0)]


@pytest.fixture(scope="module")
def terrains():
    return {seed: Terrain(seed=seed) for seed in SEEDS}


def _line_clearance(route, terrain, step=1.0):
    """Lowest height above the corridor's terrain of the straight lines between waypoints."""
    worst = np.inf
    c = route.spec.corridor_m
    for i in range(len(route.north) - 1):
        a = np.array([route.north[i], route.east[i]])
        b = np.array([route.north[i + 1], route.east[i + 1]])
        length = np.hypot(*(b - a))
        f = np.linspace(0.0, 1.0, int(length / step) + 2)
        direction = (b - a) / length
        normal = np.array([-direction[1], direction[0]])
        h = route.altitude[i] + f * (route.altitude[i + 1] - route.altitude[i])
        for offset in np.linspace(-c, c, 11):
            p = a[None, :] + f[:, None] * (b - a)[None, :] + offset * normal[None, :]
            worst = min(worst, float(np.min(h - terrain.height(p[:, 0], p[:, 1]))))
    return worst


@pytest.mark.timeout(60)
@pytest.mark.parametrize("seed", SEEDS)
def test_planned_lines_and_smoothed_profile_keep_the_clearance(terrains, seed):
    terrain = terrains[seed]
    spec = RouteSpec(clearance_m=60.0, margin_m=10.0)
    route = plan_route(terrain, POINTS, spec)
    # straight lines between waypoints, checked every metre across the corridor
    assert _line_clearance(route, terrain) >= spec.floor_m - 1e-6
    traj = smooth_route(route)
    # the smoothed profile against the corridor floor on the dense grid ...
    assert np.all(traj.altitude >= traj.floor - 1e-5)
    # ... and against the terrain right below, on a grid ten times denser than the samples
    fine = np.linspace(0.0, route.length, 10 * len(traj.distance))
    n, e = route.position(fine)
    below = traj.altitude_at(fine) - terrain.height(n, e)
    assert below.min() >= spec.floor_m - 1e-3
    assert clearance(traj, terrain).min() >= spec.floor_m - 1e-5


@pytest.mark.timeout(60)
@pytest.mark.parametrize("seed", SEEDS)
def test_smoothed_climb_and_sink_rates_are_flyable(terrains, seed):
    spec = RouteSpec(max_climb_m_s=3.0, max_descent_m_s=2.5)
    traj = smooth_route(plan_route(terrains[seed], POINTS, spec))
    assert traj.climb_rate.max() <= spec.max_climb_m_s + 1e-6
    assert traj.climb_rate.min() >= -spec.max_descent_m_s - 1e-6
    assert np.all(np.diff(traj.t) > 0.0)
    # the steepest climb and sink the profile asks for trim on the airframe at its speed
    for rate in (traj.climb_rate.max(), traj.climb_rate.min()):
        trim = trim_level(airspeed=spec.speed_m_s, flight_path=float(np.arcsin(rate / spec.speed_m_s)))
        assert 0.0 <= trim.command[3] <= 1.0


@pytest.mark.timeout(60)
def test_rbf_overshoot_is_mended_with_support_points_not_clipping(terrains):
    spec = RouteSpec()
    mended = 0
    for seed in SEEDS:
        route = plan_route(terrains[seed], POINTS, spec)
        traj = smooth_route(route)
        raw = RBFInterpolator(route.distance[:, None] / route.length, route.altitude, kernel="cubic")(
            route.sample_distance[:, None] / route.length)
        if np.any(raw < traj.floor - 1e-6):
            mended += 1
            # the smoother added support points; every one is on the planner's feasible line
            assert len(traj.support_distance) > len(route.distance)
            assert np.allclose(traj.support_altitude, route.profile(traj.support_distance))
        # and the result still interpolates every planned waypoint exactly
        assert np.allclose(traj.altitude_at(route.distance), route.altitude, atol=1e-6)
    assert mended >= 1, "no seed needed mending: the test no longer exercises the iteration"


@pytest.mark.timeout(60)
def test_intermediate_goals_sample_and_timing(terrains):
    terrain = terrains[1]
    points = [(-1200.0, -1000.0), (0.0, 800.0), (1300.0, -200.0)]
    spec = RouteSpec(speed_m_s=22.0, max_descent_m_s=2.5, max_leg_m=250.0)
    route = plan_route(terrain, points, spec)
    for k, g in enumerate(route.goals):
        assert (route.north[g], route.east[g]) == pytest.approx(points[k])
    assert np.all(np.diff(route.distance)[:] <= spec.max_leg_m + 1e-9)
    traj = smooth_route(route)
    start, end = traj.sample(0.0), traj.sample(traj.duration + 50.0)
    assert (float(start.north), float(start.east)) == pytest.approx(points[0])
    assert (float(end.north), float(end.east)) == pytest.approx(points[-1])
    mid = traj.sample(np.array([10.0, 60.0]))
    assert mid.altitude.shape == (2,)
    # flown at constant airspeed: time is the 3-D path length over the speed
    path = np.sum(np.hypot(np.diff(traj.distance), np.diff(traj.altitude)))
    assert traj.duration == pytest.approx(path / spec.speed_m_s, rel=1e-9)
    # heading of the first leg
    assert float(traj.heading[0]) == pytest.approx(np.arctan2(1800.0, 1200.0), abs=1e-9)
    # deterministic: same terrain seed, same spec, same trajectory
    again = smooth_route(plan_route(Terrain(seed=1), points, spec))
    assert np.array_equal(again.altitude, traj.altitude)


@pytest.mark.timeout(30)
def test_terrain_above_the_ceiling_is_a_clear_error_naming_where_and_by_how_much(terrains):
    terrain = terrains[0]
    route = plan_route(terrain, POINTS, RouteSpec())
    top = float(route.terrain_max.max())
    ceiling = top + 60.0 + 10.0 - 25.0
    with pytest.raises(RouteError) as info:
        plan_route(terrain, POINTS, RouteSpec(ceiling_m=ceiling))
    text = str(info.value)
    assert "route impossible" in text and "exceeds the ceiling" in text
    assert "by 25.0 m" in text and "leg 1" in text and "north" in text and "east" in text
    assert isinstance(info.value, GcsError) and isinstance(info.value, ValueError)
    # exactly enough room: plannable
    plan_route(terrain, POINTS, RouteSpec(ceiling_m=top + 70.0 + 1e-6))


@pytest.mark.timeout(30)
@pytest.mark.parametrize("field, value, words", [
    ("clearance_m", -5.0, "must be > 0"),
    ("clearance_m", float("nan"), "must be finite"),
    ("margin_m", -1.0, "must be >= 0"),
    ("speed_m_s", 0.0, "must be > 0"),
    ("max_climb_m_s", 30.0, "below speed_m_s"),
    ("corridor_m", "wide", "must be a number"),
    ("sample_m", 500.0, "<= max_leg_m"),
])
def test_bad_route_spec_is_a_clear_error_naming_the_field(field, value, words):
    with pytest.raises(RouteError) as info:
        RouteSpec(**{field: value})
    assert info.value.field == f"RouteSpec.{field}"
    assert words in str(info.value) and f"RouteSpec.{field}" in str(info.value)


@pytest.mark.timeout(60)
def test_rates_beyond_the_airframe_and_bad_points_are_refused(terrains):
    climb, descent = climb_limits(25.0)
    assert 4.0 < climb < 8.0 and 3.0 < descent < 5.0  # full throttle / idle at trim speed
    route = plan_route(terrains[2], POINTS, RouteSpec(max_climb_m_s=climb + 0.5))
    with pytest.raises(RouteError, match="max_climb_m_s.*full throttle"):
        smooth_route(route)
    with pytest.raises(RouteError, match="max_descent_m_s.*idle"):
        check_rates(RouteSpec(max_descent_m_s=descent + 0.5))
    with pytest.raises(RouteError, match="cannot fly level at 3 m/s"):
        check_rates(RouteSpec(speed_m_s=3.0, max_climb_m_s=1.0, max_descent_m_s=1.0))
    with pytest.raises(RouteError, match="point 1 .* outside the terrain area"):
        plan_route(terrains[2], [(0.0, 0.0), (2500.0, 0.0)])
    with pytest.raises(RouteError, match="coincide"):
        plan_route(terrains[2], [(0.0, 0.0), (0.2, 0.0), (500.0, 0.0)])
    with pytest.raises(RouteError, match="at least two"):
        plan_route(terrains[2], [(0.0, 0.0)])
    with pytest.raises(RouteError, match="must be a RouteSpec"):
        plan_route(terrains[2], POINTS, dataclasses.asdict(RouteSpec()))
    with pytest.raises(RouteError, match="unknown kernel"):
        smooth_route(route, kernel="gaussian")
    with pytest.raises(RouteError, match="shapes differ"):
        clearance((np.zeros(3), np.zeros(3), np.zeros(2)), terrains[2])


@pytest.mark.timeout(30)
def test_clearance_of_a_batch_of_tracks_keeps_its_shape():
    terrain = Terrain(TerrainConfig(half_extent=500.0, resolution=10.0), seed=4)
    north = np.linspace(-400, 400, 12).reshape(3, 4)
    east = np.zeros((3, 4))
    altitude = np.full((3, 4), 300.0)
    out = clearance((north, east, altitude), terrain)
    assert out.shape == (3, 4)
    assert np.allclose(out, 300.0 - terrain.height(north, east))
