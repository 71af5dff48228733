"""Shared helpers for the flight tests: synthetic sensor frames and mission items."""

from __future__ import annotations

import math

from autopilot.flight.geo import GeoReference
from autopilot.hal import GpsReading, SensorFrame
from autopilot.interface import MissionItem

__all__ = ["HOME", "static_frame", "frames", "waypoint", "home_item", "horizontal"]

HOME = (47.397742, 8.545594, 488.0)
GRAVITY = 9.81
# Horizontal field pointing north (declination 0), dipping down.
MAG_NED = (20e-6, 0.0, 43e-6)


def static_frame(t: float, gps_fix: int = 3, gps_valid: bool = True, gyro=(0.0, 0.0, 0.0),
                 accel=(0.0, 0.0, -GRAVITY), baro: float | None = None, gps_time: float | None = None,
                 mag=MAG_NED) -> SensorFrame:
    """A vehicle sitting level at home, heading north (perfect sensors)."""
    lat, lon, alt = HOME
    gps = GpsReading(time=round(t * 5) / 5 if gps_time is None else gps_time, lat_deg=lat, lon_deg=lon,
                     alt_amsl=alt, vel_ned=(0.0, 0.0, 0.0), fix_type=gps_fix, satellites=12,
                     hdop=0.8, valid=gps_valid)
    return SensorFrame(time=t, gyro=gyro, accel=accel, gps=gps, baro_alt=alt if baro is None else baro,
                       mag=mag, battery_voltage=50.0, battery_current=1.0)


def frames(fc, seconds: float, dt: float = 0.01, **kwargs) -> None:
    """Feed ``fc`` static frames for ``seconds`` (continuing its clock)."""
    t0 = fc.time
    for i in range(1, int(round(seconds / dt)) + 1):
        fc.update(static_frame(t0 + i * dt, **kwargs), dt)


def waypoint(home: GeoReference, north: float, east: float, alt: float, radius: float = 0.0,
             command: int = 16, **params) -> MissionItem:
    """A mission item at ``north, east`` metres from ``home``, ``alt`` above it."""
    lat, lon, _ = home.to_geodetic(north, east, 0.0)
    return MissionItem(command=command, frame=3, param2=radius, lat_deg=lat, lon_deg=lon, alt=alt, **params)


def home_item(home: GeoReference) -> MissionItem:
    return MissionItem(command=16, frame=0, lat_deg=home.lat_deg, lon_deg=home.lon_deg, alt=home.alt_amsl)


def horizontal(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])
