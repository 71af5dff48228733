"""Local NED coordinates ↔ geodetic latitude, longitude and altitude (WGS-84).

Two mappings around a home point are offered, both exactly invertible:

``"tangent"``
    The true local-level frame: NED axes fixed at home, converted through ECEF.
    A point 10 km away at ``down = 0`` sits about 7.8 m above the ellipsoid
    because the earth curves away beneath the plane.
``"curvilinear"``
    The frame a flat-earth simulator implies: north is arc length along the
    home meridian, east is arc length along the local parallel (both at the
    home altitude) and ``down`` is minus the altitude change. This keeps GPS
    altitude equal to ``home.alt - down``, as a barometer on the same vehicle
    sees it, so it is the default for the sensors.

Angles are radians, lengths metres, altitudes above the WGS-84 ellipsoid.
All conversion functions broadcast over leading axes (``north``, ``east``,
``down`` or ``lat``, ``lon``, ``alt`` as arrays of one shape).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.errors import SimConfigError
from sim.validation import bounded, validate_params

__all__ = [
    "WGS84_A",
    "WGS84_F",
    "WGS84_E2",
    "EARTH_MEAN_RADIUS",
    "GeodeticPoint",
    "DEFAULT_HOME",
    "lla_to_ecef",
    "ecef_to_lla",
    "meridian_arc",
    "ned_to_lla",
    "lla_to_ned",
    "haversine_distance",
    "initial_bearing",
]

WGS84_A = 6378137.0  # semi-major axis, m
WGS84_F = 1.0 / 298.257223563  # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
EARTH_MEAN_RADIUS = 6371008.8  # IUGG mean radius R1, m (for the spherical helpers)

_METHODS = ("curvilinear", "tangent")


@dataclass(frozen=True)
class GeodeticPoint:
    """A WGS-84 position: ``lat``, ``lon`` (rad) and ``alt`` (m above the ellipsoid).

    Raises
    ------
    SimConfigError
        if a value is not finite or the latitude/longitude is out of range.
    """

    lat: float = bounded(0.0, -math.pi / 2, math.pi / 2)
    lon: float = bounded(0.0, -math.pi, math.pi)
    alt: float = bounded(0.0, -1000.0, 1.0e5)

    def __post_init__(self):
        validate_params(self)


# PX4's SITL home (Zurich), a mid-latitude site used as the sensors' default.
DEFAULT_HOME = GeodeticPoint(lat=math.radians(47.397742), lon=math.radians(8.545594), alt=488.0)


def lla_to_ecef(lat: Any, lon: Any, alt: Any) -> np.ndarray:
    """Earth-centred, earth-fixed coordinates (m) of geodetic points.

    Parameters
    ----------
    lat, lon : array_like
        Geodetic latitude and longitude (rad).
    alt : array_like
        Height above the ellipsoid (m).

    Returns
    -------
    ndarray, shape ``broadcast(lat, lon, alt).shape + (3,)``
    """
    lat, lon, alt = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lat, lon, alt)))
    slat, clat = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * slat * slat)
    return np.stack(
        [(n + alt) * clat * np.cos(lon), (n + alt) * clat * np.sin(lon), (n * (1.0 - WGS84_E2) + alt) * slat],
        axis=-1,
    )


def ecef_to_lla(ecef: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic ``(lat, lon, alt)`` of ECEF points (last axis = x, y, z in m).

    Bowring's initial guess refined by Newton-type iteration on the latitude;
    three passes reach well below a micrometre anywhere near the surface.
    """
    p = np.asarray(ecef, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    lon = np.arctan2(y, x)
    rho = np.hypot(x, y)
    b = WGS84_A * (1.0 - WGS84_F)
    ep2 = WGS84_E2 / (1.0 - WGS84_E2)
    beta = np.arctan2(z * WGS84_A, rho * b)  # parametric latitude guess
    lat = np.arctan2(z + ep2 * b * np.sin(beta) ** 3, rho - WGS84_E2 * WGS84_A * np.cos(beta) ** 3)
    for _ in range(3):
        slat = np.sin(lat)
        n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * slat * slat)
        lat = np.arctan2(z + n * WGS84_E2 * slat, rho)
    slat, clat = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * slat * slat)
    # Height along the normal; this form stays well conditioned at every latitude.
    alt = rho * clat + z * slat - n * (1.0 - WGS84_E2 * slat * slat)
    return lat, lon, alt


# Helmert's series for the meridian arc in the third flattening n (error < 0.1 mm).
_N3 = WGS84_F / (2.0 - WGS84_F)
_ARC_COEFFS = (
    WGS84_A / (1.0 + _N3) * (1.0 + _N3**2 / 4.0 + _N3**4 / 64.0),
    WGS84_A / (1.0 + _N3) * (-1.5 * (_N3 - _N3**3 / 8.0)),
    WGS84_A / (1.0 + _N3) * (15.0 / 16.0 * (_N3**2 - _N3**4 / 4.0)),
    WGS84_A / (1.0 + _N3) * (-35.0 / 48.0 * _N3**3),
    WGS84_A / (1.0 + _N3) * (315.0 / 512.0 * _N3**4),
)


