"""The virtual leader's path: timed waypoints from a file, or a named shape at a speed.

A path maps time since the start (s) to a position and velocity, north-east-down
metres from the formation origin. Two kinds:

* `WaypointPath`: timed points (CSV ``t,north,east,up`` or JSON), joined by a
  shape-preserving cubic (PCHIP per axis) so the velocity is continuous and nothing
  overshoots between points; the leader holds the last point afterwards.
* `ShapePath`: a closed curve flown at constant speed (arc-length parametrised),
  reached by a constant-acceleration ramp from rest so followers are not handed a
  velocity step: ``figure8`` (Gerono lemniscate), ``circle``, ``hover``.

`read_path` takes a file name (``.csv``/``.json``) or a shape spec such as
``figure8:speed=3,size=30,alt=10``.
"""

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path as _FsPath

import numpy as np
from scipy.interpolate import PchipInterpolator

from gcs.errors import FileFormatError, GcsError

__all__ = ["PathError", "PathSample", "WaypointPath", "ShapePath", "SHAPES", "parse_shape",
           "read_path", "read_waypoints_csv", "read_path_json"]


class PathError(GcsError, ValueError):
    """A path spec or file is not usable (names the field)."""


@dataclass(frozen=True)
class PathSample:
    """Where the leader is at time `t`.

    Attributes
    ----------
    t : float
        Path time, s.
    position : tuple of float
        North, east, down from the origin, m.
    velocity : tuple of float
        North, east, down, m/s.
    """

    t: float
    position: tuple
    velocity: tuple


class WaypointPath:
    """Timed waypoints joined smoothly (PCHIP per axis); holds the last one.

    Parameters
    ----------
    times : sequence of float
        Strictly increasing, s.
    points : sequence of (north, east, down)
        Metres.
    """

    def __init__(self, times, points):
        t = np.asarray(times, float)
        p = np.asarray(points, float)
        if t.ndim != 1 or len(t) < 2 or p.shape != (len(t), 3):
            raise PathError("a waypoint path needs at least two (t, north, east, down) points")
        if not np.all(np.isfinite(t)) or not np.all(np.isfinite(p)):
            raise PathError("waypoint times and positions must be finite numbers")
        if np.any(np.diff(t) <= 0):
            raise PathError("waypoint times must increase strictly")
        self.t0, self.duration = float(t[0]), float(t[-1] - t[0])
        self._first, self._last = p[0], p[-1]
        self._interp = PchipInterpolator(t - t[0], p, axis=0)
        self._deriv = self._interp.derivative()

    def sample(self, t):
        """`PathSample` at path time `t` (clamped to the ends, at rest there)."""
        if t <= 0.0:
            return PathSample(t, tuple(self._first), (0.0, 0.0, 0.0))
        if t >= self.duration:
            return PathSample(t, tuple(self._last), (0.0, 0.0, 0.0))
        return PathSample(t, tuple(float(x) for x in self._interp(t)),
                          tuple(float(x) for x in self._deriv(t)))


