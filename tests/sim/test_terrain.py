"""Synthetic seeded terrain: lookup and maximum over a region."""

import numpy as np
import pytest

from sim.errors import SimConfigError
from sim.terrain import Terrain, TerrainConfig, feature_height

pytestmark = pytest.mark.timeout(60)

SMALL = TerrainConfig(half_extent=1000.0, resolution=10.0, hill_count=6, ridge_count=2)


def test_same_seed_same_terrain_different_seed_different():
    a, b, c = Terrain(SMALL, seed=1), Terrain(SMALL, seed=1), Terrain(SMALL, seed=2)
    assert np.array_equal(a.grid, b.grid)
    assert not np.allclose(a.grid, c.grid)


def test_height_interpolates_the_analytic_surface():
    terrain = Terrain(SMALL, seed=3)
    # Exact at the nodes.
    assert terrain.height(terrain.north[17], terrain.east[40]) == pytest.approx(terrain.grid[17, 40], abs=1e-12)
    rng = np.random.default_rng(0)
    n, e = rng.uniform(-1000, 1000, (2, 50, 40))
    h = terrain.height(n, e)
    assert h.shape == (50, 40)
    # Bilinear error is bounded by (spacing² / 8) × curvature; a few cm for these features.
    assert np.max(np.abs(h - feature_height(n, e, terrain.features, SMALL.base_height))) < 0.5
    assert np.all(h >= SMALL.base_height - 1e-9)


def test_outside_the_grid_takes_the_edge_height():
    terrain = Terrain(SMALL, seed=3)
    assert terrain.height(5000.0, 200.0) == pytest.approx(terrain.height(1000.0, 200.0))
    assert terrain.height(-300.0, -1e6) == pytest.approx(terrain.height(-300.0, -1000.0))


def test_max_height_over_region_is_exact_for_the_grid_surface():
    terrain = Terrain(SMALL, seed=4)
    n0, n1, e0, e1 = -333.3, 412.7, -95.1, 640.2
    top = terrain.max_height(n0, n1, e0, e1)
    nn, ee = np.meshgrid(np.linspace(n0, n1, 601), np.linspace(e0, e1, 601), indexing="ij")
    dense = terrain.height(nn, ee)
    assert top >= dense.max() - 1e-9
    assert top == pytest.approx(dense.max(), abs=0.05)
    whole = terrain.max_height(-1000.0, 1000.0, -1000.0, 1000.0)
    assert whole == pytest.approx(terrain.grid.max())
    assert terrain.max_height_near(0.0, 0.0, 100.0) == pytest.approx(terrain.max_height(-100, 100, -100, 100))
    assert terrain.max_height(10.0, 10.0, 20.0, 20.0) == pytest.approx(float(terrain.height(10.0, 20.0)))


@pytest.mark.parametrize("make, field_name", [
    (lambda: TerrainConfig(resolution=-1.0), "resolution"),
    (lambda: TerrainConfig(half_extent=float("nan")), "half_extent"),
    (lambda: TerrainConfig(hill_height=(150.0, 20.0)), "hill_height"),
    (lambda: TerrainConfig(hill_count=2.5), "hill_count"),
    (lambda: TerrainConfig(ridge_width=(0.0, 10.0)), "ridge_width"),
    (lambda: Terrain(SMALL, seed=0).max_height(10.0, 0.0, 0.0, 1.0), "north_min"),
    (lambda: Terrain(SMALL, seed=0).max_height_near(0.0, 0.0, -5.0), "radius"),
])
def test_bad_input_names_the_field(make, field_name):
    with pytest.raises(SimConfigError) as err:
        make()
    assert err.value.field == field_name
