"""The on-board logger: one DataFlash log per arming, written at the control-loop rate.

:class:`OnboardLogger` reads the flight controller after every control step (it
never changes it) and writes, as ArduPilot does:

* at log start: FMT/UNIT/MULT/FMTU, a MSG naming the firmware (``ArduCopter`` or
  ``ArduPlane``, which DFReader uses to name the modes), every parameter as PARM,
  and the current MODE;
* every control step: ATT, RATE (helicopter), IMU, RCOU and, while an excitation
  runs, SIDD; CTUN and BARO at 10 Hz; GPS for every new fix;
* on events: MODE on a mode change, MSG for every STATUSTEXT, PARM for every
  parameter change, SIDS when an excitation starts.

The log opens at arming and closes after the step that disarms. The file is flushed
to the operating system every ``flush_interval`` seconds of vehicle time, so a
crashed process loses at most that much.
"""

from __future__ import annotations

import math
import time as _time
from typing import BinaryIO, Callable

from autopilot.onboard_log.dataflash import DataFlashWriter
from autopilot.onboard_log.messages import MESSAGES, RCOU_CHANNELS
from autopilot.onboard_log.store import LogStore

__all__ = ["OnboardLogger", "FIRMWARE_NAMES", "pressure_at"]

FIRMWARE_NAMES = {"heli": "ArduCopter V4.5.0 (skyloop heli)", "plane": "ArduPlane V4.5.0 (skyloop)"}
GRAVITY = 9.80665
_GPS_EPOCH_UNIX = 315964800   # 1980-01-06 in Unix time
_GPS_LEAP_SECONDS = 18
_SLOW_EVERY = 0.1             # s: CTUN and BARO at 10 Hz, as ArduCopter's ten-hertz loop
_INT16 = (-32768, 32767)


def pressure_at(altitude_amsl: float) -> float:
    """ISA static pressure (Pa) at ``altitude_amsl`` metres."""
    return 101325.0 * (1.0 - 2.25577e-5 * altitude_amsl) ** 5.25588


