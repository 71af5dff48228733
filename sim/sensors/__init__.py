"""Sensor models read from the true state: IMU, GPS, barometer, magnetometer.

Each sensor is built from a config dataclass and a seed, and
``read(time, state, ...)`` returns a small frozen reading stamped with its time.
"""

from sim.sensors.baro import Baro, BaroConfig, BaroReading
from sim.sensors.gps import Gps, GpsConfig, GpsReading
from sim.sensors.imu import Imu, ImuConfig, ImuReading
from sim.sensors.mag import Mag, MagConfig, MagReading, heading_from_field

__all__ = [
    "Baro", "BaroConfig", "BaroReading",
    "Gps", "GpsConfig", "GpsReading",
    "Imu", "ImuConfig", "ImuReading",
    "Mag", "MagConfig", "MagReading", "heading_from_field",
]
