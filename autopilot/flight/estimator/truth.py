"""Truth-plus-noise pass-through estimator: an explicit test option, never the default.

It reads :attr:`SensorFrame.truth` (filled by the runner only when this
estimator is selected) and adds seeded Gaussian noise, so controller tests can
be run without estimator error.
"""

from __future__ import annotations

import math
import random

from autopilot.flight.estimator.base import Health, NavState
from autopilot.flight.geo import GeoReference
from autopilot.flight.vecmath import dcm_from_quat, euler_from_quat, quat_from_euler, rotate_inverse
from autopilot.hal import SensorFrame

__all__ = ["TruthEstimator"]


class TruthEstimator:
    """Passes the true state through with optional noise.

    Parameters
    ----------
    position_noise, velocity_noise, attitude_noise : float
        Standard deviations (m, m/s, rad) of white noise added each frame.
    seed : int
    """

    def __init__(self, position_noise: float = 0.0, velocity_noise: float = 0.0,
                 attitude_noise: float = 0.0, seed: int = 0):
        self._sigma = (position_noise, velocity_noise, attitude_noise)
        self._seed = seed
        self.reset()

    @property
    def state(self) -> NavState:
        return self._state

    def reset(self) -> None:
        self._rng = random.Random(self._seed)
        self._origin: GeoReference | None = None
        self._state = NavState(
            time=0.0, position_ned=(0.0, 0.0, 0.0), velocity_ned=(0.0, 0.0, 0.0),
            quaternion=(1.0, 0.0, 0.0, 0.0), roll=0.0, pitch=0.0, yaw=0.0, rates=(0.0, 0.0, 0.0),
            accel_ned=(0.0, 0.0, 0.0), dcm=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            airspeed=math.nan, origin=None, health=Health(False, False, "no truth data"),
        )

    def update(self, frame: SensorFrame, dt: float) -> NavState:
        truth = frame.truth
        if truth is None:
            raise ValueError("TruthEstimator needs SensorFrame.truth (select it in the runner)")
        if self._origin is None:
            self._origin = GeoReference(*truth.origin)
        sp, sv, sa = self._sigma
        g = self._rng.gauss
        pos = tuple(x + (g(0.0, sp) if sp else 0.0) for x in truth.position_ned)
        vel = tuple(x + (g(0.0, sv) if sv else 0.0) for x in truth.velocity_ned)
        roll, pitch, yaw = euler_from_quat(truth.quaternion)
        if sa:
            roll, pitch, yaw = roll + g(0.0, sa), pitch + g(0.0, sa), yaw + g(0.0, sa)
        q = quat_from_euler(roll, pitch, yaw)
        dcm = dcm_from_quat(q)
        if dt > 0.0:
            prev = self._state.velocity_ned
            acc = tuple((vel[i] - prev[i]) / dt for i in range(3))
        else:
            acc = (0.0, 0.0, 0.0)
        airspeed = frame.airspeed
        if not math.isfinite(airspeed):
            body = rotate_inverse(dcm, vel)
            airspeed = body[0]
        self._state = NavState(
            time=frame.time, position_ned=pos, velocity_ned=vel, quaternion=q, roll=roll,
            pitch=pitch, yaw=yaw, rates=truth.rates, accel_ned=acc, dcm=dcm, airspeed=airspeed,
            origin=self._origin, health=Health(True, True, ""),
        )
        return self._state