class OnboardLogger:
    """Writes one vehicle's logs into a :class:`LogStore`.

    Parameters
    ----------
    store : LogStore
    flight : FlightController
    unix_clock : callable() -> float
        Unix time (GPS week and ms, log times); read once per log.
    flush_interval : float
        Vehicle seconds between flushes.
    """

    def __init__(self, store: LogStore, flight, unix_clock: Callable[[], float] = _time.time,
                 flush_interval: float = 0.5):
        self.store = store
        self.flight = flight
        self.params = flight.params
        self.unix_clock = unix_clock
        self.flush_interval = flush_interval
        self.log_id: int | None = None
        self.path = None
        self._file: BinaryIO | None = None
        self._writer: DataFlashWriter | None = None
        self._mode = None
        self._sid_run = 0
        self._gps_time = None
        self._last_flush = 0.0
        self._last_slow = -math.inf
        self._unix_offset = 0.0
        self.params.subscribe(self._param_changed)

    # -- the runner's calls -----------------------------------------------------
    def update(self) -> None:
        """Log the control step that just ran (opens and closes logs with arming)."""
        fc = self.flight
        if fc.armed and self._writer is None:
            self._open()
        if self._writer is None:
            return
        self._write_step()
        if not fc.armed:
            self.close()
        elif fc.time - self._last_flush >= self.flush_interval:
            self.flush()

    def message(self, severity: int, text: str) -> None:
        """A STATUSTEXT for the pilot: logged as MSG while a log is open."""
        if self._writer is not None:
            self._writer.write("MSG", self._now_us(), text.encode("utf-8", "replace")[:64])

    def flush(self) -> None:
        """Hand buffered records to the operating system."""
        if self._file is not None:
            self._file.flush()
            self._last_flush = self.flight.time

    def close(self) -> None:
        """Close the open log (idempotent)."""
        if self._file is not None:
            self._file.flush()
            self._file.close()
        self._file = None
        self._writer = None

    @property
    def logging(self) -> bool:
        return self._writer is not None

    # -- internals ----------------------------------------------------------------
    def _now_us(self) -> int:
        return int(round(self.flight.time * 1e6))

    def _open(self) -> None:
        fc = self.flight
        self.log_id, self.path = self.store.new_log()
        self._file = open(self.path, "wb", buffering=1 << 16)
        self._writer = w = DataFlashWriter(self._file, MESSAGES)
        self._unix_offset = self.unix_clock() - fc.time
        now = self._now_us()
        w.write_header(now)
        w.write("MSG", now, FIRMWARE_NAMES.get(fc.vehicle_type, "skyloop").encode())
        w.write("MSG", now, f"Log {self.log_id} opened at arming".encode())
        for spec in self.params.specs:
            w.write("PARM", now, spec.name.encode(), self.params.get(spec.name), float(spec.default))
        self._mode = None
        self._sid_run = fc.sysid.run_id if not fc.sysid.active else fc.sysid.run_id - 1
        self._gps_time = None
        self._last_slow = -math.inf
        self.flush()

    def _param_changed(self, name: str, value: float) -> None:
        if self._writer is not None:
            spec = self.params.spec(name)
            self._writer.write("PARM", self._now_us(), name.encode(), float(value), float(spec.default))

    def _write_step(self) -> None:
        fc = self.flight
        w = self._writer
        now = self._now_us()
        nav = fc.nav
        frame = fc.last_frame
        pilot = fc.pilot
        heli = fc.vehicle_type == "heli"
        mode = fc.mode.mode_number
        if mode != self._mode:
            w.write("MODE", now, mode, mode, 0)
            self._mode = mode
        sysid = fc.sysid
        if sysid.active and sysid.run_id != self._sid_run:
            s = sysid.setup
            w.write("SIDS", sysid.start_us, s.axis, s.magnitude, s.f_start_hz, s.f_stop_hz, s.t_fade_in,
                    s.const_freq if s.type in (0, 1) else 0.0, s.t_rec, s.t_fade_out)
            self._sid_run = sysid.run_id
        # ATT: centidegrees, desired from the controllers
        des_yaw = pilot.nav_bearing(nav)
        w.write("ATT", now, _cdeg(pilot.nav_roll), _cdeg(nav.roll), _cdeg(pilot.nav_pitch), _cdeg(nav.pitch),
                _cdeg_heading(des_yaw), _cdeg_heading(nav.yaw), 0, 0, 3)
        gyro = frame.gyro if frame is not None else nav.rates
        accel = frame.accel if frame is not None else (0.0, 0.0, -GRAVITY)
        if heli:
            targets = pilot.attitude.rate_targets
            lat, lon, col, ped = pilot.outputs
            accel_up_target = -getattr(pilot, "accel_target", (0.0, 0.0, 0.0))[2]
            w.write("RATE", now, math.degrees(targets[0]), math.degrees(nav.rates[0]), lat,
                    math.degrees(targets[1]), math.degrees(nav.rates[1]), lon,
                    math.degrees(targets[2]), math.degrees(nav.rates[2]), ped,
                    100.0 * accel_up_target, 100.0 * _vertical_accel(nav, accel), pilot.throttle_fraction(),
                    0.0)
        rate = int(round(1.0 / fc.dt)) if fc.dt > 0 else 0
        w.write("IMU", now, 0, float(gyro[0]), float(gyro[1]), float(gyro[2]),
                float(accel[0]), float(accel[1]), float(accel[2]), 0, 0, 25.0, 1, 1, rate, rate)
        pwm = fc.output.pwm()
        if len(pwm) != RCOU_CHANNELS:
            pwm = (tuple(pwm) + (0,) * RCOU_CHANNELS)[:RCOU_CHANNELS]
        w.write("RCOU", now, *pwm)
        if sysid.active:
            s = sysid
            w.write("SIDD", now, s.time, s.sample, s.frequency, *(math.degrees(g) for g in gyro),
                    *(float(a) for a in accel))
        if frame is not None and frame.gps.time != self._gps_time and frame.gps.valid:
            self._gps_time = frame.gps.time
            self._write_gps(now, frame.gps)
        if fc.time - self._last_slow >= _SLOW_EVERY - 1e-9:
            self._last_slow = fc.time
            self._write_slow(now, frame, heli)

    def _write_gps(self, now: int, gps) -> None:
        gps_seconds = self._unix_offset + gps.time - _GPS_EPOCH_UNIX + _GPS_LEAP_SECONDS
        week = int(gps_seconds // 604800)
        week_ms = int(round((gps_seconds - week * 604800) * 1000.0)) % (604800 * 1000)
        vn, ve, vd = gps.vel_ned
        speed = math.hypot(vn, ve)
        course = math.degrees(math.atan2(ve, vn)) % 360.0
        self._writer.write("GPS", now, 0, int(gps.fix_type), week_ms, week, int(gps.satellites),
                           _clamp_int(gps.hdop * 100.0, 0, 32767), _e7(gps.lat_deg), _e7(gps.lon_deg),
                           _clamp_int(gps.alt_amsl * 100.0, -2 ** 31, 2 ** 31 - 1), speed, course, vd, 0.0, 1)

    def _write_slow(self, now: int, frame, heli: bool) -> None:
        fc = self.flight
        nav = fc.nav
        home_alt = fc.home.alt_amsl if fc.home is not None else 0.0
        baro = frame.baro_alt if frame is not None else math.nan
        healthy = math.isfinite(baro)
        climb = -nav.velocity_ned[2]
        self._writer.write("BARO", now, 0, (baro - home_alt) if healthy else 0.0,
                           pressure_at(baro) if healthy else 0.0, 2500, climb, int(fc.time * 1000) & 0xFFFFFFFF,
                           0.0, 25.0, 1 if healthy else 0)
        height = fc.height_above_home()
        target = fc.mode.nav_target() if fc.armed else None
        desired = fc.home_ned[2] - target[2] if target is not None and len(target) == 3 else height
        if heli:
            hover = 0.5 * (fc.params.get("H_COL_HOVER") + 1.0)
            desired_climb = -fc.pilot.position.vel_target[2]
        else:
            hover = fc.pilot.tecs.params.thr_cruise
            desired_climb = 0.0
        self._writer.write("CTUN", now, 0.5, 0.0, fc.pilot.throttle_fraction(), hover, desired, height,
                           _clamp_int((baro - home_alt) * 100.0 if healthy else 0.0, -2 ** 31, 2 ** 31 - 1),
                           0.0, 0.0, 0.0, _clamp_int(desired_climb * 100.0, *_INT16),
                           _clamp_int(climb * 100.0, *_INT16), 0.0)


def _vertical_accel(nav, accel) -> float:
    """Upward acceleration in the earth frame (m/s/s) from the body specific force."""
    sr, cr = math.sin(nav.roll), math.cos(nav.roll)
    sp, cp = math.sin(nav.pitch), math.cos(nav.pitch)
    down = -sp * accel[0] + sr * cp * accel[1] + cr * cp * accel[2]
    return -(down + GRAVITY)


def _clamp_int(value: float, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        return 0
    v = round(value)
    return int(hi if v > hi else (lo if v < lo else v))


def _cdeg(angle: float) -> int:
    # Inlined _clamp_int to int16: four of these per period.
    x = math.degrees(angle) * 100.0
    if not math.isfinite(x):
        return 0
    v = round(x)
    return int(32767 if v > 32767 else (-32768 if v < -32768 else v))


def _cdeg_heading(angle: float) -> int:
    if not math.isfinite(angle):
        return 0
    return int(round((math.degrees(angle) % 360.0) * 100.0)) % 36000


def _e7(deg: float) -> int:
    return _clamp_int(deg * 1e7, -2 ** 31, 2 ** 31 - 1)