class ShapePath:
    """A closed planar curve flown at constant speed after a ramp from rest.

    Parameters
    ----------
    curve : callable
        ``curve(theta)`` → (north, east) arrays for theta in [0, 2π), passing through
        the origin at theta = 0.
    speed : float
        Ground speed once up to speed, m/s (0: hover at the origin).
    altitude : float
        Height above the origin, m.
    accel : float
        Acceleration of the ramp from rest, m/s².
    samples : int
        Points used to tabulate arc length.
    """

    duration = None  # endless

    def __init__(self, curve, speed, altitude, accel=1.0, samples=4096):
        self.speed, self.altitude, self.accel = float(speed), float(altitude), float(accel)
        theta = np.linspace(0.0, 2 * math.pi, samples + 1)
        north, east = curve(theta)
        self._north, self._east = np.asarray(north, float), np.asarray(east, float)
        seg = np.hypot(np.diff(self._north), np.diff(self._east))
        self._s = np.concatenate(([0.0], np.cumsum(seg)))
        self.length = float(self._s[-1])
        self._ramp = self.speed / self.accel if self.speed > 0 else 0.0

    def distance(self, t):
        """Arc length flown by time `t`, m."""
        if t <= 0.0 or self.speed <= 0.0:
            return 0.0
        if t < self._ramp:
            return 0.5 * self.accel * t * t
        return self.speed * (t - 0.5 * self._ramp)

    def ground_speed(self, t):
        """Speed at time `t`, m/s."""
        if t <= 0.0:
            return 0.0
        return min(self.speed, self.accel * t)

    def sample(self, t):
        """`PathSample` at path time `t`."""
        down = -self.altitude
        if self.length <= 0.0:
            return PathSample(t, (0.0, 0.0, down), (0.0, 0.0, 0.0))
        s = self.distance(t) % self.length
        i = min(int(np.searchsorted(self._s, s, side="right")) - 1, len(self._s) - 2)
        frac = (s - self._s[i]) / max(self._s[i + 1] - self._s[i], 1e-12)
        n = self._north[i] + frac * (self._north[i + 1] - self._north[i])
        e = self._east[i] + frac * (self._east[i + 1] - self._east[i])
        dn, de = self._north[i + 1] - self._north[i], self._east[i + 1] - self._east[i]
        norm = math.hypot(dn, de) or 1.0
        v = self.ground_speed(t)
        return PathSample(t, (float(n), float(e), down), (v * dn / norm, v * de / norm, 0.0))


def _figure8(size):
    # Gerono lemniscate: crosses the origin heading north-east; tip radius = size
    return lambda th: (size * np.sin(th), size * np.sin(th) * np.cos(th))


def _circle(radius):
    # through the origin heading north, turning right (clockwise seen from above)
    return lambda th: (radius * np.sin(th), radius * (1.0 - np.cos(th)))


# name → (curve factory, its size key, defaults)
SHAPES = {
    "figure8": (_figure8, "size", {"speed": 3.0, "size": 30.0, "alt": 10.0, "accel": 1.0}),
    "circle": (_circle, "radius", {"speed": 3.0, "radius": 20.0, "alt": 10.0, "accel": 1.0}),
    "hover": (_circle, None, {"alt": 10.0}),
}


def parse_shape(spec):
    """A `ShapePath` from ``name[:key=value,...]``, e.g. ``figure8:speed=3,size=30,alt=10``.

    Keys: ``speed`` (m/s), ``size`` (figure8 half-length, m) or ``radius`` (circle, m),
    ``alt`` (m above the origin), ``accel`` (m/s², the ramp from rest).

    Raises
    ------
    PathError
    """
    name, _, rest = spec.strip().partition(":")
    name = name.strip().lower()
    if name not in SHAPES:
        raise PathError(f"unknown path shape {name!r}; shapes: {', '.join(sorted(SHAPES))} "
                        "(or a .csv/.json waypoint file)")
    factory, size_key, defaults = SHAPES[name]
    values = dict(defaults)
    for part in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, text = part.partition("=")
        key = key.strip().lower()
        if not eq or key not in defaults:
            raise PathError(f"path {name}: bad option {part!r}; options: "
                            f"{', '.join(f'{k}=' for k in defaults)}")
        try:
            values[key] = float(text)
        except ValueError:
            raise PathError(f"path {name}: {key}={text.strip()!r} is not a number") from None
        if not math.isfinite(values[key]):
            raise PathError(f"path {name}: {key} must be finite")
    if values.get("speed", 0.0) < 0:
        raise PathError(f"path {name}: speed must be >= 0")
    if size_key is not None and values[size_key] <= 0:
        raise PathError(f"path {name}: {size_key} must be > 0")
    if values.get("accel", 1.0) <= 0:
        raise PathError(f"path {name}: accel must be > 0")
    if name == "hover":
        return ShapePath(factory(1.0), 0.0, values["alt"])
    return ShapePath(factory(values[size_key]), values["speed"], values["alt"], values["accel"])


