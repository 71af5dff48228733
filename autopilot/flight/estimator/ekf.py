"""An error-state extended Kalman filter on IMU, GPS, barometer and magnetometer.

Structure (as ArduPilot's EKF3 and PX4's EKF2, reduced to what this vehicle
carries):

* nominal state: attitude quaternion (body → NED), NED velocity and position,
  gyro bias and accelerometer bias (body axes), integrated with the IMU at the
  frame rate;
* error state (17): attitude error ``δθ`` as a small rotation in NED
  (``R_true = (I + [δθ×]) R``), ``δv``, ``δp``, ``δb_g``, ``δb_a`` and the
  horizontal wind ``δw`` (used only by the helicopter's rotor airspeed while GPS
  is lost; otherwise uncorrelated and untouched), with the covariance ``P``
  propagated as ``P ← F P Fᵀ + Q``;
* measurements: GPS position and velocity (each fix compared with the estimate
  at the fix epoch, kept in a short history, so receiver latency does not bias a
  moving vehicle), barometric height (calibrated against the GPS altitude at the
  origin), and magnetometer heading (tilt-compensated with the estimated
  attitude; it corrects yaw only, so magnetic disturbances cannot tilt the estimate);
  each is gated on its normalised innovation and the test ratios are reported.

The accelerometers enter only through the velocity prediction, never as a
gravity reference, so linear acceleration (a take-off roll, a banked turn, a
rotor's tilted thrust) does not tilt the estimate: tilt is observed through
the GPS velocity, as in every INS/GPS filter.

Without GPS the filter dead-reckons; the position stays usable while its
horizontal standard deviation is below ``EK_DR_POS_MAX``, then the position
is declared lost (the flight code's EKF failsafe takes over). Events ("GPS
lost", "GPS recovered") are queued for :meth:`ErrorStateEkf.drain_events`.
A helicopter's dead reckoning is aided by the airspeed its rotor flapping
implies (:mod:`~autopilot.flight.estimator.rotor_airspeed`, ``EK_FLAP_*``):
the flight code hands the filter each command it sends (:meth:`ErrorStateEkf.set_controls`).

Bad input is rejected sample by sample: non-finite IMU data (the filter coasts
on the last good sample), frames whose time does not advance, non-finite or
no-fix GPS, non-finite baro and compass readings.

:class:`~autopilot.flight.estimator.hinf_filter.HInfinityFilter` shares all of
this and changes only the covariance recursion at GPS fixes.
"""

from __future__ import annotations

import math
import time as _time
from collections import deque
from dataclasses import dataclass

import numpy as np

from autopilot.flight.estimator.base import (
    EKF_FLAGS, EstimatorReport, Health, NavState,
)
from autopilot.flight.estimator.common import (
    GRAVITY, baro_offset, centripetal_ned, compass_heading_error, estimate_at,
    expected_specific_force, finite3, gps_rejection, level_attitude,
)
from autopilot.flight.estimator.rotor_airspeed import (
    FILTER_TC, FLAP_PARAMS, WIND_TC, FlapParams, RotorAirspeed, cyclic_of,
)
from autopilot.flight.geo import GeoReference
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import (
    dcm_from_quat, euler_from_quat, norm3, quat_from_euler, quat_integrate, quat_multiply,
    quat_normalise, rotate, rotate_inverse,
)
from autopilot.hal import SensorFrame
from autopilot.params import ParamSpec, param_group

__all__ = ["EkfParams", "EKF_PARAMS", "ErrorStateEkf", "skew", "quat_from_rotation_vector"]

N = 17                      # error states
ATT, VEL, POS, BG, BA, WIND = 0, 3, 6, 9, 12, 15
ALIGN_TIME = 2.0            # s of levelling after the first IMU sample before attitude is good
LEVEL_NOISE = 0.5           # m/s², specific-force noise of the levelling measurement
LEVEL_TOLERANCE = 1.0       # m/s²: |‖f‖ − g| beyond this means accelerating, no levelling
LEVEL_RATE_MAX = 0.2        # rad/s: turning faster than this, no levelling
LEVEL_SPEED_MAX = 3.0       # m/s: faster than this the specific force is not just gravity
MOVING_TILT = math.radians(10.0)  # rad, initial tilt 1σ of a vehicle started in motion
INIT_SAMPLES = 20           # quiet IMU samples averaged for the initial attitude
INIT_WAIT = 1.0             # s: initialise from whatever was collected (and no fix) after this long
IMU_TIMEOUT = 0.5           # s of bad IMU samples before attitude is unhealthy
GPS_TIMEOUT = 1.0           # s without a fused fix before "GPS lost"
BARO_TIMEOUT = 0.5          # s without baro before GPS altitude is fused for height
GLITCH_RESET_TIME = 5.0     # s of gated GPS positions before the filter resets to GPS
VEL_RESET_TIME = 1.0        # s of gated GPS velocities before velocity resets and attitude reopens
REALIGN_TILT = math.radians(5.0)  # rad, tilt 1σ after a velocity reset
MAG_PERIOD = 0.05           # s between compass fusions (20 Hz: the noise is not white faster)
MAX_DT = 0.25               # s, longest step propagated at once (longer gaps are clamped)
HISTORY_TIME = 0.6          # s of past estimates kept for delayed GPS fusion
MAX_ACCEL_NORM = 16.0 * 9.81  # specific force beyond the sensor range is a fault
MAX_GYRO_BIAS = 0.1         # rad/s, bias estimate limits (a larger one is a fault, not a bias)
MAX_ACCEL_BIAS = 1.5        # m/s²
WIND_UNKNOWN = 5.0          # m/s, 1σ of the wind states while they are not in use
FIX_FRESH = 0.3             # s: a position fused this recently means GPS is aiding (5 Hz fixes)
AID_PERIOD = 2.0 * FILTER_TC  # s between rotor-airspeed fusions: its error is correlated over its filter

