"""Three-axis gyroscope and accelerometer (MEMS-class IMU).

The accelerometer measures specific force, the non-gravitational acceleration,
in body axes: ``f = a − g`` with ``a = v̇_body + ω × v_body`` the inertial
acceleration taken from the state derivative. Resting level it reads
``(0, 0, −g)``. Each axis adds white noise (given as a density), a turn-on bias
and a bias random walk, then saturates at the sensor range. The IMU samples at
``rate`` and holds its last sample between samples.

Options for realism beyond the white-noise model a Kalman filter assumes (all
off by default):

* coloured noise: a first-order Gauss–Markov term per axis (``*_colored_sigma``,
  ``*_colored_tau``), e.g. thermal or flexible-mount errors correlated over seconds;
* bias drift: a deterministic bias ramp (``*_bias_drift``, per axis per second),
  as a sensor warming up after power-on;
* vibration: sinusoids at ``vibration_frequency`` (the main rotor, 25 Hz at
  1500 rpm, by default) with per-axis amplitudes, plus optional harmonics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sim.errors import SimConfigError
from sim.rigid_body import GRAVITY, P, QW, U
from sim.sensors._common import (
    GaussMarkov, NormalStream, SampleClock, body_to_ned_matrix, extra_stream, rigid_state,
)
from sim.validation import bounded, check_positive, validate_params

__all__ = ["ImuConfig", "ImuReading", "Imu", "vibration_waveform"]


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
    gyro_colored_sigma, accel_colored_sigma : float
        Stationary 1σ of the Gauss–Markov (coloured) noise (rad/s, m/s²); 0 = off.
    gyro_colored_tau, accel_colored_tau : float
        Its correlation time (s), > 0.
    gyro_bias_drift, accel_bias_drift : tuple of 3 floats
        Deterministic bias ramp per axis (rad/s², m/s³).
    vibration_frequency : float
        Fundamental vibration frequency (Hz): 25 Hz = a main rotor at 1500 rpm.
    vibration_accel, vibration_gyro : tuple of 3 floats
        Vibration amplitude per axis (m/s², rad/s); zeros = off.
    vibration_harmonics : tuple of floats
        Relative amplitudes of the 2nd, 3rd, … harmonics (a 2-blade rotor's 2/rev is
        typically the strongest); empty = the fundamental only.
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
    gyro_colored_sigma: float = bounded(0.0, 0.0, 1.0)
    gyro_colored_tau: float = bounded(1.0, 0.0, 1.0e5)
    accel_colored_sigma: float = bounded(0.0, 0.0, 10.0)
    accel_colored_tau: float = bounded(1.0, 0.0, 1.0e5)
    gyro_bias_drift: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -1.0, 1.0)
    accel_bias_drift: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), -10.0, 10.0)
    vibration_frequency: float = bounded(25.0, 0.0, 1.0e4)
    vibration_accel: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), 0.0, 100.0)
    vibration_gyro: tuple[float, float, float] = bounded((0.0, 0.0, 0.0), 0.0, 10.0)
    vibration_harmonics: tuple[float, ...] = bounded((), 0.0, 10.0)

    def __post_init__(self):
        validate_params(self)
        for name in ("rate", "gyro_range", "accel_range", "gyro_colored_tau", "accel_colored_tau",
                     "vibration_frequency"):
            check_positive(name, getattr(self, name))
        for name in ("position_body", "gyro_bias_drift", "accel_bias_drift", "vibration_accel",
                     "vibration_gyro"):
            if len(getattr(self, name)) != 3:
                raise SimConfigError(name, f"expected 3 values, got {len(getattr(self, name))}")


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
        # Per-sample white-noise σ (gyro, accel) and bias-walk steps (gyro, accel): fixed by the rate.
        period = self._clock.period
        self._scales = (c.gyro_noise_density / math.sqrt(period), c.accel_noise_density / math.sqrt(period),
                        c.gyro_bias_random_walk * math.sqrt(period), c.accel_bias_random_walk * math.sqrt(period))
        self.gyro_bias = [c.gyro_bias_sigma * z() for _ in range(3)]
        self.accel_bias = [c.accel_bias_sigma * z() for _ in range(3)]
        self._last: ImuReading | None = None
        extra = extra_stream(self._noise)
        self._gyro_gm = GaussMarkov(c.gyro_colored_sigma, c.gyro_colored_tau, extra) \
            if c.gyro_colored_sigma > 0.0 else None
        self._accel_gm = GaussMarkov(c.accel_colored_sigma, c.accel_colored_tau, extra) \
            if c.accel_colored_sigma > 0.0 else None
        self._vibrating = any(c.vibration_accel) or any(c.vibration_gyro)
        # Random but fixed phases per axis: the axes do not vibrate in lockstep.
        self._phases = [2.0 * math.pi * extra.rng.random() for _ in range(6)] if self._vibrating else []
        self._drifting = any(c.gyro_bias_drift) or any(c.accel_bias_drift)
        self._realism = self._gyro_gm is not None or self._accel_gm is not None or self._vibrating \
            or self._drifting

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
        sg, sa, kg, ka = self._scales
        gb, ab = self.gyro_bias, self.accel_bias
        gr, ar = c.gyro_range, c.accel_range
        # Written out per axis (not comprehensions): this runs at the IMU rate.
        # The draw order (gyro x, y, z, then accel x, y, z) is the seeded stream's.
        gyro = [p + gb[0] + sg * z(), q + gb[1] + sg * z(), r + gb[2] + sg * z()]
        accel = [fx + ab[0] + sa * z(), fy + ab[1] + sa * z(), fz + ab[2] + sa * z()]
        if self._realism:
            self._add_realism(time, period, gyro, accel)
        gyro = (_clip(gyro[0], gr), _clip(gyro[1], gr), _clip(gyro[2], gr))
        accel = (_clip(accel[0], ar), _clip(accel[1], ar), _clip(accel[2], ar))
        # Bias random walk over one sample period, for the next sample.
        for i in range(3):
            gb[i] += kg * z()
            ab[i] += ka * z()
        self._last = ImuReading(time, gyro, accel)
        return self._last

    def _add_realism(self, time: float, period: float, gyro: list, accel: list) -> None:
        """Add the optional coloured noise, bias ramp and vibration in place."""
        c = self.config
        if self._gyro_gm is not None:
            for i, v in enumerate(self._gyro_gm.step(period)):
                gyro[i] += v
        if self._accel_gm is not None:
            for i, v in enumerate(self._accel_gm.step(period)):
                accel[i] += v
        if self._drifting:
            for i in range(3):
                gyro[i] += c.gyro_bias_drift[i] * time
                accel[i] += c.accel_bias_drift[i] * time
        if self._vibrating:
            w = 2.0 * math.pi * c.vibration_frequency * time
            ph = self._phases
            for i in range(3):
                accel[i] += c.vibration_accel[i] * vibration_waveform(w + ph[i], c.vibration_harmonics)
                gyro[i] += c.vibration_gyro[i] * vibration_waveform(w + ph[3 + i], c.vibration_harmonics)


def vibration_waveform(phase: float, harmonics: tuple[float, ...] = ()) -> float:
    """``sin φ + Σ h_k sin((k+2) φ)``: a periodic vibration with its harmonics."""
    v = math.sin(phase)
    for k, h in enumerate(harmonics):
        v += h * math.sin((k + 2) * phase)
    return v


def _clip(x: float, limit: float) -> float:
    return limit if x > limit else (-limit if x < -limit else x)