_COLUMNS = ("t", "north", "east", "up")


def read_waypoints_csv(path):
    """A `WaypointPath` from a CSV with a header naming ``t,north,east,up`` (s, m).

    Raises
    ------
    FileFormatError
    """
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f)]
    lines = [(i + 1, r) for i, r in enumerate(rows)
             if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not lines:
        raise FileFormatError(path, None, None, "empty waypoint file")
    header_line, header = lines[0]
    names = [c.strip().lower() for c in header]
    missing = [c for c in _COLUMNS if c not in names]
    if missing:
        raise FileFormatError(path, header_line, None,
                              f"header needs columns {','.join(_COLUMNS)}; missing {','.join(missing)}")
    cols = [names.index(c) for c in _COLUMNS]
    times, points = [], []
    for line, row in lines[1:]:
        values = []
        for name, col in zip(_COLUMNS, cols):
            text = row[col].strip() if col < len(row) else ""
            try:
                value = float(text)
            except ValueError:
                raise FileFormatError(path, line, name, f"{text!r} is not a number") from None
            if not math.isfinite(value):
                raise FileFormatError(path, line, name, "not a finite number")
            values.append(value)
        t, n, e, u = values
        if times and t <= times[-1]:
            raise FileFormatError(path, line, "t", f"time {t:g} does not increase")
        times.append(t)
        points.append((n, e, -u))
    if len(times) < 2:
        raise FileFormatError(path, None, None, "at least two waypoints are needed")
    return WaypointPath(times, points)


def read_path_json(path):
    """A path from JSON: ``{"waypoints": [{"t":..,"north":..,"east":..,"up":..}, ...]}``
    (or that list alone), or a shape ``{"shape": "figure8", "speed": 3, "size": 30, "alt": 10}``.

    Raises
    ------
    FileFormatError
    """
    try:
        with open(path) as f:
            doc = json.load(f)
    except json.JSONDecodeError as exc:
        raise FileFormatError(path, exc.lineno, None, f"not JSON: {exc.msg}") from None
    if isinstance(doc, dict) and "shape" in doc:
        options = ",".join(f"{k}={v}" for k, v in doc.items() if k != "shape")
        try:
            return parse_shape(f"{doc['shape']}:{options}")
        except PathError as exc:
            raise FileFormatError(path, None, "shape", str(exc)) from None
    points = doc.get("waypoints") if isinstance(doc, dict) else doc
    if not isinstance(points, list) or len(points) < 2:
        raise FileFormatError(path, None, "waypoints",
                              "expected a list of at least two {t, north, east, up} objects")
    times, ned = [], []
    for i, p in enumerate(points):
        if not isinstance(p, dict):
            raise FileFormatError(path, None, f"waypoints[{i}]", "not an object")
        values = []
        for name in _COLUMNS:
            v = p.get(name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FileFormatError(path, None, f"waypoints[{i}].{name}",
                                      f"missing or not a finite number: {v!r}")
            values.append(float(v))
        if times and values[0] <= times[-1]:
            raise FileFormatError(path, None, f"waypoints[{i}].t", "times must increase")
        times.append(values[0])
        ned.append((values[1], values[2], -values[3]))
    return WaypointPath(times, ned)


def read_path(spec):
    """A path from a ``.csv``/``.json`` file name or a shape spec (see `parse_shape`).

    Raises
    ------
    PathError, FileFormatError, OSError
    """
    text = str(spec).strip()
    suffix = _FsPath(text).suffix.lower()
    if suffix == ".csv":
        return read_waypoints_csv(text)
    if suffix == ".json":
        return read_path_json(text)
    return parse_shape(text)
