"""Three-axis magnetometer: the earth's field in body axes, and heading from it.

The earth field comes from declination ``D``, inclination ``I`` (dip, positive
down) and intensity ``F``: ``B_ned = F (cos I cos D, cos I sin D, sin I)``. The
sensor adds a constant hard-iron offset and white noise.

Disturbance options (off by default): a hard-iron offset that ramps from
``hard_iron_ramp_start`` at ``hard_iron_rate`` (T/s, e.g. a motor or battery
current warming up or a tool left near the compass), and a local anomaly (a
buried pipe, a steel roof) whose field ``anomaly_field`` (NED, T) at
``anomaly_position`` fades as ``exp(−(r/R)²)`` with distance ``r``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from sim.errors import SimConfigError
from sim.rigid_body import PN, QW
from sim.sensors._common import NormalStream, SampleClock, body_to_ned_matrix, rigid_state
from sim.validation import bounded, check_positive, validate_params

__all__ = ["MagConfig", "MagReading", "Mag", "earth_field_ned", "anomaly_field_ned", "heading_from_field"]


@dataclass(frozen=True)
class MagConfig:
    """Magnetometer model; field defaults are those near the default home (Zurich).

    Attributes
    ----------
    rate : float
        Sample rate (Hz), > 0.
    declination : float
        Angle of magnetic north east of true north (rad).
    inclination : float
        Dip below the horizontal (rad, positive in the northern hemisphere).
    intensity : float
        Total field strength (T).
    noise : float
        White noise per axis, 1σ (T).
    hard_iron : tuple of 3 floats
        Constant offset in body axes (T).
    hard_iron_rate : tuple of 3 floats
        Ramp of the offset, body axes (T/s), from ``hard_iron_ramp_start``.
    hard_iron_ramp_start : float
        When the ramp starts (s).
    anomaly_position : tuple of 3 floats
        Centre of a local anomaly, NED (m).
    anomaly_field : tuple of 3 floats
        Its field at the centre, NED (T); zeros = no anomaly.
    anomaly_radius : float
        Its 1/e radius R (m), > 0.
    """

    rate: float = bounded(100.0, 0.0, 1.0e4)
    declination: float = bounded(math.radians(3.0), -math.pi, math.pi)
    inclination: float = bounded(math.radians(63.5), -math.pi / 2, math.pi / 2)
    intensity: float = bounded(48.0e-6, 0.0, 1.0e-3)
    noise: float = bounded(3.0e-7, 0.0, 1.0e-3)
    hard_iron: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -1.0e-3, 1.0e-3)
    hard_iron_rate: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -1.0e-4, 1.0e-4)
    hard_iron_ramp_start: float = bounded(0.0, 0.0, 1.0e7)
    anomaly_position: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -1.0e6, 1.0e6)
    anomaly_field: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -1.0e-3, 1.0e-3)
    anomaly_radius: float = bounded(10.0, 0.0, 1.0e5)

    def __post_init__(self):
        validate_params(self)
        check_positive("rate", self.rate)
        check_positive("intensity", self.intensity)
        check_positive("anomaly_radius", self.anomaly_radius)
        for name in ("hard_iron", "hard_iron_rate", "anomaly_position", "anomaly_field"):
            if len(getattr(self, name)) != 3:
                raise SimConfigError(name, f"expected 3 values, got {len(getattr(self, name))}")


@dataclass(frozen=True, slots=True)
class MagReading:
    """One magnetometer sample.

    Attributes
    ----------
    time : float
        Sample time (s).
    field : tuple of 3 floats
        Magnetic field along body x, y, z (T).
    """

    time: float
    field: tuple[float, float, float]


def earth_field_ned(declination: float, inclination: float, intensity: float) -> tuple[float, float, float]:
    """Earth's magnetic field in NED (T) from declination, inclination (rad) and intensity (T)."""
    h = intensity * math.cos(inclination)
    return (h * math.cos(declination), h * math.sin(declination), intensity * math.sin(inclination))


def anomaly_field_ned(config: MagConfig, position_ned: Sequence[float]) -> tuple[float, float, float]:
    """The local anomaly's field (NED, T) at ``position_ned`` (m): Gaussian fall-off."""
    p, c = position_ned, config.anomaly_position
    r2 = (p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 + (p[2] - c[2]) ** 2
    k = math.exp(-r2 / (config.anomaly_radius * config.anomaly_radius))
    f = config.anomaly_field
    return f[0] * k, f[1] * k, f[2] * k


def heading_from_field(field_body: Sequence[float], roll: float = 0.0, pitch: float = 0.0,
                       declination: float = 0.0) -> float:
    """Tilt-compensated heading (rad, in (−π, π]) from a body-axis field.

    The field is levelled with ``roll`` and ``pitch`` (rad), giving the magnetic
    heading; adding ``declination`` turns it into a true heading.
    """
    mx, my, mz = field_body
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    xh = mx * cp + (my * sr + mz * cr) * sp
    yh = my * cr - mz * sr
    psi = math.atan2(-yh, xh) + declination
    return math.atan2(math.sin(psi), math.cos(psi))


class Mag:
    """Seeded magnetometer model.

    Parameters
    ----------
    config : MagConfig, optional
    seed : int, SeedSequence, Generator or None
    """

    def __init__(self, config: MagConfig | None = None, seed: Any = None):
        self.config = MagConfig() if config is None else config
        c = self.config
        self.field_ned = earth_field_ned(c.declination, c.inclination, c.intensity)
        self._noise = NormalStream(seed)
        self._clock = SampleClock(c.rate)
        self._last: MagReading | None = None
        self._hard_iron_ramp = any(c.hard_iron_rate)
        self._anomaly = any(c.anomaly_field)

    def read(self, time: float, state: Any) -> MagReading:
        """Reading at ``time`` (s); the held sample between samples."""
        if not self._clock.due(time):
            return self._last
        c, z = self.config, self._noise.next
        s = rigid_state(state)
        rot = body_to_ned_matrix(s[QW], s[QW + 1], s[QW + 2], s[QW + 3])
        bn, be, bd = self.field_ned
        hi = c.hard_iron
        if self._hard_iron_ramp and time > c.hard_iron_ramp_start:
            ramp = time - c.hard_iron_ramp_start
            hi = tuple(h + rate * ramp for h, rate in zip(hi, c.hard_iron_rate))
        if self._anomaly:
            an, ae, ad = anomaly_field_ned(c, (s[PN], s[PN + 1], s[PN + 2]))
            bn, be, bd = bn + an, be + ae, bd + ad
        # Body field = Rᵀ B_ned (columns of R).
        r0, r1, r2 = rot
        field = (r0[0] * bn + r1[0] * be + r2[0] * bd + hi[0] + c.noise * z(),
                 r0[1] * bn + r1[1] * be + r2[1] * bd + hi[1] + c.noise * z(),
                 r0[2] * bn + r1[2] * be + r2[2] * bd + hi[2] + c.noise * z())
        self._last = MagReading(time, field)
        return self._last
