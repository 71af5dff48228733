"""GNSS receiver: noisy position and velocity at a few hertz, delivered late.

Each fix is taken from the true state at its epoch, then held back by
``latency`` before the reader sees it, as a receiver's processing and serial
link delay it. Position error = slow Gauss-Markov drift (the multipath and
atmosphere errors that wander over minutes) + white noise per fix; velocity
error is white. Position goes out as latitude, longitude and altitude through
:mod:`sim.geodesy` around ``home``.

Options beyond that (all off by default):

* coloured per-fix noise: ``noise_tau`` / ``velocity_noise_tau`` turn the white
  position / velocity noise into Gauss–Markov noise of the same σ correlated over
  that time (the receiver's own tracking loops smooth and correlate errors);
* multipath-like steps: at random times (``step_rate`` per second) the horizontal
  position jumps by a random offset (``step_sigma``) and stays there for a random
  time (mean ``step_duration``), as when a reflection takes over a satellite;
* outages: one window (``outage_start``, ``outage_duration``, s) and the runtime
  switch :attr:`Gps.enabled`; without signal the receiver reports NO_FIX with no
  satellites and ``nan`` position and velocity.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from sim.errors import SimConfigError
from sim.geodesy import DEFAULT_HOME, GeodeticPoint, ned_to_lla
from sim.rigid_body import PN, QW, U
from sim.sensors._common import (
    TIME_EPS, NormalStream, SampleClock, body_to_ned_matrix, extra_stream, gauss_markov_coefficients,
    rigid_state,
)
from sim.validation import bounded, check_positive, validate_params

__all__ = ["GpsConfig", "GpsReading", "Gps", "FIX_3D", "NO_FIX"]

FIX_3D = 3  # MAVLink GPS_FIX_TYPE_3D_FIX
NO_FIX = 1  # MAVLink GPS_FIX_TYPE_NO_FIX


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
    noise_tau, velocity_noise_tau : float
        Correlation time (s) of the per-fix position / velocity noise; 0 = white.
    step_rate : float
        Mean rate of multipath-like position steps (1/s); 0 = none.
    step_sigma : float
        1σ of each step, per horizontal axis (m).
    step_duration : float
        Mean time a step lasts (s), exponentially distributed.
    outage_start, outage_duration : float
        A window without any fix (s); duration 0 = none.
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
    noise_tau: float = bounded(0.0, 0.0, 1.0e5)
    velocity_noise_tau: float = bounded(0.0, 0.0, 1.0e5)
    step_rate: float = bounded(0.0, 0.0, 10.0)
    step_sigma: float = bounded(0.0, 0.0, 1000.0)
    step_duration: float = bounded(5.0, 0.0, 1.0e5)
    outage_start: float = bounded(0.0, 0.0, 1.0e7)
    outage_duration: float = bounded(0.0, 0.0, 1.0e7)

    def __post_init__(self):
        validate_params(self)
        check_positive("drift_time_constant", self.drift_time_constant)
        check_positive("step_duration", self.step_duration)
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
        self.enabled = True  # False: no signal (the runner's GPS cut)
        self._extra = extra_stream(self._noise)
        self._white = [0.0] * 6  # coloured per-fix noise states (n, e, d, vn, ve, vd), unit σ
        self._step = [0.0, 0.0]
        self._step_end = -math.inf
        self._next_step = math.inf
        if c.step_rate > 0.0:
            self._next_step = self._extra.rng.exponential(1.0 / c.step_rate)

    @property
    def drift(self) -> tuple[float, float, float]:
        """The slow position error now (Gauss–Markov drift plus any multipath step), NED m.

        Tests use it to separate what the estimator gets wrong from the receiver's
        own slowly wandering error, which no GPS-aided filter can see.
        """
        d, st = self._drift, self._step
        return d[0] + st[0], d[1] + st[1], d[2]

    @property
    def multipath(self) -> tuple[float, float]:
        """The multipath step in force now (north, east, m); zeros between steps."""
        return self._step[0], self._step[1]

    def signal(self, time: float) -> bool:
        """Whether the receiver has signal at ``time`` (not switched off, outside outages)."""
        if not self.enabled:
            return False
        c = self.config
        return not (c.outage_duration > 0.0 and c.outage_start <= time < c.outage_start + c.outage_duration)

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
        if not self.signal(time):
            nan = math.nan
            return GpsReading(time, nan, nan, nan, (nan, nan, nan), NO_FIX, 0, 99.99, 99.99)
        s = rigid_state(state)
        # First-order Gauss-Markov drift, exact over one fix period.
        a = math.exp(-self._clock.period / c.drift_time_constant)
        k = math.sqrt(1.0 - a * a)
        d = self._drift
        d[0] = a * d[0] + k * c.horizontal_drift * z()
        d[1] = a * d[1] + k * c.horizontal_drift * z()
        d[2] = a * d[2] + k * c.vertical_drift * z()
        wn, we, wd = z(), z(), z()
        if c.noise_tau > 0.0:
            wn, we, wd = self._colour(0, (wn, we, wd), c.noise_tau)
        if c.step_rate > 0.0:
            self._multipath(time)
        n = s[PN] + d[0] + self._step[0] + c.horizontal_noise * wn
        e = s[PN + 1] + d[1] + self._step[1] + c.horizontal_noise * we
        dn = s[PN + 2] + d[2] + c.vertical_noise * wd
        lat, lon, alt = ned_to_lla(n, e, dn, c.home, method=c.geodesy)
        rot = body_to_ned_matrix(s[QW], s[QW + 1], s[QW + 2], s[QW + 3])
        u, v, w = s[U], s[U + 1], s[U + 2]
        vn, ve, vd = z(), z(), z()
        if c.velocity_noise_tau > 0.0:
            vn, ve, vd = self._colour(3, (vn, ve, vd), c.velocity_noise_tau)
        vel = (
            rot[0][0] * u + rot[0][1] * v + rot[0][2] * w + c.velocity_noise * vn,
            rot[1][0] * u + rot[1][1] * v + rot[1][2] * w + c.velocity_noise * ve,
            rot[2][0] * u + rot[2][1] * v + rot[2][2] * w + c.vertical_velocity_noise * vd,
        )
        return GpsReading(time, float(lat), float(lon), float(alt), vel,
                          c.fix_type, c.satellites, c.hdop, c.vdop)

    def _colour(self, first: int, white: tuple[float, float, float], tau: float) -> tuple:
        """Unit-σ white samples turned into unit-σ Gauss–Markov samples (states kept)."""
        a, k = gauss_markov_coefficients(1.0, tau, self._clock.period)
        st = self._white
        for i in range(3):
            st[first + i] = a * st[first + i] + k * white[i]
        return st[first], st[first + 1], st[first + 2]

    def _multipath(self, time: float) -> None:
        """Start or end a multipath step (a Poisson process of held offsets)."""
        c, rng = self.config, self._extra.rng
        if time >= self._step_end:
            self._step = [0.0, 0.0]
        if time >= self._next_step:
            self._step = [c.step_sigma * float(rng.standard_normal()),
                          c.step_sigma * float(rng.standard_normal())]
            self._step_end = time + float(rng.exponential(c.step_duration))
            self._next_step = time + float(rng.exponential(1.0 / c.step_rate))
