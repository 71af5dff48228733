"""Three-axis magnetometer: the earth's field in body axes, and heading from it.

The earth field comes from declination ``D``, inclination ``I`` (dip, positive
down) and intensity ``F``: ``B_ned = F (cos I cos D, cos I sin D, sin I)``. The
sensor adds a constant hard-iron offset and white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from sim.errors import SimConfigError
from sim.rigid_body import QW
from sim.sensors._common import NormalStream, SampleClock, body_to_ned_matrix, rigid_state
from sim.validation import bounded, check_positive, validate_params

__all__ = ["MagConfig", "MagReading", "Mag", "earth_field_ned", "heading_from_field"]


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
    """

    rate: float = bounded(100.0, 0.0, 1.0e4)
    declination: float = bounded(math.radians(3.0), -math.pi, math.pi)
    inclination: float = bounded(math.radians(63.5), -math.pi / 2, math.pi / 2)
    intensity: float = bounded(48.0e-6, 0.0, 1.0e-3)
    noise: float = bounded(3.0e-7, 0.0, 1.0e-3)
    hard_iron: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -1.0e-3, 1.0e-3)

    def __post_init__(self):
        validate_params(self)
        check_positive("rate", self.rate)
        check_positive("intensity", self.intensity)
        if len(self.hard_iron) != 3:
            raise SimConfigError("hard_iron", f"expected 3 values, got {len(self.hard_iron)}")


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

    def read(self, time: float, state: Any) -> MagReading:
        """Reading at ``time`` (s); the held sample between samples."""
        if not self._clock.due(time):
            return self._last
        c, z = self.config, self._noise.next
        s = rigid_state(state)
        rot = body_to_ned_matrix(s[QW], s[QW + 1], s[QW + 2], s[QW + 3])
        bn, be, bd = self.field_ned
        hi = c.hard_iron
        # Body field = Rᵀ B_ned (columns of R).
        field = tuple(rot[0][i] * bn + rot[1][i] * be + rot[2][i] * bd + hi[i] + c.noise * z() for i in range(3))
        self._last = MagReading(time, field)
        return self._last