def meridian_arc(lat: Any) -> np.ndarray:
    """Distance (m) along the WGS-84 meridian from the equator to ``lat`` (rad)."""
    lat = np.asarray(lat, dtype=float)
    c = _ARC_COEFFS
    return (c[0] * lat + c[1] * np.sin(2.0 * lat) + c[2] * np.sin(4.0 * lat)
            + c[3] * np.sin(6.0 * lat) + c[4] * np.sin(8.0 * lat))


def _meridian_radius(lat):
    s = np.sin(lat)
    return WGS84_A * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s) ** 1.5


def _prime_vertical_radius(lat):
    s = np.sin(lat)
    return WGS84_A / np.sqrt(1.0 - WGS84_E2 * s * s)


def _ned_rotation(lat0: float, lon0: float) -> np.ndarray:
    """Rows are the north, east and down unit vectors at home, in ECEF."""
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    return np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]])


def _check_method(method: str) -> None:
    if method not in _METHODS:
        raise SimConfigError("method", f"must be one of {_METHODS}, got {method!r}")


def ned_to_lla(north: Any, east: Any, down: Any, home: GeodeticPoint,
               method: str = "curvilinear") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic position of local NED offsets (m) from ``home``.

    Parameters
    ----------
    north, east, down : array_like
        Offsets from home (m), broadcast together.
    home : GeodeticPoint
        Origin of the local frame.
    method : {"curvilinear", "tangent"}
        See the module docstring.

    Returns
    -------
    lat, lon, alt : ndarray
        Radians, radians, metres.

    Examples
    --------
    >>> lat, lon, alt = ned_to_lla(0.0, 0.0, -10.0, DEFAULT_HOME)
    >>> float(alt) - DEFAULT_HOME.alt
    10.0
    """
    _check_method(method)
    north, east, down = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (north, east, down)))
    if method == "tangent":
        rot = _ned_rotation(home.lat, home.lon)
        ecef0 = lla_to_ecef(home.lat, home.lon, home.alt)
        ecef = ecef0 + np.stack([north, east, down], axis=-1) @ rot
        return ecef_to_lla(ecef)
    lat = _lat_from_arc(north, home)
    lon = home.lon + east / ((_prime_vertical_radius(lat) + home.alt) * np.cos(lat))
    lon = (lon + math.pi) % (2.0 * math.pi) - math.pi
    return lat, lon, home.alt - down


def lla_to_ned(lat: Any, lon: Any, alt: Any, home: GeodeticPoint,
               method: str = "curvilinear") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED offsets (m) from ``home`` of geodetic points; inverse of :func:`ned_to_lla`."""
    _check_method(method)
    lat, lon, alt = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lat, lon, alt)))
    if method == "tangent":
        rot = _ned_rotation(home.lat, home.lon)
        d = lla_to_ecef(lat, lon, alt) - lla_to_ecef(home.lat, home.lon, home.alt)
        ned = d @ rot.T
        return ned[..., 0], ned[..., 1], ned[..., 2]
    north = meridian_arc(lat) - meridian_arc(home.lat) + home.alt * (lat - home.lat)
    dlon = (lon - home.lon + math.pi) % (2.0 * math.pi) - math.pi
    east = (_prime_vertical_radius(lat) + home.alt) * np.cos(lat) * dlon
    return north, east, home.alt - alt


def _lat_from_arc(north: np.ndarray, home: GeodeticPoint) -> np.ndarray:
    # Newton on m(lat) + alt0·lat = m(lat0) + alt0·lat0 + north; dm/dlat = M(lat).
    target = meridian_arc(home.lat) + home.alt * home.lat + north
    lat = home.lat + north / (_meridian_radius(home.lat) + home.alt)
    for _ in range(3):
        lat = lat - (meridian_arc(lat) + home.alt * lat - target) / (_meridian_radius(lat) + home.alt)
    return lat


def haversine_distance(lat1: Any, lon1: Any, lat2: Any, lon2: Any,
                       radius: float = EARTH_MEAN_RADIUS) -> np.ndarray:
    """Great-circle distance (m) between points on a sphere of ``radius`` (m).

    Spherical: expect up to ~0.5 % error against the ellipsoid; use
    :func:`lla_to_ned` for precise short offsets.
    """
    lat1, lon1, lat2, lon2 = (np.asarray(a, dtype=float) for a in (lat1, lon1, lat2, lon2))
    h = np.sin(0.5 * (lat2 - lat1)) ** 2 + np.cos(lat1) * np.cos(lat2) * np.sin(0.5 * (lon2 - lon1)) ** 2
    return 2.0 * radius * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


def initial_bearing(lat1: Any, lon1: Any, lat2: Any, lon2: Any) -> np.ndarray:
    """Initial great-circle bearing (rad, clockwise from north, in [0, 2π)) from point 1 to 2."""
    lat1, lon1, lat2, lon2 = (np.asarray(a, dtype=float) for a in (lat1, lon1, lat2, lon2))
    dlon = lon2 - lon1
    y = np.sin(dlon) * np.cos(lat2)
    x = np.cos(lat1) * np.sin(lat2) - np.sin(lat1) * np.cos(lat2) * np.cos(dlon)
    return np.arctan2(y, x) % (2.0 * math.pi)
