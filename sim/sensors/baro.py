"""Barometer: static pressure from the ISA troposphere, with noise and drift.

The ISA functions treat altitude as geopotential and cover the troposphere
(up to 11 km), where every vehicle here flies. The sensor reports the pressure
it measures and the pressure altitude that pressure implies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sim.geodesy import DEFAULT_HOME
from sim.rigid_body import PD
from sim.sensors._common import GaussMarkov, NormalStream, SampleClock, extra_stream, rigid_state
from sim.validation import bounded, check_positive, validate_params

__all__ = [
    "ISA_P0", "ISA_T0", "ISA_LAPSE", "ISA_G0", "ISA_R",
    "isa_temperature", "isa_pressure", "isa_density", "pressure_altitude",
    "BaroConfig", "BaroReading", "Baro",
]

ISA_P0 = 101325.0  # Pa, sea-level pressure
ISA_T0 = 288.15  # K, sea-level temperature
ISA_LAPSE = 0.0065  # K/m, tropospheric lapse rate
ISA_G0 = 9.80665  # m/s², standard gravity
ISA_R = 287.05287  # J/(kg·K), specific gas constant of dry air
_EXP = ISA_G0 / (ISA_R * ISA_LAPSE)  # ≈ 5.2559


def isa_temperature(altitude: Any) -> Any:
    """ISA temperature (K) at ``altitude`` (m, troposphere)."""
    return ISA_T0 - ISA_LAPSE * altitude


def isa_pressure(altitude: Any) -> Any:
    """ISA static pressure (Pa) at ``altitude`` (m, troposphere)."""
    return ISA_P0 * (1.0 - ISA_LAPSE * altitude / ISA_T0) ** _EXP


def isa_density(altitude: Any) -> Any:
    """ISA air density (kg/m³) at ``altitude`` (m, troposphere)."""
    return isa_pressure(altitude) / (ISA_R * isa_temperature(altitude))


def pressure_altitude(pressure: Any) -> Any:
    """Altitude (m) at which the ISA pressure equals ``pressure`` (Pa); inverse of :func:`isa_pressure`.

    Examples
    --------
    >>> round(pressure_altitude(isa_pressure(1234.5)), 9)
    1234.5
    """
    return ISA_T0 / ISA_LAPSE * (1.0 - (pressure / ISA_P0) ** (1.0 / _EXP))


@dataclass(frozen=True)
class BaroConfig:
    """Barometer error model; defaults are an MS5611/BMP388-class sensor.

    Attributes
    ----------
    rate : float
        Sample rate (Hz), > 0.
    origin_altitude : float
        Altitude of the NED origin (m); true altitude is ``origin_altitude − down``.
    pressure_noise : float
        White pressure noise, 1σ (Pa); 1 Pa ≈ 8 cm near sea level.
    drift_random_walk : float
        Altitude drift random walk (m/√s): temperature and weather changes.
    offset : float
        Constant altitude offset (m).
    colored_sigma : float
        Stationary 1σ of a Gauss–Markov altitude error (m): pressure disturbances
        of rotor downwash and gusts, correlated over ``colored_tau``; 0 = off.
    colored_tau : float
        Its correlation time (s), > 0.
    """

    rate: float = bounded(50.0, 0.0, 1.0e4)
    origin_altitude: float = bounded(DEFAULT_HOME.alt, -500.0, 11000.0)
    pressure_noise: float = bounded(1.0, 0.0, 1000.0)
    drift_random_walk: float = bounded(0.005, 0.0, 10.0)
    offset: float = bounded(0.0, -1000.0, 1000.0)
    colored_sigma: float = bounded(0.0, 0.0, 100.0)
    colored_tau: float = bounded(2.0, 0.0, 1.0e5)

    def __post_init__(self):
        validate_params(self)
        check_positive("rate", self.rate)
        check_positive("colored_tau", self.colored_tau)


@dataclass(frozen=True, slots=True)
class BaroReading:
    """One barometer sample.

    Attributes
    ----------
    time : float
        Sample time (s).
    pressure : float
        Static pressure (Pa).
    temperature : float
        Air temperature (K).
    altitude : float
        Pressure altitude of the measured pressure (m).
    """

    time: float
    pressure: float
    temperature: float
    altitude: float


class Baro:
    """Seeded barometer model.

    Parameters
    ----------
    config : BaroConfig, optional
    seed : int, SeedSequence, Generator or None
    """

    def __init__(self, config: BaroConfig | None = None, seed: Any = None):
        self.config = BaroConfig() if config is None else config
        self._noise = NormalStream(seed)
        self._clock = SampleClock(self.config.rate)
        self.drift = 0.0
        self._last: BaroReading | None = None
        c = self.config
        self._coloured = GaussMarkov(c.colored_sigma, c.colored_tau, extra_stream(self._noise), n=1) \
            if c.colored_sigma > 0.0 else None

    def read(self, time: float, state: Any) -> BaroReading:
        """Reading at ``time`` (s); the held sample between samples."""
        if not self._clock.due(time):
            return self._last
        c, z = self.config, self._noise.next
        alt = c.origin_altitude - rigid_state(state)[PD] + c.offset + self.drift
        if self._coloured is not None:
            alt += self._coloured.step(self._clock.period)[0]
        pressure = isa_pressure(alt) + c.pressure_noise * z()
        self.drift += c.drift_random_walk * math.sqrt(self._clock.period) * z()
        self._last = BaroReading(time, pressure, isa_temperature(alt), pressure_altitude(pressure))
        return self._last
