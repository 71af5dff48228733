"""Synthetic, seeded terrain over a square local NED area.

The surface is a sum of Gaussian hills and elongated Gaussian ridges on a flat
base, sampled once onto a regular grid; lookups interpolate that grid
bilinearly. Heights are metres *up* from the NED origin's level, so a vehicle
at ``down`` is ``−down − height(north, east)`` above ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.errors import SimConfigError
from sim.validation import bounded, check_finite, check_positive, validate_params

__all__ = ["TerrainConfig", "TerrainFeatures", "draw_features", "feature_height", "Terrain"]


@dataclass(frozen=True)
class TerrainConfig:
    """Size of the area and the statistics of its hills and ridges.

    Attributes
    ----------
    half_extent : float
        The grid covers ``[−half_extent, half_extent]`` in north and east (m).
    resolution : float
        Grid spacing (m), > 0.
    base_height : float
        Height of the flat base (m).
    hill_count, ridge_count : int
        Number of features of each kind.
    hill_height, hill_radius : (min, max)
        Uniform ranges of hill peak height (m) and Gaussian radius σ (m).
    ridge_height, ridge_length, ridge_width : (min, max)
        Uniform ranges of ridge crest height (m) and σ along and across it (m).
    """

    half_extent: float = bounded(2000.0, 0.0, 1.0e5)
    resolution: float = bounded(10.0, 0.0, 1.0e4)
    base_height: float = bounded(0.0, -1.0e4, 1.0e4)
    hill_count: int = bounded(12, 0, 10000)
    hill_height: tuple[float, float] = bounded((20.0, 150.0), 0.0, 1.0e4)
    hill_radius: tuple[float, float] = bounded((80.0, 400.0), 0.0, 1.0e5)
    ridge_count: int = bounded(3, 0, 10000)
    ridge_height: tuple[float, float] = bounded((30.0, 100.0), 0.0, 1.0e4)
    ridge_length: tuple[float, float] = bounded((400.0, 1500.0), 0.0, 1.0e5)
    ridge_width: tuple[float, float] = bounded((40.0, 150.0), 0.0, 1.0e5)

    def __post_init__(self):
        validate_params(self)
        check_positive("half_extent", self.half_extent)
        check_positive("resolution", self.resolution)
        if self.resolution > self.half_extent:
            raise SimConfigError("resolution", f"must be <= half_extent ({self.half_extent}), got {self.resolution}")
        if (2.0 * self.half_extent / self.resolution + 1.0) ** 2 > 5.0e7:
            raise SimConfigError("resolution", "grid would exceed 5e7 points; coarsen it or shrink the area")
        for name in ("hill_count", "ridge_count"):
            if not isinstance(getattr(self, name), int) or isinstance(getattr(self, name), bool):
                raise SimConfigError(name, f"must be a whole number, got {getattr(self, name)!r}")
        for name in ("hill_height", "hill_radius", "ridge_height", "ridge_length", "ridge_width"):
            value = getattr(self, name)
            if len(value) != 2 or value[0] > value[1]:
                raise SimConfigError(name, f"must be (min, max) with min <= max, got {value!r}")
        for name in ("hill_radius", "ridge_length", "ridge_width"):
            check_positive(name, getattr(self, name)[0])


@dataclass(frozen=True)
class TerrainFeatures:
    """Gaussian features: arrays of equal length, one entry per feature (SI, rad)."""

    north: np.ndarray
    east: np.ndarray
    height: np.ndarray
    sigma_along: np.ndarray
    sigma_across: np.ndarray
    heading: np.ndarray  # direction of the long axis, clockwise from north


def draw_features(config: TerrainConfig, rng: np.random.Generator) -> TerrainFeatures:
    """Draw hills then ridges from ``rng`` according to ``config``."""
    c = config
    k = c.hill_count + c.ridge_count
    half = c.half_extent
    north = rng.uniform(-half, half, k)
    east = rng.uniform(-half, half, k)
    hill_r = rng.uniform(*c.hill_radius, c.hill_count)
    height = np.concatenate([rng.uniform(*c.hill_height, c.hill_count), rng.uniform(*c.ridge_height, c.ridge_count)])
    along = np.concatenate([hill_r, rng.uniform(*c.ridge_length, c.ridge_count)])
    across = np.concatenate([hill_r, rng.uniform(*c.ridge_width, c.ridge_count)])
    heading = np.concatenate([np.zeros(c.hill_count), rng.uniform(0.0, np.pi, c.ridge_count)])
    return TerrainFeatures(north, east, height, along, across, heading)


def feature_height(north: Any, east: Any, features: TerrainFeatures, base_height: float = 0.0) -> np.ndarray:
    """Exact height (m) of the feature sum at points ``(north, east)`` (m), broadcast together."""
    n, e = np.broadcast_arrays(np.asarray(north, dtype=float), np.asarray(east, dtype=float))
    out = np.full(n.shape, float(base_height))
    f = features
    # One feature at a time: a few point-sized temporaries instead of (points × features).
    for k in range(f.height.shape[0]):
        dn, de = n - f.north[k], e - f.east[k]
        ch, sh = np.cos(f.heading[k]), np.sin(f.heading[k])
        along = (dn * ch + de * sh) / f.sigma_along[k]
        across = (de * ch - dn * sh) / f.sigma_across[k]
        out += f.height[k] * np.exp(-0.5 * (along * along + across * across))
    return out


class Terrain:
    """A seeded terrain grid with bilinear lookup.

    Parameters
    ----------
    config : TerrainConfig, optional
    seed : int, SeedSequence, Generator or None

    Attributes
    ----------
    north, east : ndarray
        Grid coordinates (m).
    grid : ndarray, shape (len(north), len(east))
        Heights at the grid nodes (m).
    features : TerrainFeatures
    """

    def __init__(self, config: TerrainConfig | None = None, seed: Any = None):
        self.config = TerrainConfig() if config is None else config
        c = self.config
        self.features = draw_features(c, np.random.default_rng(seed))
        count = int(round(2.0 * c.half_extent / c.resolution)) + 1
        self.north = np.linspace(-c.half_extent, c.half_extent, count)
        self.east = self.north.copy()
        self._step = self.north[1] - self.north[0]
        nn, ee = np.meshgrid(self.north, self.east, indexing="ij")
        self.grid = feature_height(nn, ee, self.features, c.base_height)

    def height(self, north: Any, east: Any) -> np.ndarray:
        """Terrain height (m, up) at ``(north, east)`` (m), bilinear on the grid.

        Points beyond the grid take the height at the nearest edge.
        """
        n = np.asarray(north, dtype=float)
        e = np.asarray(east, dtype=float)
        if not (np.all(np.isfinite(n)) and np.all(np.isfinite(e))):
            raise SimConfigError("north/east", "must be finite")
        fi = (np.clip(n, self.north[0], self.north[-1]) - self.north[0]) / self._step
        fj = (np.clip(e, self.east[0], self.east[-1]) - self.east[0]) / self._step
        last = self.grid.shape[0] - 2
        i = np.clip(np.floor(fi).astype(int), 0, last)
        j = np.clip(np.floor(fj).astype(int), 0, last)
        ti, tj = fi - i, fj - j
        g = self.grid
        return ((1 - ti) * (1 - tj) * g[i, j] + ti * (1 - tj) * g[i + 1, j]
                + (1 - ti) * tj * g[i, j + 1] + ti * tj * g[i + 1, j + 1])

    def max_height(self, north_min: float, north_max: float, east_min: float, east_max: float) -> float:
        """Highest terrain (m) over the rectangle ``[north_min, north_max] × [east_min, east_max]``.

        Exact for the bilinear surface: on each grid cell a bilinear function
        peaks at a corner, so only the grid nodes inside the rectangle and the
        points where grid lines cross its edges need checking.
        """
        for name, v in (("north_min", north_min), ("north_max", north_max),
                        ("east_min", east_min), ("east_max", east_max)):
            check_finite(name, v)
        if north_min > north_max:
            raise SimConfigError("north_min", f"must be <= north_max, got {north_min} > {north_max}")
        if east_min > east_max:
            raise SimConfigError("east_min", f"must be <= east_max, got {east_min} > {east_max}")
        ns = self._breakpoints(self.north, north_min, north_max)
        es = self._breakpoints(self.east, east_min, east_max)
        nn, ee = np.meshgrid(ns, es, indexing="ij")
        return float(np.max(self.height(nn, ee)))

    def max_height_near(self, north: float, east: float, radius: float) -> float:
        """Highest terrain (m) within the square of half-side ``radius`` (m) around a point.

        The square contains the disc of that radius, so this bounds the disc's maximum from above.
        """
        check_positive("radius", radius)
        return self.max_height(north - radius, north + radius, east - radius, east + radius)

    @staticmethod
    def _breakpoints(axis: np.ndarray, lo: float, hi: float) -> np.ndarray:
        lo_c, hi_c = np.clip(lo, axis[0], axis[-1]), np.clip(hi, axis[0], axis[-1])
        inside = axis[(axis > lo_c) & (axis < hi_c)]
        return np.concatenate([[lo_c], inside, [hi_c]])
