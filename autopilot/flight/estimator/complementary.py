"""A complementary-filter navigation estimator on IMU, GPS, barometer and magnetometer.

Attitude (as ArduPilot's DCM and Mahony's filter): the quaternion is integrated
from the gyro; the measured specific force is compared with the one expected
from gravity and the centripetal acceleration (so steady turns do not tilt the
estimate), the magnetometer heading with the declination, and the errors feed a
proportional correction plus an integral that learns the gyro bias.

Position and velocity (as ArduPilot's third-order inertial-navigation filter,
with GPS velocity added): the accelerometer, rotated to NED with gravity
removed, is integrated at the frame rate; each GPS fix corrects position,
velocity and an accelerometer bias (body axes). Height uses the barometer,
calibrated against GPS altitude when the origin is set. Each fix is compared
with the estimate of ``GPS_DELAY_MS`` ago so receiver latency does not bias a
moving vehicle.

Non-finite readings are rejected sample by sample; health reports which part
is unusable and why.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from autopilot.flight.estimator.base import EstimatorReport, Health, NavState, flags_from_health
from autopilot.flight.estimator.common import (
    GRAVITY, baro_offset, centripetal_ned, compass_heading_error, estimate_at,
    expected_specific_force, finite3, gps_rejection, level_attitude,
)
from autopilot.flight.geo import GeoReference
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import (
    clamp, cross3, dcm_from_quat, euler_from_quat, norm3, quat_from_euler,
    quat_integrate, rotate, rotate_inverse,
)
from autopilot.hal import SensorFrame
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

__all__ = [
    "AhrsParams", "InavParams", "GpsParams", "CompassParams",
    "ESTIMATOR_PARAMS", "ComplementaryEstimator",
]

ALIGN_TIME = 2.0        # s of fast-gain alignment after the first IMU sample
ALIGN_GAIN = 10.0       # attitude gain multiplier during alignment
IMU_TIMEOUT = 0.5       # s of bad IMU samples before attitude is declared unhealthy
GPS_TIMEOUT = 1.0       # s without a usable fix before position is unhealthy
BARO_TIMEOUT = 0.5      # s without baro before GPS altitude is used for height
GATE_RESETS = 5         # consecutive gated fixes before the filter resets to GPS
MAX_BIAS_RATE = 0.1     # rad/s, gyro-bias estimate limit
MAX_ACCEL_BIAS = 1.0    # m/s², accelerometer-bias estimate limit
GPS_ACC_TIMEOUT = 0.5   # s: GPS-derived acceleration older than this falls back to ω × v
GPS_ACC_FILTER = 0.5    # weight of a new GPS velocity difference in the acceleration estimate


@dataclass(frozen=True)
class AhrsParams:
    """Attitude filter gains (``AHRS_*``)."""

    rp_p: float
    yaw_p: float
    gyro_i: float
    acc_comp: float
    vel_p: float


@dataclass(frozen=True)
class InavParams:
    """Inertial-navigation filter time constants and gains (``INAV_*``)."""

    tc_xy: float
    tc_z: float
    vel_gain: float
    bias_gain: float
    gate: float


@dataclass(frozen=True)
class GpsParams:
    """GPS receiver settings (``GPS_*``)."""

    delay_ms: float


@dataclass(frozen=True)
class CompassParams:
    """Compass settings (``COMPASS_*``)."""

    use: int
    dec: float


ESTIMATOR_PARAMS = (
    param_group(
        "AHRS_",
        ParamSpec("RP_P", 0.1, "1/s", (0.0, 2.0), increment=0.05,
                  description="Roll/pitch correction gain from the accelerometers"),
        ParamSpec("YAW_P", 0.3, "1/s", (0.05, 2.0), increment=0.05,
                  description="Yaw correction gain from the compass"),
        ParamSpec("GYRO_I", 0.05, "1/s", (0.0, 0.5), increment=0.005, user="Advanced",
                  description="Integral gain learning the gyro bias"),
        ParamSpec("VEL_P", 0.03, "s/m", (0.0, 1.0), increment=0.01,
                  description="Roll/pitch correction from GPS velocity innovations (rad/s per m/s)"),
        ParamSpec("ACC_COMP", 1.0, "", (0.0, 1.0), increment=0.1, user="Advanced",
                  description="Weight of the centripetal acceleration in the gravity reference"),
    ),
    param_group(
        "INAV_",
        ParamSpec("TC_XY", 4.0, "s", (0.5, 10.0), increment=0.1,
                  description="Horizontal position filter time constant (GPS weight)"),
        ParamSpec("TC_Z", 2.0, "s", (0.5, 10.0), increment=0.1,
                  description="Vertical position filter time constant (baro weight)"),
        ParamSpec("VEL_GAIN", 0.7, "1/s", (0.0, 10.0), increment=0.1, user="Advanced",
                  description="GPS velocity correction gain"),
        ParamSpec("BIAS_GAIN", 0.05, "1/s", (0.0, 2.0), increment=0.05, user="Advanced",
                  description="Accelerometer bias learning gain from GPS velocity"),
        ParamSpec("GATE", 10.0, "m", (1.0, 100.0), increment=1.0, user="Advanced",
                  description="GPS position innovation gate; larger errors are rejected"),
    ),
    param_group(
        "GPS_",
        ParamSpec("DELAY_MS", 0, "ms", (0, 250), type=ParamType.INT16, increment=10,
                  user="Advanced", description="GPS solution latency compensated by the estimator"),
    ),
    param_group(
        "COMPASS_",
        ParamSpec("USE", 1, "", type=ParamType.INT8, values={0: "Disabled", 1: "Enabled"},
                  description="Use the compass for yaw"),
        ParamSpec("DEC", 0.0, "rad", (-math.pi, math.pi), increment=0.01,
                  description="Magnetic declination (east positive)"),
    ),
)


class ComplementaryEstimator:
    """The default estimator (see the module docstring).

    Parameters
    ----------
    params : ParamStore
        Must hold :data:`ESTIMATOR_PARAMS`.
    rate : float
        Frame rate (Hz), used to size the latency history.
    """

    def __init__(self, params: ParamStore, rate: float = 100.0):
        self._ahrs = BoundParams(params, AhrsParams, "AHRS_")
        self._inav = BoundParams(params, InavParams, "INAV_")
        self._gps = BoundParams(params, GpsParams, "GPS_")
        self._compass = BoundParams(params, CompassParams, "COMPASS_")
        self._history_len = int(rate * 0.3) + 2
        self.reset()

    # -- public -----------------------------------------------------------
    @property
    def state(self) -> NavState:
        return self._state

    @property
    def report(self) -> EstimatorReport:
        """Flags from the health, and the GPS position innovation over its gate."""
        h = self._state.health
        return EstimatorReport(
            kind="complementary",
            flags=flags_from_health(h, self._q is not None, self._origin is not None, self._gated > 0),
            pos_horiz_ratio=self._pos_ratio)

    def reset(self) -> None:
        self._pos_ratio = 0.0
        self._q: tuple[float, float, float, float] | None = None
        self._align_start = None
        self._gyro_corr = [0.0, 0.0, 0.0]  # integral term (minus the gyro bias)
        self._pos = [0.0, 0.0, 0.0]
        self._vel = [0.0, 0.0, 0.0]
        self._accel_bias = [0.0, 0.0, 0.0]  # body axes
        self._origin: GeoReference | None = None
        self._baro_offset: float | None = None
        self._baro_samples: list[float] = []
        self._last_fix_time = -math.inf
        self._gated = 0
        self._imu_bad_since: float | None = None
        self._last_gyro = (0.0, 0.0, 0.0)
        self._last_accel = (0.0, 0.0, -GRAVITY)
        self._history: deque = deque(maxlen=self._history_len)
        self._rejected = ""
        self._now = 0.0
        self._spread = ([0.0] * 3, [0.0] * 3, [0.0] * 3)
        self._spread_left = 0.0
        self._tilt = (0.0, 0.0)
        self._tilt_left = 0.0
        self._last_baro_time = -math.inf
        self._gps_acc = (0.0, 0.0, 0.0)
        self._gps_acc_time = -math.inf
        self._prev_fix: tuple[float, tuple[float, float, float]] | None = None
        self._state = NavState(
            time=0.0, position_ned=(0.0, 0.0, 0.0), velocity_ned=(0.0, 0.0, 0.0),
            quaternion=(1.0, 0.0, 0.0, 0.0), roll=0.0, pitch=0.0, yaw=0.0,
            rates=(0.0, 0.0, 0.0), accel_ned=(0.0, 0.0, 0.0),
            dcm=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), airspeed=math.nan,
            origin=None, health=Health(False, False, "estimator not initialised"),
        )

    def update(self, frame: SensorFrame, dt: float) -> NavState:
        """Fuse one frame; returns the new :class:`NavState`."""
        t = frame.time
        self._now = t
        gyro, accel = frame.gyro, frame.accel
        imu_ok = finite3(gyro) and finite3(accel) and dt > 0.0 and math.isfinite(dt)
        if imu_ok:
            self._imu_bad_since = None
            self._last_gyro, self._last_accel = gyro, accel
        else:
            if self._imu_bad_since is None:
                self._imu_bad_since = t
            gyro, accel = self._last_gyro, self._last_accel  # coast on the last good sample
            if not (dt > 0.0 and math.isfinite(dt)):
                dt = 0.0
        if self._q is None:
            if imu_ok:
                self._q = self._initial_attitude(accel, frame.mag)
                self._align_start = t
            return self._publish(frame, gyro)

        self._update_attitude(t, gyro, accel, frame.mag, dt)
        dcm = dcm_from_quat(self._q)
        self._predict(dcm, accel, dt)
        self._fuse_baro(frame.baro_alt, dt)
        self._fuse_gps(frame, dcm)
        self._history.append((t, tuple(self._pos), tuple(self._vel)))
        return self._publish(frame, gyro, dcm)

    # -- attitude ---------------------------------------------------------
    def _initial_attitude(self, accel, mag):
        compass = self._compass.value
        roll, pitch, yaw = level_attitude(accel, mag, compass.use, compass.dec, min_horizontal=1e-9)
        return quat_from_euler(roll, pitch, 0.0 if yaw is None else yaw)

    def _update_attitude(self, t, gyro, accel, mag, dt):
        ahrs = self._ahrs.value
        gain = ALIGN_GAIN if t - self._align_start < ALIGN_TIME else 1.0
        dcm = dcm_from_quat(self._q)
        f_ned = rotate(dcm, accel)
        # Expected specific force: gravity plus the centripetal acceleration ω × v
        # of the current motion (steady turns), as ArduPilot's DCM compensates it.
        g = ahrs.acc_comp
        if t - self._gps_acc_time < GPS_ACC_TIMEOUT:
            # Linear acceleration from GPS velocity differences (as ArduPilot's DCM):
            # a take-off roll or a speed change is not mistaken for a tilt.
            cen = self._gps_acc
        else:
            wc = (gyro[0] + self._gyro_corr[0], gyro[1] + self._gyro_corr[1], gyro[2] + self._gyro_corr[2])
            cen = centripetal_ned(dcm, wc, self._vel)
        expected = expected_specific_force(cen, g)
        nf, ne = norm3(f_ned), norm3(expected)
        cn = ce = cd = 0.0
        if nf > 1e-6 and ne > 1e-6:
            # Trust the accelerometers less the further their magnitude is from the
            # expected one (manoeuvres the GPS acceleration did not capture).
            weight = clamp(1.0 - abs(nf - ne) / (0.5 * GRAVITY), 0.0, 1.0)
            e = cross3(f_ned, expected)
            k = gain * ahrs.rp_p * weight / (nf * ne)
            cn, ce, cd = k * e[0], k * e[1], k * e[2]
        if self._tilt_left > 0.0 and dt > 0.0:
            # GPS-velocity aiding: an INS velocity drifting from the GPS betrays a tilt
            # error (the only tilt information while accelerating: a rotor's thrust
            # stays along the shaft, so the accelerometers alone always read "level").
            self._tilt_left -= dt
            cn += self._tilt[0]
            ce += self._tilt[1]
        if self._compass.value.use and finite3(mag):
            err = compass_heading_error(dcm, mag, self._compass.value.dec, 1e-9)
            if err is not None:
                cd += gain * ahrs.yaw_p * err
        corr = rotate_inverse(dcm, (cn, ce, cd))
        gi = self._gyro_corr
        if gain == 1.0 and dt > 0.0:
            for i in range(3):
                gi[i] = clamp(gi[i] + ahrs.gyro_i * corr[i] * dt, -MAX_BIAS_RATE, MAX_BIAS_RATE)
        self._q = quat_integrate(self._q, gyro[0] + gi[0] + corr[0], gyro[1] + gi[1] + corr[1],
                                 gyro[2] + gi[2] + corr[2], dt)

    # -- position ---------------------------------------------------------
    def _predict(self, dcm, accel, dt):
        b = self._accel_bias
        a = rotate(dcm, (accel[0] - b[0], accel[1] - b[1], accel[2] - b[2]))
        a = (a[0], a[1], a[2] + GRAVITY)
        self._acc_now = a
        p, v = self._pos, self._vel
        for i in range(3):
            p[i] += (v[i] + 0.5 * a[i] * dt) * dt
            v[i] += a[i] * dt
        if self._spread_left > 0.0 and dt > 0.0:
            h = min(dt, self._spread_left)
            self._spread_left -= h
            dp, dv, db = self._spread
            for i in range(3):
                p[i] += dp[i] * h
                v[i] += dv[i] * h
            self._correct_bias((db[0] * h, db[1] * h, db[2] * h))

    def _fuse_baro(self, baro_alt, dt):
        if not math.isfinite(baro_alt) or self._origin is None:
            return
        self._last_baro_time = self._now
        self._baro_offset = baro_offset(self._baro_samples, self._baro_offset, baro_alt,
                                        self._origin.alt_amsl, self._pos[2])
        tc = self._inav.value.tc_z
        z_meas = self._origin.alt_amsl - (baro_alt - self._baro_offset)
        err = z_meas - self._pos[2]
        self._pos[2] += 3.0 / tc * err * dt
        self._vel[2] += 3.0 / (tc * tc) * err * dt
        self._correct_bias((0.0, 0.0, -err / (tc * tc * tc) * dt))

    def _fuse_gps(self, frame: SensorFrame, dcm):
        gps = frame.gps
        if gps.time <= self._last_fix_time:
            return
        if not gps.usable:
            self._rejected = gps_rejection(gps)
            return
        interval = gps.time - self._last_fix_time
        self._last_fix_time = gps.time
        vel = gps.vel_ned
        if self._prev_fix is not None and 0.0 < gps.time - self._prev_fix[0] <= 1.0:
            dt_fix, pv = gps.time - self._prev_fix[0], self._prev_fix[1]
            a_old, w = self._gps_acc, GPS_ACC_FILTER
            if self._now - self._gps_acc_time > GPS_ACC_TIMEOUT:
                w = 1.0
            self._gps_acc = tuple((1.0 - w) * a_old[i] + w * (vel[i] - pv[i]) / dt_fix for i in range(3))
            self._gps_acc_time = self._now
        self._prev_fix = (gps.time, tuple(vel))
        if self._origin is None:
            self._origin = GeoReference(gps.lat_deg, gps.lon_deg, gps.alt_amsl)
            self._pos = [0.0, 0.0, 0.0]
            self._vel = list(vel)
            self._history.clear()
            return
        fix = self._origin.to_ned(gps.lat_deg, gps.lon_deg, gps.alt_amsl)
        past_p, past_v = estimate_at(self._history, frame.time - self._gps.value.delay_ms * 1e-3,
                                     (self._pos, self._vel))
        ep = (fix[0] - past_p[0], fix[1] - past_p[1])
        ev = (vel[0] - past_v[0], vel[1] - past_v[1], vel[2] - past_v[2])
        inav = self._inav.value
        self._pos_ratio = math.hypot(*ep) / inav.gate
        if math.hypot(*ep) > inav.gate:
            self._gated += 1
            if self._gated < GATE_RESETS:
                self._rejected = f"GPS innovation {math.hypot(*ep):.1f} m beyond gate"
                return
            # Persistently far apart: trust the GPS (ArduPilot resets to it too).
            self._pos[0], self._pos[1] = fix[0], fix[1]
            self._vel = list(vel)
            self._gated = 0
            self._history.clear()
            return
        self._gated = 0
        self._rejected = ""
        step = min(interval, 0.5)
        tc = inav.tc_xy
        k1, k2, k3 = 3.0 / tc, 3.0 / (tc * tc), 1.0 / (tc * tc * tc)
        # Corrections are rates applied over the next fix interval rather than
        # jumps at the fix: a stepping velocity estimate kicks the velocity loop.
        dp = [k1 * ep[0], k1 * ep[1], 0.0]
        dv = [k2 * ep[0] + inav.vel_gain * ev[0], k2 * ep[1] + inav.vel_gain * ev[1],
              0.5 * inav.vel_gain * ev[2]]
        db = [-(k3 * ep[0] + inav.bias_gain * ev[0]), -(k3 * ep[1] + inav.bias_gain * ev[1]), 0.0]
        if self._now - self._last_baro_time > BARO_TIMEOUT:
            # No barometer: GPS altitude takes its place with the same filter.
            tcz = inav.tc_z
            ez = fix[2] - past_p[2]
            dp[2] = 3.0 / tcz * ez
            dv[2] += 3.0 / (tcz * tcz) * ez
        self._spread = (dp, dv, db)
        self._spread_left = step
        kt = self._ahrs.value.vel_p
        self._tilt = (kt * ev[1], -kt * ev[0])
        self._tilt_left = step

    def _correct_bias(self, delta_ned):
        """Add a NED-frame change ``delta_ned`` to the (body-axis) accelerometer bias."""
        q = self._q
        if q is None:
            return
        d = rotate_inverse(dcm_from_quat(q), delta_ned)
        b = self._accel_bias
        for i in range(3):
            b[i] = clamp(b[i] + d[i], -MAX_ACCEL_BIAS, MAX_ACCEL_BIAS)

    # -- output -----------------------------------------------------------
    def _publish(self, frame: SensorFrame, gyro, dcm=None) -> NavState:
        q = self._q if self._q is not None else (1.0, 0.0, 0.0, 0.0)
        if dcm is None:
            dcm = dcm_from_quat(q)
        roll, pitch, yaw = euler_from_quat(q)
        gi = self._gyro_corr
        rates = (gyro[0] + gi[0], gyro[1] + gi[1], gyro[2] + gi[2])
        acc = getattr(self, "_acc_now", (0.0, 0.0, 0.0)) if self._q is not None else (0.0, 0.0, 0.0)
        airspeed = frame.airspeed if math.isfinite(frame.airspeed) else math.nan
        self._state = NavState(
            time=frame.time, position_ned=tuple(self._pos), velocity_ned=tuple(self._vel),
            quaternion=q, roll=roll, pitch=pitch, yaw=yaw, rates=rates, accel_ned=acc, dcm=dcm,
            airspeed=airspeed, origin=self._origin, health=self._health(frame.time),
        )
        return self._state

    def _health(self, t) -> Health:
        if self._q is None:
            return Health(False, False, "waiting for valid IMU data")
        if self._imu_bad_since is not None and t - self._imu_bad_since > IMU_TIMEOUT:
            return Health(False, False, "IMU data invalid")
        if t - self._align_start < ALIGN_TIME:
            return Health(False, False, "attitude aligning")
        if self._origin is None:
            return Health(True, False, self._rejected or "waiting for a GPS fix")
        if t - self._last_fix_time > GPS_TIMEOUT:
            return Health(True, False, self._rejected or "GPS data stale")
        if self._gated:
            return Health(True, False, self._rejected)
        return Health(True, True, "")

