"""The hardware abstraction: :class:`SensorFrame` in, :class:`ActuatorCommand` out.

This is all the flight code ever sees of the plant. The runner fills a
:class:`SensorFrame` from the simulated sensors at the control rate and maps the
:class:`ActuatorCommand` back onto the airframe's inputs. Everything is SI and
radians; a reading that is missing or faulty is ``nan`` or flagged invalid and the
flight code must cope (the estimator rejects it).

Channel order follows ArduPilot's default outputs (``SERVOn_FUNCTION``):

* heli: ``lateral, longitudinal, collective, pedal`` (cyclic roll, cyclic pitch,
  main-rotor collective, tail-rotor pitch), each −1…1.
* plane: ``aileron, elevator, throttle, rudder``; surfaces −1…1 of their full
  deflection, throttle 0…1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "GpsReading",
    "TruthSample",
    "SensorFrame",
    "ActuatorCommand",
    "HELI_CHANNELS",
    "PLANE_CHANNELS",
    "channels_for",
    "pwm_from_normalised",
]

HELI_CHANNELS = ("lateral", "longitudinal", "collective", "pedal")
PLANE_CHANNELS = ("aileron", "elevator", "throttle", "rudder")
_UNIPOLAR = {"throttle"}  # channels whose normalised range is 0..1

NAN = float("nan")
_ZERO3 = (0.0, 0.0, 0.0)


def channels_for(vehicle_type: str) -> tuple[str, ...]:
    """The output channel names of ``vehicle_type`` (``"heli"`` or ``"plane"``)."""
    if vehicle_type == "heli":
        return HELI_CHANNELS
    if vehicle_type == "plane":
        return PLANE_CHANNELS
    raise ValueError(f"unknown vehicle type {vehicle_type!r}; choose heli or plane")


@dataclass(frozen=True, slots=True)
class GpsReading:
    """The latest GPS solution.

    Attributes
    ----------
    time : float
        Epoch of the fix: the instant the solution refers to (s, same clock as
        :attr:`SensorFrame.time`). It reaches the flight code later by the receiver
        latency, which the estimator compensates by comparing with its own past
        estimate; for receivers that only give the arrival time, set
        ``GPS_DELAY_MS``. A new fix has a new time, so each is fused once.
    lat_deg, lon_deg : float
        WGS-84 degrees.
    alt_amsl : float
        Metres above mean sea level.
    vel_ned : (vn, ve, vd)
        m/s.
    fix_type : int
        GPS_FIX_TYPE (0/1 none, 2 2-D, 3 3-D and above).
    satellites : int
    hdop : float
    valid : bool
        False when the receiver reports no usable solution.
    """

    time: float = 0.0
    lat_deg: float = NAN
    lon_deg: float = NAN
    alt_amsl: float = NAN
    vel_ned: tuple[float, float, float] = (NAN, NAN, NAN)
    fix_type: int = 0
    satellites: int = 0
    hdop: float = 99.99
    valid: bool = False

    @property
    def usable(self) -> bool:
        """A 3-D fix with finite numbers."""
        return (self.valid and self.fix_type >= 3
                and _finite(self.lat_deg, self.lon_deg, self.alt_amsl)
                and _finite(*self.vel_ned))


@dataclass(frozen=True, slots=True)
class TruthSample:
    """The true vehicle state, passed only when the truth estimator is selected (tests).

    ``position_ned`` is relative to the simulation origin, whose geodetic position
    is ``origin`` (lat_deg, lon_deg, alt_amsl).
    """

    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    rates: tuple[float, float, float]
    origin: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class SensorFrame:
    """One sample of every sensor, taken at the control rate.

    Attributes
    ----------
    time : float
        Seconds since boot.
    gyro : (p, q, r)
        Body rates, rad/s.
    accel : (ax, ay, az)
        Specific force in body axes, m/s² (≈ (0, 0, −9.81) at rest, level).
    gps : GpsReading
    baro_alt : float
        Barometric altitude AMSL, m (``nan`` when unavailable).
    mag : (mx, my, mz)
        Magnetic field in body axes (any consistent unit; only direction is used).
    airspeed : float
        Indicated airspeed, m/s (plane only; ``nan`` when not fitted).
    battery_voltage, battery_current : float
        V and A.
    truth : TruthSample or None
        Only for the explicit truth pass-through estimator used in tests.
    """

    time: float
    gyro: tuple[float, float, float] = _ZERO3
    accel: tuple[float, float, float] = (0.0, 0.0, -9.81)
    gps: GpsReading = field(default_factory=GpsReading)
    baro_alt: float = NAN
    mag: tuple[float, float, float] = (NAN, NAN, NAN)
    airspeed: float = NAN
    battery_voltage: float = NAN
    battery_current: float = NAN
    truth: TruthSample | None = None


@dataclass(frozen=True, slots=True)
class ActuatorCommand:
    """Normalised outputs, in the order of :func:`channels_for` for the vehicle type.

    Attributes
    ----------
    channels : tuple of float
        Surfaces and cyclic −1…1, throttle 0…1.
    names : tuple of str
        What each channel drives.
    armed : bool
        Whether the outputs are live (the runner keeps throttle at zero otherwise).
    """

    channels: tuple[float, ...]
    names: tuple[str, ...]
    armed: bool = False

    def value(self, name: str) -> float:
        """The normalised value of channel ``name``."""
        return self.channels[self.names.index(name)]

    def pwm(self) -> tuple[int, ...]:
        """Servo pulse widths (µs) as SERVO_OUTPUT_RAW reports them."""
        # The log takes this every period: a list, not a generator, and no per-call lookups.
        return tuple([pwm_from_normalised(v, n in _UNIPOLAR) for v, n in zip(self.channels, self.names)])


def pwm_from_normalised(value: float, unipolar: bool = False) -> int:
    """1000…2000 µs for ``value`` in 0…1 (unipolar) or −1…1."""
    if not math.isfinite(value):
        return 0
    # Comparisons rather than min/max: called for every channel every period.
    if unipolar:
        return int(round(1000 + 1000 * (1.0 if value > 1.0 else (0.0 if value < 0.0 else value))))
    return int(round(1500 + 500 * (1.0 if value > 1.0 else (-1.0 if value < -1.0 else value))))


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)
