"""Terrain-following height demand along mission legs: the paper's trajectory tracker.

The legs ahead (the current one and the terrain-frame legs after it, up to
``TERRAIN_LOOKAHD``) form a polyline with a height at each corner, as the mission's
terrain-frame waypoints give it. Along it, at samples ``TERRAIN_SPACING / 2`` apart:

* the **path**: heights linear between the corners (a ground station sends waypoints
  sampled from its smoothed trajectory, so the path is that trajectory);
* the **floor**: the on-board terrain plus the lower of each leg's two heights above
  terrain, so the vehicle never flies nearer the ground than the mission asks;
* the **climb envelope**: the lowest height from which the floor ahead can still be
  reached climbing at the given rate, ``e(s) = max_{s' ≥ s} floor(s') − slope·(s' − s)``
  (as ArduPlane's terrain look-ahead, which climbs early for a rise ahead because the
  aircraft climbs at a limited rate).

The demand at along-track distance ``s`` is ``max(path(s + lead), e(s), e(s + lead))``:
the lead (ground speed × TECS's height-demand time constant) makes up the lag of the
height reference TECS shapes from the demand, as on the landing glide slope.

Pure maths on arrays: the terrain arrives as a function of the estimator frame's
north/east giving heights up in that frame (NaN where there is no data: no floor).
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

__all__ = ["climb_envelope", "TerrainFollower"]

MIN_SPACING = 1.0  # m: floor of the sample spacing


def climb_envelope(distance: np.ndarray, floor: np.ndarray, climb_slope: float) -> np.ndarray:
    """``e_i = max_{j ≥ i} (floor_j − climb_slope·(s_j − s_i))``: the height that clears the floor ahead.

    A reverse running maximum of ``floor − slope·s``; entries of ``floor`` that are
    −inf or NaN (no terrain data) constrain nothing.
    """
    f = np.where(np.isfinite(floor), floor, -np.inf)
    shifted = f - climb_slope * distance
    ahead = np.maximum.accumulate(shifted[::-1])[::-1]
    return ahead + climb_slope * distance


class TerrainFollower:
    """Height demand along the legs ahead.

    Parameters
    ----------
    corners : sequence of (north, east, height)
        The current leg's origin and destination, then the following waypoints
        (m in the estimator frame, height up).
    leg_agl : sequence of float
        Height above terrain the floor keeps on each leg (m), one per leg.
    terrain_height : callable(north, east) -> heights
        Terrain heights up in the estimator frame (arrays; NaN without data).
    climb_rate, speed : float
        Climb rate the envelope assumes (m/s) and the ground speed (m/s).
    lookahead : float
        How far beyond the current leg the floor is looked at (m).
    spacing : float
        Sample spacing along the legs (m).
    """

    def __init__(self, corners: Sequence[tuple[float, float, float]], leg_agl: Sequence[float],
                 terrain_height: Callable[[np.ndarray, np.ndarray], np.ndarray], climb_rate: float,
                 speed: float, lookahead: float, spacing: float):
        pts = np.asarray(corners, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
            raise ValueError("corners must be two or more (north, east, height) points")
        if len(leg_agl) != len(pts) - 1:
            raise ValueError("leg_agl needs one height per leg")
        seg = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
        self.corner_distance = np.concatenate([[0.0], np.cumsum(seg)])
        self.corner_height = pts[:, 2]
        self.origin = pts[0, :2]
        self.leg_length = float(seg[0])
        self._direction = (pts[1, :2] - pts[0, :2]) / max(self.leg_length, 1e-9)
        horizon = min(self.corner_distance[-1], self.leg_length + max(0.0, lookahead))
        step = max(MIN_SPACING, spacing)
        count = max(2, int(math.ceil(horizon / step)) + 1)
        self.distance = np.linspace(0.0, horizon, count)
        north = np.interp(self.distance, self.corner_distance, pts[:, 0])
        east = np.interp(self.distance, self.corner_distance, pts[:, 1])
        leg = np.clip(np.searchsorted(self.corner_distance, self.distance, side="right") - 1, 0, len(seg) - 1)
        self.terrain = np.asarray(terrain_height(north, east), dtype=float)
        self.floor = self.terrain + np.asarray(leg_agl, dtype=float)[leg]
        self.slope = climb_rate / max(speed, 1.0)
        self.envelope = climb_envelope(self.distance, self.floor, self.slope)

    def along(self, north: float, east: float) -> float:
        """Along-track distance (m) of a position projected on the current leg (0..leg length)."""
        d = (north - self.origin[0]) * self._direction[0] + (east - self.origin[1]) * self._direction[1]
        return min(self.leg_length, max(0.0, d))

    def path(self, s) -> np.ndarray:
        """Heights linear between the corners at along-track ``s`` (m)."""
        return np.interp(s, self.corner_distance, self.corner_height)

    def envelope_at(self, s: float) -> float:
        """The climb envelope at ``s``: the higher of the two samples around it (−inf beyond them).

        Not interpolated: between samples the terrain may bulge above the chord, and
        holding the higher neighbour covers that by up to the slope times the spacing.
        """
        if s > self.distance[-1] or s < 0.0:
            return -math.inf
        i = min(int(np.searchsorted(self.distance, s, side="right")) - 1, len(self.distance) - 2)
        return float(max(self.envelope[i], self.envelope[i + 1]))

    def demand(self, north: float, east: float, lead: float) -> float:
        """Height demand (m up, estimator frame) at a position, with the TECS lead (m)."""
        s = self.along(north, east)
        ahead = s + max(0.0, lead)
        return max(float(self.path(ahead)), self.envelope_at(s), self.envelope_at(ahead))