# Flat indices of F's time-varying blocks, in the order _predict writes them:
# δθ/δb_g, δv/δθ, δv/δb_a (row-major 3 × 3 each), then the diagonal of δp/δv.
_F_INDEX = np.array([(r0 + i) * N + c0 + j for r0, c0 in ((ATT, BG), (VEL, ATT), (VEL, BA))
                     for i in range(3) for j in range(3)] + [(POS + i) * N + VEL + i for i in range(3)])

_HEALTHY = Health(True, True, "")  # immutable: one instance serves every healthy frame

# MAV_SEVERITY for the queued events (the controller forwards them as STATUSTEXT).
_WARNING, _INFO = 4, 6


@dataclass(frozen=True)
class EkfParams:
    """Noise and gate settings (``EK_*``), shared by the EKF and the H∞ filter."""

    gyr_pnoise: float
    acc_pnoise: float
    gbias_pnoise: float
    abias_pnoise: float
    velne_m_nse: float
    veld_m_nse: float
    posne_m_nse: float
    alt_m_nse: float
    mag_m_nse: float
    vel_i_gate: float
    pos_i_gate: float
    hgt_i_gate: float
    mag_i_gate: float
    dr_pos_max: float
    wind_pnoise: float


EKF_PARAMS = (
    param_group(
        "EK_",
        ParamSpec("GYR_PNOISE", 3.0e-4, "rad/s", (1e-5, 0.1), increment=1e-4, user="Advanced",
                  description="Gyro noise density assumed by the filter, rad/s/√Hz (covers vibration)"),
        ParamSpec("ACC_PNOISE", 0.01, "m/s/s", (1e-4, 2.0), increment=0.01, user="Advanced",
                  description="Accelerometer noise density assumed by the filter, m/s²/√Hz (covers vibration)"),
        ParamSpec("GBIAS_PNOISE", 2.0e-5, "rad/s/s", (1e-7, 0.01), increment=1e-5, user="Advanced",
                  description="Gyro bias random walk, rad/s/√s"),
        ParamSpec("ABIAS_PNOISE", 5.0e-4, "m/s/s", (1e-6, 0.1), increment=1e-4, user="Advanced",
                  description="Accelerometer bias random walk, m/s²/√s"),
        ParamSpec("VELNE_M_NSE", 0.2, "m/s", (0.01, 5.0), increment=0.05,
                  description="GPS horizontal velocity noise"),
        ParamSpec("VELD_M_NSE", 0.3, "m/s", (0.01, 5.0), increment=0.05,
                  description="GPS vertical velocity noise"),
        ParamSpec("POSNE_M_NSE", 0.5, "m", (0.05, 10.0), increment=0.1,
                  description="GPS horizontal position noise"),
        ParamSpec("ALT_M_NSE", 0.5, "m", (0.05, 10.0), increment=0.1,
                  description="Barometric height noise"),
        ParamSpec("MAG_M_NSE", 0.05, "rad", (0.005, 1.0), increment=0.01,
                  description="Compass heading noise"),
        ParamSpec("VEL_I_GATE", 5.0, "", (1.0, 50.0), increment=0.5, user="Advanced",
                  description="GPS velocity innovation gate (standard deviations)"),
        ParamSpec("POS_I_GATE", 5.0, "", (1.0, 50.0), increment=0.5, user="Advanced",
                  description="GPS position innovation gate (standard deviations)"),
        ParamSpec("HGT_I_GATE", 5.0, "", (1.0, 50.0), increment=0.5, user="Advanced",
                  description="Height innovation gate (standard deviations)"),
        ParamSpec("MAG_I_GATE", 3.0, "", (1.0, 50.0), increment=0.5, user="Advanced",
                  description="Compass innovation gate (standard deviations)"),
        ParamSpec("DR_POS_MAX", 30.0, "m", (1.0, 1000.0), increment=1.0,
                  description="Dead reckoning: horizontal position 1σ beyond which the position is lost"),
        ParamSpec("WIND_PNOISE", 0.02, "m/s/s", (0.0, 2.0), increment=0.01, user="Advanced",
                  description="Wind random walk, m/s/√s, at least (raised to the wander seen with GPS)"),
    ),
) + FLAP_PARAMS


# -- pure maths -------------------------------------------------------------------
def skew(v) -> np.ndarray:
    """``[v×]``: the matrix of the cross product ``v × ·``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def quat_from_rotation_vector(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """Unit quaternion of the rotation vector ``(rx, ry, rz)`` (rad)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return quat_normalise((1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz))
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), rx * s, ry * s, rz * s)


