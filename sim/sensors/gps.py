"""GNSS receiver: noisy position and velocity at a few hertz, delivered late.

Each fix is taken from the true state at its epoch, then held back by
``latency`` before the reader sees it, as a receiver's processing and serial
link delay it. Position error = slow Gauss-Markov drift (the multipath and
atmosphere errors that wander over minutes) + white noise per fix; velocity
error is white. Position goes out as latitude, longitude and altitude through
:mod:`sim.geodesy` around ``home``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from sim.errors import SimConfigError
from sim.geodesy import DEFAULT_HOME, GeodeticPoint, ned_to_lla
from sim.rigid_body import PN, QW, U
from sim.sensors._common import TIME_EPS, NormalStream, SampleClock, body_to_ned_matrix, rigid_state
from sim.validation import bounded, check_positive, validate_params

__all__ = ["GpsConfig", "GpsReading", "Gps", "FIX_3D"]

FIX_3D = 3  # MAVLink GPS_FIX_TYPE_3D_FIX


@dataclass(frozen=True)
class GpsConfig:
    """GPS error model; defaults are a u-blox M8/M9-class receiver.

    Attributes
    ----------
    rate : float
        Fix rate (Hz), 0.1–50 (5–10 typical).
    latency : float
        Delay from a fix's epoch to its delivery (s), >= 0.
    home : GeodeticPoint
        Geodetic position of the NED origin.
    geodesy : str
        ``"curvilinear"`` (altitude = ``home.alt − down``, consistent with a
        flat-earth simulator) or ``"tangent"``; see :mod:`sim.geodesy`.
    horizontal_noise, vertical_noise : float
        White position noise per fix, 1σ (m).
    horizontal_drift, vertical_drift : float
        Stationary 1σ of the Gauss-Markov position drift (m).
    drift_time_constant : float
        Correlation time of the drift (s), > 0 (1100 s after Rankin, as in Beard & McLain).
    velocity_noise, vertical_velocity_noise : float
        White velocity noise per fix, 1σ (m/s).
    fix_type : int
        Reported fix type (MAVLink GPS_FIX_TYPE numbering, 0–8; 3 = 3D).
    satellites : int
        Reported satellites in use.
    hdop, vdop : float
        Reported dilutions of precision.
    """

    rate: float = bounded(5.0, 0.1, 50.0)
    latency: float = bounded(0.1, 0.0, 5.0)
    home: GeodeticPoint = DEFAULT_HOME
    geodesy: str = "curvilinear"
    horizontal_noise: float = bounded(0.3, 0.0, 100.0)
    vertical_noise: float = bounded(0.5, 0.0, 100.0)
    horizontal_drift: float = bounded(0.5, 0.0, 100.0)
    vertical_drift: float = bounded(1.0, 0.0, 100.0)
    drift_time_constant: float = bounded(1100.0, 0.0, 1.0e6)
    velocity_noise: float = bounded(0.1, 0.0, 10.0)
    vertical_velocity_noise: float = bounded(0.2, 0.0, 10.0)
    fix_type: int = bounded(FIX_3D, 0, 8)
    satellites: int = bounded(12, 0, 64)
    hdop: float = bounded(0.8, 0.0, 100.0)
    vdop: float = bounded(1.2, 0.0, 100.0)

    def __post_init__(self):
        validate_params(self)
        check_positive("drift_time_constant", self.drift_time_constant)
        if self.geodesy not in ("curvilinear", "tangent"):
            raise SimConfigError("geodesy", f"must be 'curvilinear' or 'tangent', got {self.geodesy!r}")
        for name in ("fix_type", "satellites"):
            if not isinstance(getattr(self, name), int):
                raise SimConfigError(name, f"must be a whole number, got {getattr(self, name)!r}")


@dataclass(frozen=True, slots=True)
class GpsReading:
    """One GPS fix.

    Attributes
    ----------
    time : float
        Epoch of the fix: the time the position is valid at (s). It reaches
        the reader ``latency`` later.
    lat, lon : float
        Geodetic latitude and longitude (rad).
    alt : float
        Altitude (m, same datum as ``home.alt``).
    vel_ned : tuple of 3 floats
        Velocity north, east, down (m/s).
    fix_type, satellites : int
    hdop, vdop : float
    """

    time: float
    lat: float
    lon: float
    alt: float
    vel_ned: tuple[float, float, float]
    fix_type: int
    satellites: int
    hdop: float
    vdop: float


class Gps:
    """Seeded GPS model with a latency buffer.

    Parameters
    ----------
    config : GpsConfig, optional
    seed : int, SeedSequence, Generator or None
    """

    def __init__(self, config: GpsConfig | None = None, seed: Any = None):
        self.config = GpsConfig() if config is None else config
        self._noise = NormalStream(seed)
        self._clock = SampleClock(self.config.rate)
        c, z = self.config, self._noise.next
        # Drift starts in its stationary distribution.
        self._drift = [c.horizontal_drift * z(), c.horizontal_drift * z(), c.vertical_drift * z()]
        self._pending: deque[tuple[float, GpsReading]] = deque()
        self._latest: GpsReading | None = None

    def read(self, time: float, state: Any) -> GpsReading | None:
        """Newest fix delivered by ``time`` (s), or ``None`` before the first.

        Takes a fix from ``state`` when one is due; the same object is
        returned until a newer fix is delivered.
        """
        if self._clock.due(time):
            self._pending.append((time + self.config.latency, self._measure(time, state)))
        pending = self._pending
        while pending and pending[0][0] <= time + TIME_EPS:
            self._latest = pending.popleft()[1]
        return self._latest

    def _measure(self, time: float, state: Any) -> GpsReading:
        c, z = self.config, self._noise.next
        s = rigid_state(state)
        # First-order Gauss-Markov drift, exact over one fix period.
        a = math.exp(-self._clock.period / c.drift_time_constant)
        k = math.sqrt(1.0 - a * a)
        d = self._drift
        d[0] = a * d[0] + k * c.horizontal_drift * z()
        d[1] = a * d[1] + k * c.horizontal_drift * z()
        d[2] = a * d[2] + k * c.vertical_drift * z()
        n = s[PN] + d[0] + c.horizontal_noise * z()
        e = s[PN + 1] + d[1] + c.horizontal_noise * z()
        dn = s[PN + 2] + d[2] + c.vertical_noise * z()
        lat, lon, alt = ned_to_lla(n, e, dn, c.home, method=c.geodesy)
        rot = body_to_ned_matrix(s[QW], s[QW + 1], s[QW + 2], s[QW + 3])
        u, v, w = s[U], s[U + 1], s[U + 2]
        vel = (
            rot[0][0] * u + rot[0][1] * v + rot[0][2] * w + c.velocity_noise * z(),
            rot[1][0] * u + rot[1][1] * v + rot[1][2] * w + c.velocity_noise * z(),
            rot[2][0] * u + rot[2][1] * v + rot[2][2] * w + c.vertical_velocity_noise * z(),
        )
        return GpsReading(time, float(lat), float(lon), float(alt), vel,
                          c.fix_type, c.satellites, c.hdop, c.vdop)
