"""The emulator's plane loops, vectorised over a batch of vehicles.

The same laws the autopilot flies (``autopilot/flight/control``: ``pid``,
``plane_attitude``, ``tecs``), written on arrays of shape ``(n,)`` so a Monte Carlo
batch costs one numpy operation per term instead of ``n`` Python calls. The ground
station may not import the autopilot (``tests/meta/test_layering.py``), so the laws are
restated here, formula for formula; ``tests/gcs/verify/test_loops.py`` holds the
defaults against the autopilot's parameter table and both implementations against each
other on the same inputs.

* :class:`BatchPid` — AC_PID with feed-forward, filtered derivative, clamped and
  conditional integration;
* :class:`BatchAttitude` — bank and pitch → surfaces (rate demand over the time
  constant, speed scaling, pitch-rate limits, yaw damper with wash-out);
* :class:`BatchTecs` — total energy control: height and airspeed → pitch and
  throttle, or the airspeed-hold autothrottle while another law flies the pitch.

Surfaces are in the airframe's convention (Beard & McLain: +δe nose down, +δr nose
left), radians, as :class:`sim.fixedwing` takes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PidGains", "PlaneLoopParams", "TecsParams", "BatchPid", "BatchAttitude", "BatchTecs",
           "GRAVITY", "clip", "speed_scaler"]

GRAVITY = 9.81
_MIN_TAS = 3.0            # m/s floor in TECS's divisions by airspeed
_SCALER = (0.5, 2.0)      # speed-scaler limits
_YAW_WASHOUT = 0.996008   # per 20 ms (ArduPilot's yaw-rate high-pass)


@dataclass(frozen=True)
class PidGains:
    """``<prefix>P I D FF IMAX FLTD`` of one rate loop (FLTD in Hz, 0 = unfiltered)."""

    p: float
    i: float
    d: float
    ff: float
    imax: float
    fltd: float


@dataclass(frozen=True)
class TecsParams:
    """``TECS_*`` (defaults: the emulator's)."""

    clmb_max: float = 5.0
    sink_min: float = 3.0
    sink_max: float = 5.0
    time_const: float = 4.0
    thr_damp: float = 0.5
    ptch_damp: float = 0.3
    integ_gain: float = 0.1
    spdweight: float = 1.0
    vert_acc: float = 4.0
    hdem_tconst: float = 3.0
    spd_omega: float = 2.0
    rll2thr: float = 10.0
    pitch_max: float = 15.0     # deg
    pitch_min: float = -15.0    # deg
    thr_cruise: float = 0.6
    thr_max: float = 1.0
    thr_min: float = 0.0
    spd_min: float = 18.0
    spd_max: float = 32.0


@dataclass(frozen=True)
class PlaneLoopParams:
    """The attitude-loop parameters of the plane (``PTCH2SRV_*``, ``RLL2SRV_*``, ``YAW2SRV_*``,
    ``SURF_*``, limits), defaults as the emulator's, and its TECS set."""

    pitch: PidGains = PidGains(0.4, 0.3, 0.01, 0.6, 0.4, 20.0)
    roll: PidGains = PidGains(0.08, 0.15, 0.003, 0.15, 0.15, 20.0)
    ptch_tconst: float = 0.5
    ptch_rmax_up: float = 45.0      # deg/s
    ptch_rmax_dn: float = 45.0      # deg/s
    ptch_rll: float = 1.0
    rll_tconst: float = 0.5
    rll_rmax: float = 75.0          # deg/s
    yaw_damp: float = 0.3
    yaw_rll: float = 1.0
    ail_max: float = 0.5            # rad
    elev_max: float = 0.6           # rad
    rud_max: float = 0.5            # rad
    roll_limit_deg: float = 45.0
    ptch_lim_max_deg: float = 20.0
    ptch_lim_min_deg: float = -25.0
    scaling_speed: float = 25.0
    airspeed_cruise: float = 25.0
    tecs: TecsParams = TecsParams()


def clip(x, lo, hi):
    """``min(max(x, lo), hi)`` elementwise: np.clip's dispatch costs more than the work at
    these sizes, and the loops call it a dozen times per step."""
    return np.minimum(np.maximum(x, lo), hi)


class BatchPid:
    """AC_PID on arrays (see ``autopilot.flight.control.pid.Pid``)."""

    def __init__(self, gains: PidGains, n: int):
        self.g = gains
        self.integrator = np.zeros(n)
        self._last_error = np.zeros(n)
        self._derivative = np.zeros(n)
        self._started = False

    def update(self, target, measured, dt, out_min, out_max):
        g = self.g
        error = target - measured
        if self._started:
            raw = (error - self._last_error) / dt
        else:
            raw = np.zeros_like(error)
            self._started = True
        if g.fltd > 0.0:
            alpha = dt / (dt + 1.0 / (2.0 * math.pi * g.fltd))
            self._derivative = self._derivative + alpha * (raw - self._derivative)
        else:
            self._derivative = raw
        self._last_error = error
        p_term = g.p * error
        d_term = g.d * self._derivative
        ff_term = g.ff * target
        if g.i > 0.0:
            candidate = clip(self.integrator + g.i * error * dt, -g.imax, g.imax)
            unsat = p_term + candidate + d_term + ff_term
            delta = candidate - self.integrator
            blocked = ((unsat > out_max) & (delta > 0.0)) | ((unsat < out_min) & (delta < 0.0))
            self.integrator = np.where(blocked, self.integrator, candidate)
        else:
            self.integrator = np.zeros_like(error)
        return clip(p_term + self.integrator + d_term + ff_term, out_min, out_max)


def speed_scaler(airspeed, scaling_speed):
    """``scaling_speed / airspeed`` within 0.5…2."""
    return clip(scaling_speed / np.maximum(airspeed, 1e-6), *_SCALER)


class BatchAttitude:
    """Bank and pitch demands → aileron, elevator, rudder (rad, airframe convention)."""

    def __init__(self, params: PlaneLoopParams, n: int):
        self.p = params
        self.pitch_rate = BatchPid(params.pitch, n)
        self.roll_rate = BatchPid(params.roll, n)
        self._r_hp = np.zeros(n)
        self._r_last = np.zeros(n)

    def preload(self, elevator, airspeed) -> None:
        """Start so the first elevator output is ``elevator`` (``PlaneAttitudeControl.reset``)."""
        scale = speed_scaler(airspeed, self.p.scaling_speed)
        s = self.p
        self.pitch_rate.integrator = clip(-np.asarray(elevator, float), -s.elev_max, s.elev_max) / scale

    def update(self, sig, bank, pitch, dt):
        """``sig``: :func:`gcs.verify.batchsim.signals` of the vehicles; returns (δe, δa, δr)."""
        s = self.p
        roll_max = math.radians(s.roll_limit_deg)
        bank = clip(bank, -roll_max, roll_max)
        pitch = clip(pitch, math.radians(s.ptch_lim_min_deg), math.radians(s.ptch_lim_max_deg))
        airspeed = sig["airspeed"]
        scale = speed_scaler(airspeed, s.scaling_speed)
        v = np.maximum(np.where(airspeed > 1.0, airspeed, s.scaling_speed), 0.5 * s.scaling_speed)
        roll_now = clip(sig["roll"], -1.4, 1.4)
        theta = sig["pitch"]
        # roll
        p_dem = (bank - sig["roll"]) / s.rll_tconst
        if s.rll_rmax > 0.0:
            p_dem = clip(p_dem, -math.radians(s.rll_rmax), math.radians(s.rll_rmax))
        a_lim = s.ail_max / scale
        aileron = scale * self.roll_rate.update(p_dem, sig["p"], dt, -a_lim, a_lim)
        # pitch (nose-up positive, negated for the airframe at the end)
        turn_q = (s.ptch_rll * GRAVITY / v * np.tan(roll_now) * np.sin(roll_now) * np.cos(theta))
        q_dem = (pitch - theta) / s.ptch_tconst * np.cos(roll_now) + turn_q
        if s.ptch_rmax_up > 0.0:
            q_dem = np.minimum(q_dem, math.radians(s.ptch_rmax_up))
        if s.ptch_rmax_dn > 0.0:
            q_dem = np.maximum(q_dem, -math.radians(s.ptch_rmax_dn))
        e_lim = s.elev_max / scale
        nose_up = scale * self.pitch_rate.update(q_dem, sig["q"], dt, -e_lim, e_lim)
        # yaw damper on the washed-out yaw rate away from the coordinated turn
        r_err = sig["r"] - s.yaw_rll * GRAVITY / v * np.sin(roll_now) * np.cos(theta)
        self._r_hp = _YAW_WASHOUT ** (dt / 0.02) * self._r_hp + r_err - self._r_last
        self._r_last = r_err
        yaw_right = scale * s.yaw_damp * (-self._r_hp)
        return (clip(-nose_up, -s.elev_max, s.elev_max), clip(aileron, -s.ail_max, s.ail_max),
                clip(-yaw_right, -s.rud_max, s.rud_max))


class BatchTecs:
    """Total energy control on arrays (see ``autopilot.flight.control.tecs.Tecs``)."""

    def __init__(self, params: TecsParams, n: int):
        self.p = params
        self.n = n

    def initialise(self, sig, throttle) -> None:
        p = self.p
        tas = np.maximum(sig["airspeed"], _MIN_TAS)
        self.tas = tas.copy()
        self.tas_rate = np.zeros(self.n)
        self._speed_integ = np.zeros(self.n)
        self.tas_dem = clip(tas, p.spd_min, p.spd_max)
        self.hgt_ref = sig["h"].copy()
        self.hgt_rate_ref = sig["climb"].copy()
        self.pitch_dem = sig["pitch"].copy()
        self._integ_seb = sig["pitch"] * (np.maximum(tas, _MIN_TAS) * p.time_const * GRAVITY)
        throttle = np.broadcast_to(np.asarray(throttle, float), (self.n,))
        self._integ_thr = throttle - p.thr_cruise
        self.throttle = throttle.copy()
        self.underspeed = np.zeros(self.n, bool)

    def _update_speed(self, sig, accel_x, dt):
        p = self.p
        err = np.maximum(sig["airspeed"], _MIN_TAS) - self.tas
        w = p.spd_omega
        self._speed_integ = self._speed_integ + err * w * w * dt
        self.tas_rate = self._speed_integ + accel_x + err * w * math.sqrt(2.0)
        self.tas = np.maximum(self.tas + self.tas_rate * dt, _MIN_TAS)

    def step(self, sig, accel_x, hgt_dem, airspeed_dem, dt, follow_height=False):
        """One step; returns (pitch demand, throttle). ``follow_height``: autothrottle only."""
        p = self.p
        h, climb = sig["h"], sig["climb"]
        self._update_speed(sig, accel_x, dt)
        ste_rate_max = p.clmb_max * GRAVITY
        ste_rate_min = -p.sink_min * GRAVITY
        # airspeed demand, rate-limited by half of what the throttle can add or remove
        target = min(max(airspeed_dem, p.spd_min), max(p.spd_min, p.spd_max))
        up, down = 0.5 * ste_rate_max / self.tas, 0.5 * ste_rate_min / self.tas
        step = clip(target - self.tas_dem, down * dt, up * dt)
        self.tas_dem = self.tas_dem + step
        tas_rate_dem = step / dt
        if follow_height:
            self.hgt_ref, self.hgt_rate_ref = h, climb
        else:
            err = hgt_dem - self.hgt_ref
            rate = clip(err / p.hdem_tconst, -p.sink_max, p.clmb_max)
            stop = np.sqrt(2.0 * p.vert_acc * np.abs(err))
            rate = clip(rate, -stop, stop)
            dv = p.vert_acc * dt
            self.hgt_rate_ref = self.hgt_rate_ref + clip(rate - self.hgt_rate_ref, -dv, dv)
            self.hgt_ref = self.hgt_ref + self.hgt_rate_ref * dt
        thr_lo, thr_hi = min(p.thr_min, p.thr_max), p.thr_max
        self.underspeed = (((self.tas < 0.9 * p.spd_min) & (self.throttle >= 0.95 * thr_hi))
                           | (self.underspeed & (h < self.hgt_ref)))
        spe_dem = self.hgt_ref * GRAVITY
        ske_dem = 0.5 * self.tas_dem * self.tas_dem
        spe_rate_dem = self.hgt_rate_ref * GRAVITY
        ske_rate_dem = self.tas * tas_rate_dem
        spe_est = h * GRAVITY
        ske_est = 0.5 * self.tas * self.tas
        spe_rate = climb * GRAVITY
        ske_rate = self.tas * self.tas_rate
        # throttle: total energy
        span = ste_rate_max - ste_rate_min
        ste_err = (spe_dem - spe_est) + (ske_dem - ske_est)
        ste_rate_dem = clip(spe_rate_dem + ske_rate_dem, ste_rate_min, ste_rate_max)
        cos_bank = np.maximum(np.cos(sig["roll"]), 0.1)
        ste_rate_dem = ste_rate_dem + p.rll2thr * (1.0 / cos_bank - 1.0)
        ste_rate_err = ste_rate_dem - (spe_rate + ske_rate)
        k_thr = 1.0 / (p.time_const * span)
        ff = np.where(ste_rate_dem >= 0.0,
                      p.thr_cruise + ste_rate_dem / ste_rate_max * (thr_hi - p.thr_cruise),
                      p.thr_cruise + ste_rate_dem / -ste_rate_min * (p.thr_cruise - thr_lo))
        pd = (ste_err + ste_rate_err * p.thr_damp) * k_thr + ff
        if p.integ_gain > 0.0:
            candidate = self._integ_thr + ste_err * p.integ_gain * dt * k_thr
            held = self._integ_thr
            integ = clip(candidate, np.minimum(thr_lo - pd, held), np.maximum(thr_hi - pd, held))
            integ = clip(integ, -1.0, 1.0)
            self._integ_thr = np.where(self.underspeed, held, integ)
        else:
            self._integ_thr = np.zeros(self.n)
        throttle = np.where(self.underspeed, thr_hi, pd + self._integ_thr)
        self.throttle = clip(throttle, thr_lo, thr_hi)
        # pitch: energy balance
        ske_w = np.where(self.underspeed, 2.0, min(max(p.spdweight, 0.0), 2.0))
        spe_w = 2.0 - ske_w
        seb_err = (spe_dem * spe_w - ske_dem * ske_w) - (spe_est * spe_w - ske_est * ske_w)
        seb_rate_dem = spe_rate_dem * spe_w - ske_rate_dem * ske_w
        seb_rate_err = seb_rate_dem - (spe_rate * spe_w - ske_rate * ske_w)
        gain_inv = self.tas * p.time_const * GRAVITY
        temp = seb_err + seb_rate_err * p.ptch_damp + seb_rate_dem * p.time_const
        pmax, pmin = math.radians(p.pitch_max), math.radians(p.pitch_min)
        if p.integ_gain > 0.0:
            candidate = self._integ_seb + seb_err * p.integ_gain * dt
            self._integ_seb = clip(candidate, np.minimum(pmin * gain_inv - temp, self._integ_seb),
                                      np.maximum(pmax * gain_inv - temp, self._integ_seb))
        pitch_unc = clip((temp + self._integ_seb) / gain_inv, pmin, pmax)
        incr = dt * p.vert_acc / self.tas
        self.pitch_dem = clip(pitch_unc, self.pitch_dem - incr, self.pitch_dem + incr)
        return self.pitch_dem, self.throttle
