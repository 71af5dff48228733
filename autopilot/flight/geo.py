"""Geodetic ↔ local NED conversions for navigation about a reference point.

A local tangent plane with the WGS-84 meridian and prime-vertical radii at the
reference latitude: errors stay below a centimetre within a few kilometres,
which covers every mission this vehicle flies, and it costs a few flops.
"""

from __future__ import annotations

import math

__all__ = ["GeoReference", "ned_from_geodetic", "geodetic_from_ned", "WGS84_A", "WGS84_E2"]

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


class GeoReference:
    """A reference point (lat_deg, lon_deg, alt_amsl) with its local radii precomputed."""

    __slots__ = ("lat_deg", "lon_deg", "alt_amsl", "_m_per_rad_lat", "_m_per_rad_lon")

    def __init__(self, lat_deg: float, lon_deg: float, alt_amsl: float):
        if not (math.isfinite(lat_deg) and math.isfinite(lon_deg) and math.isfinite(alt_amsl)):
            raise ValueError("reference position must be finite")
        if not -90.0 < lat_deg < 90.0:
            raise ValueError(f"latitude {lat_deg:g} outside -90..90")
        self.lat_deg = float(lat_deg)
        self.lon_deg = float(lon_deg)
        self.alt_amsl = float(alt_amsl)
        lat = math.radians(lat_deg)
        s2 = math.sin(lat) ** 2
        denom = math.sqrt(1.0 - WGS84_E2 * s2)
        meridian = WGS84_A * (1.0 - WGS84_E2) / denom ** 3
        prime = WGS84_A / denom
        self._m_per_rad_lat = meridian + alt_amsl
        self._m_per_rad_lon = (prime + alt_amsl) * math.cos(lat)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_amsl: float) -> tuple[float, float, float]:
        """Local NED (m) of a geodetic point."""
        dlon = (lon_deg - self.lon_deg + 180.0) % 360.0 - 180.0
        return (
            math.radians(lat_deg - self.lat_deg) * self._m_per_rad_lat,
            math.radians(dlon) * self._m_per_rad_lon,
            self.alt_amsl - alt_amsl,
        )

    def to_ned_arrays(self, lat_deg, lon_deg, alt_amsl):
        """:meth:`to_ned` of numpy arrays (north, east, down arrays), for many points at once."""
        import numpy as np

        dlon = (np.asarray(lon_deg) - self.lon_deg + 180.0) % 360.0 - 180.0
        return (np.radians(np.asarray(lat_deg) - self.lat_deg) * self._m_per_rad_lat,
                np.radians(dlon) * self._m_per_rad_lon,
                self.alt_amsl - np.asarray(alt_amsl))

    def to_geodetic(self, north: float, east: float, down: float) -> tuple[float, float, float]:
        """Geodetic (lat_deg, lon_deg, alt_amsl) of a local NED point."""
        lon = self.lon_deg + math.degrees(east / self._m_per_rad_lon)
        lon = (lon + 180.0) % 360.0 - 180.0
        return (self.lat_deg + math.degrees(north / self._m_per_rad_lat), lon, self.alt_amsl - down)


def ned_from_geodetic(ref: GeoReference, lat_deg: float, lon_deg: float, alt_amsl: float):
    """Local NED of a geodetic point about ``ref``."""
    return ref.to_ned(lat_deg, lon_deg, alt_amsl)


def geodetic_from_ned(ref: GeoReference, north: float, east: float, down: float):
    """Geodetic position of a local NED point about ``ref``."""
    return ref.to_geodetic(north, east, down)
