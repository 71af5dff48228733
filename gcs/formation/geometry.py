"""Flat-earth conversions and offset frames for formation flight (SI units, radians).

Distances in a formation are tens to hundreds of metres, where the flat-earth
approximation ArduPilot itself uses (LOCATION_SCALING_FACTOR) is exact to millimetres.
"""

import math

__all__ = ["METRES_PER_DEGREE", "ned_offset", "offset_position", "rotate_offset",
           "heading_of"]

METRES_PER_DEGREE = 111318.84502145034  # ArduPilot's LOCATION_SCALING_FACTOR × 1e7


def ned_offset(lat, lon, ref_lat, ref_lon):
    """North and east metres of (lat, lon) from (ref_lat, ref_lon), degrees in."""
    north = (lat - ref_lat) * METRES_PER_DEGREE
    east = (lon - ref_lon) * METRES_PER_DEGREE * math.cos(math.radians(0.5 * (lat + ref_lat)))
    return north, east


def offset_position(ref_lat, ref_lon, north, east):
    """(lat, lon) degrees of the point `north`, `east` metres from (ref_lat, ref_lon)."""
    lat = ref_lat + north / METRES_PER_DEGREE
    scale = METRES_PER_DEGREE * max(math.cos(math.radians(0.5 * (lat + ref_lat))), 1e-6)
    return lat, ref_lon + east / scale


def rotate_offset(x, y, heading):
    """A forward/right offset (FOLL_OFS_TYPE 1) as north/east for a leader `heading` rad."""
    c, s = math.cos(heading), math.sin(heading)
    return c * x - s * y, s * x + c * y


def heading_of(v_north, v_east, previous=0.0, min_speed=0.1):
    """Course of a velocity, rad in [0, 2π); `previous` while slower than `min_speed`."""
    if math.hypot(v_north, v_east) < min_speed:
        return previous
    return math.atan2(v_east, v_north) % (2 * math.pi)