# -- the filter -------------------------------------------------------------------
class ErrorStateEkf:
    """The error-state EKF (see the module docstring); ``AHRS_EKF_TYPE`` 2.

    Parameters
    ----------
    params : ParamStore
        Must hold :data:`EKF_PARAMS` and the ``COMPASS_*`` and ``GPS_*`` groups.
    rate : float
        Nominal frame rate (Hz), sizes the latency history.
    """

    kind = "EKF"
    ekf_type = 2

    def __init__(self, params, rate: float = 100.0):
        from autopilot.flight.estimator.complementary import CompassParams, GpsParams

        self._p = BoundParams(params, EkfParams, "EK_")
        self._compass = BoundParams(params, CompassParams, "COMPASS_")
        self._gps_params = BoundParams(params, GpsParams, "GPS_")
        self._history_len = int(rate * HISTORY_TIME) + 2
        self._eye = np.eye(N)
        self._flap = BoundParams(params, FlapParams, "EK_FLAP_")
        self._rotor = RotorAirspeed(self._flap)
        self.reset()

    # -- public -------------------------------------------------------------------
    @property
    def state(self) -> NavState:
        return self._state

    @property
    def report(self) -> EstimatorReport:
        """Flags and innovation test ratios for EKF_STATUS_REPORT."""
        return self._report()

    @property
    def covariance(self) -> np.ndarray:
        """A copy of the error-state covariance (17 × 17, order δθ δv δp δb_g δb_a δw)."""
        return self.P.copy()

    @property
    def update_us(self) -> float:
        """Mean wall-clock cost of :meth:`update` so far (µs)."""
        return 1e6 * self._cpu / self._updates if self._updates else 0.0

    @property
    def rotor_airspeed(self) -> RotorAirspeed:
        """The helicopter's rotor-flapping airspeed model (its learned wind and wander)."""
        return self._rotor

    def set_controls(self, command, airborne: bool) -> None:
        """The actuator command just sent (held until the next frame), and whether flying.

        A helicopter's cyclic drives the rotor-flapping airspeed used when GPS is
        lost; anything else (a plane's surfaces, landed, disarmed) switches it off.
        """
        self._rotor.set_cyclic(cyclic_of(command) if airborne and command.armed else None)

    def drain_events(self) -> list[tuple[int, str]]:
        """Queued ``(MAV_SEVERITY, text)`` events since the last call."""
        out = list(self._events)
        self._events.clear()
        return out

    def reset(self) -> None:
        self.q: tuple[float, float, float, float] | None = None
        self.v = [0.0, 0.0, 0.0]
        self.p = [0.0, 0.0, 0.0]
        self.bg = [0.0, 0.0, 0.0]
        self.ba = [0.0, 0.0, 0.0]
        self.wind = [0.0, 0.0]     # NED north, east (m/s): the rotor airspeed's, while GPS is lost
        self._wind_active = False
        self._wind_q = 0.0         # its random-walk variance per second
        self.P = np.zeros((N, N))
        self._F = np.eye(N)
        self._F[POS:POS + 3, VEL:VEL + 3] = 0.0  # filled with dt per step
        self._F_flat = self._F.reshape(-1)       # a view: F's blocks written by flat index
        self._q_params = None
        self._q_density = np.zeros((N, N))
        self._origin: GeoReference | None = None
        self._time: float | None = None
        self._init_start: float | None = None
        self._init_samples: list = []
        self._align_start = 0.0
        self._imu_bad_since: float | None = None
        self._last_gyro = (0.0, 0.0, 0.0)
        self._last_accel = (0.0, 0.0, -GRAVITY)
        self._acc_ned = (0.0, 0.0, 0.0)
        self._history: deque = deque(maxlen=self._history_len)
        self._last_fix_time = -math.inf    # epoch of the last fix looked at
        self._last_fused = -math.inf       # frame time of the last fused position
        self._gated_since: float | None = None
        self._vel_gated_since: float | None = None
        self._gps_lost = False
        self._baro_last = math.nan
        self._baro_time = -math.inf
        self._baro_offset = 0.0
        self._baro_samples: list[float] = []
        self._mag_time = -math.inf
        self._ratios = {"vel": 0.0, "pos": 0.0, "hgt": 0.0, "mag": 0.0}
        self._rejected = ""
        self._bad_time = ""
        self._events: deque = deque(maxlen=20)
        self._rotor.reset()
        self._aid_time = -math.inf
        self._cpu = 0.0
        self._updates = 0
        self._state = NavState(
            time=0.0, position_ned=(0.0, 0.0, 0.0), velocity_ned=(0.0, 0.0, 0.0),
            quaternion=(1.0, 0.0, 0.0, 0.0), roll=0.0, pitch=0.0, yaw=0.0,
            rates=(0.0, 0.0, 0.0), accel_ned=(0.0, 0.0, 0.0),
            dcm=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), airspeed=math.nan,
            origin=None, health=Health(False, False, "estimator not initialised"),
        )

    def update(self, frame: SensorFrame, dt: float) -> NavState:
        """Fuse one frame; returns the new :class:`NavState`."""
        start = _time.perf_counter()
        try:
            return self._update(frame, dt)
        finally:
            self._cpu += _time.perf_counter() - start
            self._updates += 1

    # -- the step -----------------------------------------------------------------
    def _update(self, frame: SensorFrame, dt: float) -> NavState:
        t = frame.time
        if not math.isfinite(t) or (self._time is not None and t <= self._time):
            # A frame from the past (or a repeated one) cannot be propagated to:
            # drop it, keep the estimate, say so.
            self._bad_time = f"frame time {t!r} does not advance (last {self._time!r}): rejected"
            self._state = self._publish(self._state.time, frame, self._last_gyro)
            return self._state
        self._bad_time = ""
        if self._time is not None:
            dt = t - self._time  # the frame clock is the truth; dt only starts the filter
        elif not (math.isfinite(dt) and dt > 0.0):
            dt = 0.0
        dt = min(dt, MAX_DT)
        self._time = t
        gyro, accel = frame.gyro, frame.accel
        imu_ok = finite3(gyro) and finite3(accel) and \
            accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2 < MAX_ACCEL_NORM ** 2
        if imu_ok:
            self._imu_bad_since = None
            self._last_gyro, self._last_accel = gyro, accel
        else:
            if self._imu_bad_since is None:
                self._imu_bad_since = t
            gyro, accel = self._last_gyro, self._last_accel  # coast on the last good sample
        if self.q is None:
            if imu_ok:
                self._collect_initial(t, gyro, accel, frame.mag, frame.gps)
            self._state = self._publish(t, frame, gyro)
            return self._state
        if dt > 0.0:
            self._predict(gyro, accel, dt)
            if self._rotor.running:
                bg = self.bg
                self._rotor.update(dt, (gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2]),
                                   rotate_inverse(dcm_from_quat(self.q), self.v))
        if imu_ok and t - self._align_start < ALIGN_TIME:
            # Levelling only while aligning: in flight a rotor's thrust stays along the
            # shaft, so the accelerometers read "level" whatever the tilt.
            self._fuse_level(gyro, accel, LEVEL_NOISE)
        self._fuse_gps(frame)
        self._fuse_rotor(t, dt)
        self._fuse_baro(t, frame.baro_alt)
        self._fuse_mag(t, frame.mag)
        self._history.append((t, tuple(self.p), tuple(self.v)))
        self._check_gps_timeout(t)
        self._state = self._publish(t, frame, gyro)
        return self._state

    def _collect_initial(self, t, gyro, accel, mag, gps) -> None:
        """Average quiet samples before levelling.

        One power-on sample may be a transient (landing gear settling), and a wrong
        initial tilt and heading trade off along a direction the compass and
        accelerometers cannot tell apart. A moving vehicle (an airborne start) waits
        for its first fix so the centripetal acceleration ω × v of its pitching or
        turning is not taken for gravity.
        """
        if self._init_start is None:
            self._init_start = t
        norm = math.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
        quiet = abs(norm - GRAVITY) < LEVEL_TOLERANCE and \
            gyro[0] ** 2 + gyro[1] ** 2 + gyro[2] ** 2 < LEVEL_RATE_MAX ** 2
        if quiet:
            self._init_samples.append((accel, gyro, mag))
        waited = t - self._init_start >= INIT_WAIT
        have_fix = gps.usable
        if len(self._init_samples) < INIT_SAMPLES and not waited:
            return
        if not have_fix and not waited:
            return
        samples = self._init_samples or [(accel, gyro, mag)]
        a = np.mean([s[0] for s in samples], axis=0)
        mags = [s[2] for s in samples if finite3(s[2])]
        m = tuple(np.mean(mags, axis=0)) if mags else mag
        self._initialise(t, tuple(a), m)
        if have_fix and math.hypot(*gps.vel_ned) > LEVEL_SPEED_MAX:
            # Moving (an airborne start): the accelerometers also felt the speed
            # changes of the flight path, so the levelled tilt is uncertain; GPS
            # velocity will correct it within seconds.
            self.v = list(gps.vel_ned)
            self.P[ATT, ATT] = self.P[ATT + 1, ATT + 1] = MOVING_TILT ** 2

    def _initialise(self, t, accel, mag) -> None:
        """Level from the accelerometers, heading from the compass (vehicle assumed unaccelerated)."""
        compass = self._compass.value
        roll, pitch, yaw = level_attitude(accel, mag, compass.use, compass.dec)
        yaw, yaw_sd = (0.0, math.pi) if yaw is None else (yaw, math.radians(5.0))
        self.q = quat_from_euler(roll, pitch, yaw)
        # Alignment counts from the first sample, so waiting for quiet samples or a
        # fix does not lengthen it.
        self._align_start = self._init_start if self._init_start is not None else t
        d = np.zeros(N)
        d[ATT:ATT + 2] = math.radians(5.0) ** 2
        d[ATT + 2] = yaw_sd ** 2
        d[VEL:VEL + 3] = 10.0 ** 2     # unknown until the first fix
        d[POS:POS + 3] = 10.0 ** 2
        d[BG:BG + 3] = 0.01 ** 2
        d[BA:BA + 3] = 0.2 ** 2
        d[WIND:WIND + 2] = WIND_UNKNOWN ** 2  # kept positive so the H∞ recursion's Cholesky test holds
        self.P = np.diag(d)

    def _predict(self, gyro, accel, dt) -> None:
        bg, ba = self.bg, self.ba
        w = (gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2])
        f = (accel[0] - ba[0], accel[1] - ba[1], accel[2] - ba[2])
        r = dcm_from_quat(self.q)
        fn = rotate(r, f)
        a = (fn[0], fn[1], fn[2] + GRAVITY)
        self._acc_ned = a
        p, v = self.p, self.v
        for i in range(3):
            p[i] += (v[i] + 0.5 * a[i] * dt) * dt
            v[i] += a[i] * dt
        self.q = quat_integrate(self.q, w[0], w[1], w[2], dt)
        # Error dynamics: δθ̇ = −R δb_g, δv̇ = −[f_n×] δθ − R δb_a, δṗ = δv.
        # F is I plus these blocks, written in one call at their flat indices (the
        # numpy slicing per block cost more than the product itself).
        n0, n1, n2 = -dt * fn[0], -dt * fn[1], -dt * fn[2]
        rdt = [-dt * x for x in r]
        self._F_flat[_F_INDEX] = rdt + [0.0, -n2, n1, n2, 0.0, -n0, -n1, n0, 0.0] + rdt + [dt, dt, dt]
        F = self._F
        P = F @ self.P @ F.T
        # Process noise: diagonal, density × dt (adding the zeros elsewhere is exact).
        P += self._noise_densities() * dt
        if self._wind_active:
            P[WIND, WIND] += self._wind_q * dt
            P[WIND + 1, WIND + 1] += self._wind_q * dt
        P += P.T  # numpy buffers the overlapping transpose
        P *= 0.5
        self.P = P

    def _noise_densities(self) -> np.ndarray:
        """Diagonal matrix of the process-noise densities (variance per second), cached per parameter set."""
        k = self._p.value
        if k is not self._q_params:
            q = np.zeros(N)
            q[ATT:ATT + 3] = k.gyr_pnoise ** 2
            q[VEL:VEL + 3] = k.acc_pnoise ** 2
            q[BG:BG + 3] = k.gbias_pnoise ** 2
            q[BA:BA + 3] = k.abias_pnoise ** 2
            self._q_params, self._q_density = k, np.diag(q)
        return self._q_density

    # -- measurement updates --------------------------------------------------------
    def _fuse_rows(self, rows, innovations, variances, gate) -> tuple[np.ndarray | None, float]:
        """Sequential scalar Kalman updates; returns the error-state correction and the test ratio.

        ``rows`` are sparse measurement rows ``(indices, values)``. The whole group
        is rejected when any component fails its gate (a glitching receiver is
        usually wrong in every axis), and the largest test ratio is returned.
        """
        # Rows are sparse (mostly one state): work on P's columns, not dense h·P·hᵀ.
        P = self.P
        ratio = 0.0
        gate2 = gate * gate
        for (idx, vals), y, r in zip(rows, innovations, variances):
            if len(idx) == 1:
                s = float(P[idx[0], idx[0]]) * vals[0] * vals[0] + r
            else:
                sub = P[np.ix_(idx, idx)]
                s = float(np.dot(vals, sub @ vals)) + r
            ratio = max(ratio, y * y / (gate2 * s))
        if ratio > 1.0:
            return None, ratio
        P = P.copy()
        dx = np.zeros(N)
        for (idx, vals), y, r in zip(rows, innovations, variances):
            if len(idx) == 1:
                i, v = idx[0], vals[0]
                ph = P[:, i] * v
                s = float(ph[i] * v) + r
                hdx = float(dx[i] * v)
            else:
                cols = list(idx)
                ph = P[:, cols] @ vals
                s = float(np.dot(ph[cols], vals)) + r
                hdx = float(np.dot(dx[cols], vals))
            k = ph / s
            dx += k * (y - hdx)
            P -= k[:, None] * ph
        P += P.T
        P *= 0.5
        self.P = P
        return dx, ratio

    def _fuse_gps_rows(self, rows, innovations, variances, gate, interval) -> tuple[np.ndarray | None, float]:
        """The GPS update; the H∞ filter overrides it with its own Riccati recursion."""
        return self._fuse_rows(rows, innovations, variances, gate)

    def _inject(self, dx: np.ndarray) -> None:
        """Move the error-state correction into the nominal state."""
        # The rotor airspeed is compared with the *filtered* velocity estimate: a
        # correction is an error the estimate had all along, so it moves the
        # filtered copy too (else the same error would be corrected again each fusion).
        d = dx.tolist()
        if self._rotor.running:
            self._rotor.shift_velocity(rotate_inverse(dcm_from_quat(self.q), d[VEL:VEL + 3]))
        dq = quat_from_rotation_vector(d[0], d[1], d[2])
        self.q = quat_normalise(quat_multiply(dq, self.q))  # global (NED) error: left product
        v, p, bg, ba = self.v, self.p, self.bg, self.ba
        for i in range(3):
            v[i] += d[VEL + i]
            p[i] += d[POS + i]
            bg[i] = min(MAX_GYRO_BIAS, max(-MAX_GYRO_BIAS, bg[i] + d[BG + i]))
            ba[i] = min(MAX_ACCEL_BIAS, max(-MAX_ACCEL_BIAS, ba[i] + d[BA + i]))
        if self._wind_active:
            self.wind[0] += d[WIND]
            self.wind[1] += d[WIND + 1]

    def _fuse_level(self, gyro, accel, noise) -> None:
        """Alignment: the specific force of an unaccelerated vehicle is −g (tilt and accel bias).

        During the first ``ALIGN_TIME`` seconds, when the vehicle is slow (below
        ``LEVEL_SPEED_MAX``) and not turning fast.
        ``y = −[f_n×] δθ − R δb_a``.
        """
        ba, bg = self.ba, self.bg
        f = (accel[0] - ba[0], accel[1] - ba[1], accel[2] - ba[2])
        r = dcm_from_quat(self.q)
        fn = rotate(r, f)
        # Expected: gravity plus the centripetal acceleration ω × v of the current
        # motion (a pitching or turning aircraft at launch), once a fix gave v.
        w = (gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2])
        cen = centripetal_ned(r, w, self.v) if self._origin is not None else (0.0, 0.0, 0.0)
        expected = expected_specific_force(cen)
        if norm3(self.v) > LEVEL_SPEED_MAX or abs(norm3(f) - norm3(expected)) > LEVEL_TOLERANCE or \
                w[0] ** 2 + w[1] ** 2 + w[2] ** 2 > LEVEL_RATE_MAX ** 2:
            return
        idx = (ATT, ATT + 1, ATT + 2, BA, BA + 1, BA + 2)
        # rows x and y of −[f_n×] and −R (z carries no tilt information)
        rows = [(idx, (0.0, fn[2], -fn[1], -r[0], -r[1], -r[2])),
                (idx, (-fn[2], 0.0, fn[0], -r[3], -r[4], -r[5]))]
        dx, _ = self._fuse_rows(rows, [expected[0] - fn[0], expected[1] - fn[1]], [noise ** 2] * 2, 10.0)
        if dx is not None:
            self._inject(dx)

    def _fuse_gps(self, frame: SensorFrame) -> None:
        gps = frame.gps
        if gps.time <= self._last_fix_time:
            return
        self._last_fix_time = gps.time
        if not gps.usable:
            self._rejected = gps_rejection(gps)
            return
        t = frame.time
        epoch = min(gps.time, t) - self._gps_params.value.delay_ms * 1e-3
        if self._origin is None:
            self._set_origin(gps, t - epoch)
            return
        fix = self._origin.to_ned(gps.lat_deg, gps.lon_deg, gps.alt_amsl)
        past_p, past_v = estimate_at(self._history, epoch, (self.p, self.v))
        k = self._p.value
        interval = min(1.0, max(0.0, t - self._last_fused))
        # Velocity (3) and horizontal position (2), compared at the fix epoch; GPS
        # altitude only when the barometer is missing.
        rows = [((VEL,), (1.0,)), ((VEL + 1,), (1.0,)), ((VEL + 2,), (1.0,))]
        innov = [gps.vel_ned[0] - past_v[0], gps.vel_ned[1] - past_v[1], gps.vel_ned[2] - past_v[2]]
        var = [k.velne_m_nse ** 2, k.velne_m_nse ** 2, k.veld_m_nse ** 2]
        dxv, rv = self._fuse_gps_rows(rows, innov, var, k.vel_i_gate, interval)
        self._ratios["vel"] = math.sqrt(rv)
        if dxv is not None:
            self._inject(dxv)
            self._vel_gated_since = None
        else:
            if self._vel_gated_since is None:
                self._vel_gated_since = t
            if t - self._vel_gated_since >= VEL_RESET_TIME:
                # The velocity diverged from GPS for a second: a tilt error the filter
                # is too sure about (a bad alignment). Take the GPS velocity and let
                # the attitude be corrected again rather than reject GPS for ever.
                self.v = list(gps.vel_ned)
                self._reopen_attitude()
                self._vel_gated_since = None
                self._events.append((_WARNING, f"{self.kind}: velocity reset to GPS"))
        rows = [((POS,), (1.0,)), ((POS + 1,), (1.0,))]
        innov = [fix[0] - past_p[0] - (float(dxv[POS]) if dxv is not None else 0.0),
                 fix[1] - past_p[1] - (float(dxv[POS + 1]) if dxv is not None else 0.0)]
        var = [k.posne_m_nse ** 2] * 2
        if t - self._baro_time > BARO_TIMEOUT:
            rows.append(((POS + 2,), (1.0,)))
            innov.append(fix[2] - past_p[2] - (float(dxv[POS + 2]) if dxv is not None else 0.0))
            var.append((2.0 * k.posne_m_nse) ** 2)
        dxp, rp = self._fuse_gps_rows(rows, innov, var, k.pos_i_gate, interval)
        self._ratios["pos"] = math.sqrt(rp)
        if dxp is None:
            if self._gated_since is None:
                self._gated_since = t
            self._rejected = f"GPS innovation {math.hypot(innov[0], innov[1]):.1f} m beyond gate"
            if t - self._gated_since >= GLITCH_RESET_TIME:
                # Persistently far apart: the estimate, not the receiver, is wrong
                # (ArduPilot resets to the GPS too).
                self._reset_to_gps(fix, gps.vel_ned)
                self._events.append((_WARNING, f"{self.kind}: position reset to GPS"))
            return
        self._inject(dxp)
        self._gated_since = None
        self._rejected = ""
        self._last_fused = t
        if self._gps_lost:
            self._gps_lost = False
            self._stop_wind()
            self._events.append((_INFO, f"GPS recovered ({self.kind})"))

    def _fuse_rotor(self, t, dt) -> None:
        """Rotor-flapping airspeed: learn the wind while GPS is fused, fuse airspeed + wind once lost.

        Innovation: the airspeed plus the wind state against the (equally filtered)
        body-axis velocity estimate, ``y = Rᵀ(δv − δw)`` in body x and y.
        """
        rotor = self._rotor
        if self._origin is None or not rotor.running:
            return
        r = dcm_from_quat(self.q)
        if t - self._last_fused <= FIX_FRESH:
            rotor.learn_wind(dt, r)
            return
        if not self._wind_active:
            # Not ready when GPS went (turning, say): start once it is, the wind then older.
            if not (self._gps_lost and self._start_wind(t - self._last_fused)):
                return
            self._events.append((_INFO, f"{self.kind}: dead reckoning on rotor airspeed"))
        if t - self._aid_time < AID_PERIOD - 1e-9:
            return
        air = rotor.airspeed()
        if air is None:
            return
        self._aid_time = t
        est = rotor.filtered_velocity()
        wn, we = self.wind
        z = (air[0] + r[0] * wn + r[3] * we, air[1] + r[1] * wn + r[4] * we)
        # Body x and y components of the NED velocity error (columns of R), less the wind's.
        idx = (VEL, VEL + 1, VEL + 2, WIND, WIND + 1)
        rows = [(idx, (r[0], r[3], r[6], -r[0], -r[3])), (idx, (r[1], r[4], r[7], -r[1], -r[4]))]
        # The airspeed is filtered, the wind state is not: in gusts the two differ by
        # what the wind moved within the filter's delay (2 FILTER_TC).
        var = self._flap.value.m_nse ** 2 + self._wind_q * 2.0 * FILTER_TC
        dx, ratio = self._fuse_rows(rows, [z[0] - est[0], z[1] - est[1]], [var, var],
                                    self._p.value.vel_i_gate)
        self._ratios["vel"] = math.sqrt(ratio)
        if dx is not None:
            self._inject(dx)

    def _start_wind(self, age: float) -> bool:
        """GPS lost ``age`` s ago: the rotor's learned wind into the wind states (False: not available)."""
        rotor = self._rotor
        if not (rotor.enabled and rotor.wind_ready and rotor.airspeed() is not None
                and rotor.wind_noise <= self._flap.value.w_max):
            return False  # no rotor model, not flying steadily, or gusts: plain dead reckoning
        q = max(self._p.value.wind_pnoise, rotor.wind_noise) ** 2
        self._wind_q = q
        self.wind = list(rotor.wind)
        self._clear_wind_covariance(q * (WIND_TC + age))  # it may have moved within the average, and since
        self._wind_active = True
        return True

    def _stop_wind(self) -> None:
        self._wind_active = False
        self._clear_wind_covariance(WIND_UNKNOWN ** 2)

    def _clear_wind_covariance(self, variance: float) -> None:
        P = self.P
        P[WIND:WIND + 2, :] = 0.0
        P[:, WIND:WIND + 2] = 0.0
        P[WIND, WIND] = P[WIND + 1, WIND + 1] = variance

    def _reopen_attitude(self) -> None:
        P = self.P
        for block in (ATT, VEL):
            P[block:block + 3, :] = 0.0
            P[:, block:block + 3] = 0.0
        P[ATT, ATT] = P[ATT + 1, ATT + 1] = REALIGN_TILT ** 2
        P[ATT + 2, ATT + 2] = (2.0 * REALIGN_TILT) ** 2
        k = self._p.value
        P[VEL, VEL] = P[VEL + 1, VEL + 1] = k.velne_m_nse ** 2
        P[VEL + 2, VEL + 2] = k.veld_m_nse ** 2

    def _set_origin(self, gps, latency: float) -> None:
        self._origin = GeoReference(gps.lat_deg, gps.lon_deg, gps.alt_amsl)
        vel = gps.vel_ned
        # The fix is ``latency`` old: where the vehicle is now.
        self.p = [vel[0] * latency, vel[1] * latency, vel[2] * latency]
        self.v = list(vel)
        self._reset_position_covariance()
        self._history.clear()
        self._last_fused = self._time if self._time is not None else 0.0

    def _reset_to_gps(self, fix, vel) -> None:
        self.p = list(fix)
        self.v = list(vel)
        self._reset_position_covariance()
        self._history.clear()
        self._gated_since = None
        self._last_fused = self._time

    def _reset_position_covariance(self) -> None:
        k = self._p.value
        P = self.P
        for block in (VEL, POS):
            P[block:block + 3, :] = 0.0
            P[:, block:block + 3] = 0.0
        P[VEL, VEL] = P[VEL + 1, VEL + 1] = k.velne_m_nse ** 2
        P[VEL + 2, VEL + 2] = k.veld_m_nse ** 2
        P[POS, POS] = P[POS + 1, POS + 1] = k.posne_m_nse ** 2
        P[POS + 2, POS + 2] = k.alt_m_nse ** 2

    def _fuse_baro(self, t, baro_alt) -> None:
        if not math.isfinite(baro_alt) or baro_alt == self._baro_last or self._origin is None:
            return  # missing, or the held copy of a sample already fused
        self._baro_last = baro_alt
        self._baro_time = t
        self._baro_offset = baro_offset(self._baro_samples, self._baro_offset, baro_alt,
                                        self._origin.alt_amsl, self.p[2])
        k = self._p.value
        down = self._origin.alt_amsl - (baro_alt - self._baro_offset)
        dx, ratio = self._fuse_rows([((POS + 2,), (1.0,))], [down - self.p[2]], [k.alt_m_nse ** 2],
                                    k.hgt_i_gate)
        self._ratios["hgt"] = math.sqrt(ratio)
        if dx is not None:
            self._inject(dx)

    def _fuse_mag(self, t, mag) -> None:
        if not self._compass.value.use or not finite3(mag) or t - self._mag_time < MAG_PERIOD - 1e-9:
            return
        y = compass_heading_error(dcm_from_quat(self.q), mag, self._compass.value.dec,
                                  1e-3 * norm3(mag) + 1e-15)
        if y is None:
            return  # field (nearly) vertical: no heading information
        self._mag_time = t
        k = self._p.value
        # Heading corrects yaw only (δθ_z), as EKF3's yaw fusion: with the field dipping
        # 63° a tilt error shifts the levelled field's heading by twice as much, and
        # letting the compass "explain" that through tilt drags roll and pitch along
        # the direction GPS cannot see in a hover (tilt against accelerometer bias).
        dx, ratio = self._fuse_rows([((ATT + 2,), (1.0,))], [y], [k.mag_m_nse ** 2], k.mag_i_gate)
        self._ratios["mag"] = math.sqrt(ratio)
        if dx is not None:
            self._inject(dx)

    def _check_gps_timeout(self, t) -> None:
        if self._origin is not None and not self._gps_lost and t - self._last_fused > GPS_TIMEOUT:
            self._gps_lost = True
            aided = self._start_wind(t - self._last_fused)
            how = "dead reckoning on rotor airspeed" if aided else "dead reckoning"
            self._events.append((_WARNING, f"GPS lost: {how} ({self.kind})"))

    # -- output -------------------------------------------------------------------
    def _position_sd(self) -> float:
        return math.sqrt(max(0.0, self.P[POS, POS] + self.P[POS + 1, POS + 1]))

    def _publish(self, t, frame: SensorFrame, gyro) -> NavState:
        q = self.q if self.q is not None else (1.0, 0.0, 0.0, 0.0)
        dcm = dcm_from_quat(q)
        roll, pitch, yaw = euler_from_quat(q)
        bg = self.bg
        rates = (gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2])
        airspeed = frame.airspeed if math.isfinite(frame.airspeed) else math.nan
        return NavState(
            time=t, position_ned=tuple(self.p), velocity_ned=tuple(self.v), quaternion=q,
            roll=roll, pitch=pitch, yaw=yaw, rates=rates, accel_ned=self._acc_ned, dcm=dcm,
            airspeed=airspeed, origin=self._origin, health=self._health(t),
        )

    def _health(self, t) -> Health:
        if self.q is None:
            return Health(False, False, "waiting for valid IMU data")
        if self._imu_bad_since is not None and t - self._imu_bad_since > IMU_TIMEOUT:
            return Health(False, False, "IMU data invalid")
        if not np.isfinite(self.P).all():
            return Health(False, False, f"{self.kind} covariance not finite")
        if t - self._align_start < ALIGN_TIME:
            return Health(False, False, "attitude aligning")
        if self._bad_time:
            return Health(True, False, self._bad_time)
        if self._origin is None:
            return Health(True, False, self._rejected or "waiting for a GPS fix")
        if self._gated_since is not None:
            return Health(True, False, self._rejected)
        if self._gps_lost:
            sd = self._position_sd()
            if sd > self._p.value.dr_pos_max:
                return Health(True, False, f"GPS lost: dead-reckoning position uncertain ({sd:.0f} m)")
        return _HEALTHY

    def _report(self) -> EstimatorReport:
        health = self._state.health
        flags = 0
        if self.q is None:
            flags |= EKF_FLAGS["uninitialized"]
        else:
            if health.attitude:
                flags |= EKF_FLAGS["attitude"]
            if self._origin is not None and health.attitude:
                flags |= EKF_FLAGS["velocity_horiz"] | EKF_FLAGS["velocity_vert"]
                flags |= EKF_FLAGS["pos_vert_abs"] | EKF_FLAGS["pred_pos_horiz_rel"]
                if health.position:
                    flags |= (EKF_FLAGS["pos_horiz_rel"] | EKF_FLAGS["pos_horiz_abs"]
                              | EKF_FLAGS["pred_pos_horiz_abs"])
            elif health.attitude:
                flags |= EKF_FLAGS["const_pos_mode"]
            if self._gated_since is not None:
                flags |= EKF_FLAGS["gps_glitching"]
        r = self._ratios
        P = self.P
        return EstimatorReport(
            kind=self.kind, flags=flags, velocity_ratio=r["vel"], pos_horiz_ratio=r["pos"],
            pos_vert_ratio=r["hgt"], compass_ratio=r["mag"],
            position_sd=self._position_sd(),
            velocity_sd=math.sqrt(max(0.0, P[VEL, VEL] + P[VEL + 1, VEL + 1] + P[VEL + 2, VEL + 2])),
            height_sd=math.sqrt(max(0.0, P[POS + 2, POS + 2])),
            attitude_sd=math.sqrt(max(0.0, P[ATT, ATT] + P[ATT + 1, ATT + 1] + P[ATT + 2, ATT + 2])),
            dead_reckoning=self._gps_lost, update_us=self.update_us,
        )
