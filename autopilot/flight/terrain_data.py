"""The on-board terrain database (as ArduPilot's AP_Terrain tiles on the SD card).

A regular grid of terrain heights (m AMSL) at ``TERRAIN_SPACING`` about a reference
point, loaded once at start by the runner (the flight code never sees the simulator):
lookups interpolate it bilinearly and answer ``None`` off the grid, where ArduPilot
would have no tile. ``TERRAIN_ENABLE`` 0 makes the vehicle ignore it; terrain-frame
mission items are then flown relative to home, as before terrain data existed.

Parameters (ArduPilot's names): ``TERRAIN_ENABLE``, ``TERRAIN_SPACING`` (grid spacing
the runner resamples the terrain at) and ``TERRAIN_LOOKAHD`` (how far ahead along the
mission the terrain-following climb looks).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.flight.geo import GeoReference
from autopilot.params import ParamSpec, ParamType, param_group

__all__ = ["TERRAIN_PARAMS", "TerrainData"]

TERRAIN_PARAMS = param_group(
    "TERRAIN_",
    ParamSpec("ENABLE", 1, "", type=ParamType.INT8, values={0: "Disabled", 1: "Enabled"},
              description="Use the on-board terrain database for terrain-frame mission items"),
    ParamSpec("SPACING", 30.0, "m", (5.0, 100.0), increment=1.0,
              description="Grid spacing of the terrain database (ArduPilot: 100 m SRTM; the "
                          "simulated hills need finer); the runner reloads it on change"),
    ParamSpec("LOOKAHD", 2000.0, "m", (0.0, 10000.0), increment=10.0,
              description="Distance ahead along the mission the terrain-following climb looks"),
)


class TerrainData:
    """Terrain heights on a regular grid about a reference point.

    Parameters
    ----------
    reference : (lat_deg, lon_deg) or (lat_deg, lon_deg, alt_amsl)
        The grid's origin; its altitude (default 0) sets the local radii, as the
        navigation frame's own reference does.
    north, east : 1-D arrays
        Grid coordinates about the reference (m), increasing and evenly spaced.
    heights_amsl : array, shape (len(north), len(east))
        Terrain height at the nodes (m above mean sea level).
    """

    def __init__(self, reference, north, east, heights_amsl):
        self.north = np.asarray(north, dtype=float)
        self.east = np.asarray(east, dtype=float)
        self.grid = np.asarray(heights_amsl, dtype=float)
        if self.north.ndim != 1 or self.east.ndim != 1 or len(self.north) < 2 or len(self.east) < 2:
            raise ValueError("terrain grid axes must be 1-D with at least two nodes")
        if self.grid.shape != (len(self.north), len(self.east)):
            raise ValueError(f"terrain heights have shape {self.grid.shape}, axes need "
                             f"{(len(self.north), len(self.east))}")
        if not np.all(np.isfinite(self.grid)):
            raise ValueError("terrain heights must be finite")
        self.step_north = float(self.north[1] - self.north[0])
        self.step_east = float(self.east[1] - self.east[0])
        if self.step_north <= 0.0 or self.step_east <= 0.0:
            raise ValueError("terrain grid axes must increase")
        lat, lon, alt = (tuple(reference) + (0.0,))[:3]
        self.reference = GeoReference(lat, lon, alt)

    def offset_of(self, frame: GeoReference) -> tuple[float, float]:
        """Where ``frame``'s origin sits on the grid (m north, m east).

        A frame within a few kilometres shares the grid's scale to well under a
        millimetre per kilometre, so frame coordinates map onto the grid by this shift.
        """
        n, e, _ = self.reference.to_ned(frame.lat_deg, frame.lon_deg, 0.0)
        return n, e

    def covers(self, north, east) -> np.ndarray:
        """Whether grid points ``(north, east)`` (m about the reference) have data."""
        n, e = np.asarray(north, dtype=float), np.asarray(east, dtype=float)
        return ((n >= self.north[0]) & (n <= self.north[-1]) & (e >= self.east[0]) & (e <= self.east[-1]))

    def height_grid(self, north, east) -> np.ndarray:
        """Bilinear height (m AMSL) at grid points (m about the reference); NaN off the grid."""
        n = np.asarray(north, dtype=float)
        e = np.asarray(east, dtype=float)
        fi = (n - self.north[0]) / self.step_north
        fj = (e - self.east[0]) / self.step_east
        i = np.clip(np.floor(fi), 0, len(self.north) - 2).astype(int)
        j = np.clip(np.floor(fj), 0, len(self.east) - 2).astype(int)
        ti, tj = fi - i, fj - j
        g = self.grid
        h = ((1 - ti) * (1 - tj) * g[i, j] + ti * (1 - tj) * g[i + 1, j]
             + (1 - ti) * tj * g[i, j + 1] + ti * tj * g[i + 1, j + 1])
        return np.where(self.covers(n, e), h, np.nan)

    def height_amsl(self, lat_deg: float, lon_deg: float) -> float | None:
        """Terrain height (m AMSL) at a geodetic point, or ``None`` where there is no data."""
        n, e, _ = self.reference.to_ned(lat_deg, lon_deg, 0.0)
        h = float(self.height_grid(n, e))
        return h if math.isfinite(h) else None
