"""Altitude references on a grid: staircase demands, TECS shaping, route profiles, preview sums.

A :class:`Reference` is sampled on a regular grid of one coordinate — simulated time
(``"time"``, the staircase) or the distance flown along the track (``"distance"``, a
terrain route, so the reference and the terrain under the vehicle are read at the same
place). Every
controller reads the same grid:

* ``demand``: what the default loop is given as its height demand (TECS shapes it);
* ``shaped``: the reference the tracking error is measured against and the linear
  controllers track (the staircase through TECS's demand shaping, exactly as the
  emulator's :class:`HeightReference`; a route profile as smoothed by the planner);
* ``rate``: its derivative along the coordinate — the shaping's own climb rate on a
  time grid (what ``HeightReference.rate`` holds on board, for the ``SSC_FF``
  feed-forward), the profile's slope on a distance grid (times the along-track speed
  in :meth:`Reference.climb_rate`); None: the grid difference of ``shaped``;
* :meth:`Reference.preview_sum`: Σⱼ K2ⱼ·shaped(x + j·Δ), the preview controller's
  feed-forward for gains K2, by one correlation over the grid — per vehicle and step
  it is then one interpolation instead of a window of ``Np`` lookups. A route is
  previewed along the grid at the nominal speed (Δ = V·dt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Reference", "staircase_demand", "shape_height", "staircase_reference", "route_reference"]


@dataclass(frozen=True)
class Reference:
    """A reference on a regular grid ``x0 + i·step`` of ``coordinate`` (``"time"`` or ``"distance"``)."""

    coordinate: str
    x0: float
    step: float
    demand: np.ndarray
    shaped: np.ndarray
    rate: np.ndarray | None = None

    def _index(self, x):
        return (np.asarray(x, float) - self.x0) / self.step

    def _interp(self, values, x):
        f = np.clip(self._index(x), 0.0, values.size - 1.0)
        i = np.minimum(np.floor(f).astype(np.int64), values.size - 2)
        t = f - i
        return values[i] * (1.0 - t) + values[i + 1] * t

    def at(self, x):
        """(demand, shaped) at coordinate values ``x`` (linear interpolation, held at the ends)."""
        return self._interp(self.demand, x), self._interp(self.shaped, x)

    def climb_rate(self, x, speed):
        """The reference's climb rate (m/s) at ``x``: ``rate`` on a time grid, slope × ``speed``
        (the along-track ground speed, m/s) on a distance grid."""
        rate = self.rate if self.rate is not None else np.gradient(self.shaped, self.step)
        r = self._interp(rate, x)
        return r if self.coordinate == "time" else r * speed

    def preview_sum(self, K2: np.ndarray, samples_per_step: float = 1.0) -> np.ndarray:
        """Σⱼ K2[j]·shaped(x + j·Δ) on the grid, Δ = ``samples_per_step`` grid steps (whole)."""
        stride = int(round(samples_per_step))
        if stride < 1 or abs(stride - samples_per_step) > 1e-9:
            raise ValueError("preview stride must be a whole number of grid steps")
        K2 = np.asarray(K2, float).ravel()
        pad = np.concatenate([self.shaped, np.full(stride * K2.size, self.shaped[-1])])
        out = np.zeros(self.shaped.size)
        for j, k in enumerate(K2):           # O(Np·grid); a few ms for the staircase
            if k != 0.0:
                out += k * pad[j * stride: j * stride + self.shaped.size]
        return out

    def preview(self, values: np.ndarray, x):
        """Interpolate a grid array (e.g. a preview sum) at ``x``."""
        return self._interp(values, x)


def staircase_demand(t: np.ndarray, initial: float, levels, start: float, hold: float) -> np.ndarray:
    """Height demand (m): ``initial`` until ``start``, then ``levels[i]`` for ``hold`` s each, the last held."""
    t = np.asarray(t, float)
    idx = np.floor((t - start) / hold).astype(np.int64)
    lv = np.asarray(levels, float)
    out = np.where(idx < 0, initial, lv[np.clip(idx, 0, lv.size - 1)])
    return out


def shape_height(demand: np.ndarray, dt: float, h0: float, rate0: float, tconst: float,
                 climb_max: float, sink_max: float, vert_acc: float, with_rate: bool = False):
    """TECS's height-demand shaping (``Tecs._update_height_demand``) over a demand sequence.

    Sample ``k`` is the reference after the update with ``demand[k]`` (what the loop uses
    at step ``k``); ``with_rate``: (heights, climb rates) — the rate as the shaping holds
    it after the same update (``HeightReference.rate``).
    """
    out = np.empty(demand.size)
    rates = np.empty(demand.size)
    h, rate = float(h0), float(rate0)
    dv = vert_acc * dt
    for k, d in enumerate(demand.tolist()):
        err = d - h
        r = min(climb_max, max(-sink_max, err / tconst))
        stop = math.sqrt(2.0 * vert_acc * abs(err))
        r = min(stop, max(-stop, r))
        rate += min(dv, max(-dv, r - rate))
        h += rate * dt
        out[k] = h
        rates[k] = rate
    return (out, rates) if with_rate else out


def staircase_reference(duration: float, dt: float, initial: float, levels, start: float,
                        hold: float, tecs, extra: float = 0.0) -> Reference:
    """Time grid at ``dt`` over ``duration + extra`` s (``extra``: room for a preview window)."""
    n = int(round((duration + extra) / dt)) + 2
    t = np.arange(n) * dt
    demand = staircase_demand(t, initial, levels, start, hold)
    shaped, rate = shape_height(demand, dt, initial, 0.0, tecs.hdem_tconst, tecs.clmb_max,
                                tecs.sink_max, tecs.vert_acc, with_rate=True)
    return Reference("time", 0.0, dt, demand, shaped, rate)


def route_reference(distance: np.ndarray, altitude: np.ndarray, step: float) -> Reference:
    """A route profile (altitude over along-track distance) resampled on a grid of ``step`` m."""
    distance = np.asarray(distance, float)
    altitude = np.asarray(altitude, float)
    grid = np.arange(distance[0], distance[-1] + 0.5 * step, step)
    alt = np.interp(grid, distance, altitude)
    return Reference("distance", float(grid[0]), float(step), alt, alt, np.gradient(alt, step))
