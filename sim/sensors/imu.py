"""Three-axis gyroscope and accelerometer (MEMS-class IMU).

The accelerometer measures specific force, the non-gravitational acceleration,
in body axes: ``f = a − g`` with ``a = v̇_body + ω × v_body`` the inertial
acceleration taken from the state derivative. Resting level it reads
``(0, 0, −g)``. Each axis adds white noise (given as a density), a turn-on bias
and a bias random walk, then saturates at the sensor range. The IMU samples at
``rate`` and holds its last sample between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sim.errors import SimConfigError
from sim.rigid_body import GRAVITY, P, QW, U
from sim.sensors._common import NormalStream, SampleClock, body_to_ned_matrix, rigid_state
from sim.validation import bounded, check_positive, validate_params

__all__ = ["ImuConfig", "ImuReading", "Imu"]


@dataclass(frozen=True)
class ImuConfig:
    """IMU error model; defaults are a low-cost autopilot IMU (ICM-20xxx class).

    Attributes
    ----------
    rate : float
        Sample rate (Hz), > 0.
    gyro_noise_density : float
        Rate noise density (rad/s/√Hz); per-sample σ is ``density · √rate``.
    gyro_bias_sigma : float
        Standard deviation of the turn-on rate bias (rad/s).
    gyro_bias_random_walk : float
        Rate bias random walk (rad/s/√s).
    accel_noise_density : float
        Acceleration noise density (m/s²/√Hz).
    accel_bias_sigma : float
        Standard deviation of the turn-on accelerometer bias (m/s²).
    accel_bias_random_walk : float
        Accelerometer bias random walk (m/s²/√s).
    gyro_range, accel_range : float
        Saturation (rad/s, m/s²): ±2000 °/s and ±16 g by default.
    position_body : tuple of 3 floats
        Sensor position relative to the centre of mass, body axes (m); adds
        the ``ω̇ × r + ω × (ω × r)`` terms to the specific force.
    """

    rate: float = bounded(400.0, 0.0, 1.0e5)
    gyro_noise_density: float = bounded(1.5e-4, 0.0, 1.0)
    gyro_bias_sigma: float = bounded(3.5e-3, 0.0, 1.0)
    gyro_bias_random_walk: float = bounded(2.0e-5, 0.0, 1.0)
    accel_noise_density: float = bounded(2.5e-3, 0.0, 10.0)
    accel_bias_sigma: float = bounded(0.05, 0.0, 10.0)
    accel_bias_random_walk: float = bounded(2.0e-4, 0.0, 10.0)
    gyro_range: float = bounded(math.radians(2000.0), 0.0, 1.0e3)
    accel_range: float = bounded(16.0 * 9.80665, 0.0, 1.0e4)
    position_body: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -100.0, 100.0)

    def __post_init__(self):
        validate_params(self)
        for name in ("rate", "gyro_range", "accel_range"):
            check_positive(name, getattr(self, name))
        if len(self.position_body) != 3:
            raise SimConfigError("position_body", f"expected 3 values, got {len(self.position_body)}")


@dataclass(frozen=True, slots=True)
class ImuReading:
    """One IMU sample.

    Attributes
    ----------
    time : float
        Sample time (s).
    gyro : tuple of 3 floats
        Body rates p, q, r (rad/s).
    accel : tuple of 3 floats
        Specific force along body x, y, z (m/s²).
    """

    time: float
    gyro: tuple[float, float, float]
    accel: tuple[float, float, float]


class Imu:
    """Seeded IMU model.

    Parameters
    ----------
    config : ImuConfig, optional
    seed : int, SeedSequence, Generator or None
    """

    def __init__(self, config: ImuConfig | None = None, seed: Any = None):
        self.config = ImuConfig() if config is None else config
        self._noise = NormalStream(seed)
        self._clock = SampleClock(self.config.rate)
        c, z = self.config, self._noise.next
        self.gyro_bias = [c.gyro_bias_sigma * z() for _ in range(3)]
        self.accel_bias = [c.accel_bias_sigma * z() for _ in range(3)]
        self._last: ImuReading | None = None

    def read(self, time: float, state: Any, state_dot: Any) -> ImuReading:
        """Reading at ``time`` (s) from the true state and its time derivative.

        Returns the held sample when called faster than ``rate``.
        """
        if not self._clock.due(time):  # always due on the first call
            return self._last
        c, z = self.config, self._noise.next
        s = rigid_state(state)
        d = rigid_state(state_dot)
        u, v, w = s[U], s[U + 1], s[U + 2]
        p, q, r = s[P], s[P + 1], s[P + 2]
        rot = body_to_ned_matrix(s[QW], s[QW + 1], s[QW + 2], s[QW + 3])
        # Specific force = inertial acceleration − gravity, in body axes.
        fx = d[U] + (q * w - r * v) - GRAVITY * rot[2][0]
        fy = d[U + 1] + (r * u - p * w) - GRAVITY * rot[2][1]
        fz = d[U + 2] + (p * v - q * u) - GRAVITY * rot[2][2]
        rx, ry, rz = c.position_body
        if rx or ry or rz:
            pd, qd, rd = d[P], d[P + 1], d[P + 2]
            cx, cy, cz = q * rz - r * ry, r * rx - p * rz, p * ry - q * rx  # ω × r
            fx += qd * rz - rd * ry + q * cz - r * cy
            fy += rd * rx - pd * rz + r * cx - p * cz
            fz += pd * ry - qd * rx + p * cy - q * cx
        period = self._clock.period
        sg = c.gyro_noise_density / math.sqrt(period)
        sa = c.accel_noise_density / math.sqrt(period)
        gb, ab = self.gyro_bias, self.accel_bias
        gr, ar = c.gyro_range, c.accel_range
        gyro = tuple(_clip(x + gb[i] + sg * z(), gr) for i, x in enumerate((p, q, r)))
        accel = tuple(_clip(x + ab[i] + sa * z(), ar) for i, x in enumerate((fx, fy, fz)))
        # Bias random walk over one sample period, for the next sample.
        kg = c.gyro_bias_random_walk * math.sqrt(period)
        ka = c.accel_bias_random_walk * math.sqrt(period)
        for i in range(3):
            gb[i] += kg * z()
            ab[i] += ka * z()
        self._last = ImuReading(time, gyro, accel)
        return self._last


def _clip(x: float, limit: float) -> float:
    return limit if x > limit else (-limit if x < -limit else x)
