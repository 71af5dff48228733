"""Helicopter attitude controller: angle loops feeding body-rate PIDs (the inner loop).

As in the thesis's cascade and ArduPilot's AC_AttitudeControl_Heli: the angle
error (roll, pitch, heading) becomes an Euler-rate demand through a P gain and
a rate limit, is converted to body rates, and each body rate is held by a PID
with feed-forward whose output is the cyclic (lateral, longitudinal) or pedal
stick. With the rotor's flapping the cyclic-to-rate response is close to first
order, which is what makes the rate feed-forward effective.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.control.pid import Pid, PidGains, pid_specs
from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import clamp, wrap_pi
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = ["HeliAttitudeParams", "HeliTrimParams", "HELI_ATTITUDE_PARAMS", "HeliAttitudeControl"]


@dataclass(frozen=True)
class HeliAttitudeParams:
    """Angle-loop gains and rate limits (``ATC_*``)."""

    ang_rll_p: float
    ang_pit_p: float
    ang_yaw_p: float
    rate_r_max: float
    rate_p_max: float
    rate_y_max: float


@dataclass(frozen=True)
class HeliTrimParams:
    """Trim and limits of the swashplate and tail (``H_*``)."""

    col_hover: float
    col_zero_thrst: float
    col_land_min: float
    yaw_trim: float
    cyc_max: float


HELI_ATTITUDE_PARAMS = (
    param_group(
        "ATC_",
        ParamSpec("ANG_RLL_P", 5.0, "1/s", (0.5, 20.0), increment=0.1,
                  description="Roll angle error to roll rate demand"),
        ParamSpec("ANG_PIT_P", 5.0, "1/s", (0.5, 20.0), increment=0.1,
                  description="Pitch angle error to pitch rate demand"),
        ParamSpec("ANG_YAW_P", 3.0, "1/s", (0.5, 20.0), increment=0.1,
                  description="Heading error to yaw rate demand"),
        ParamSpec("RATE_R_MAX", 120.0, "deg/s", (10.0, 720.0), increment=1.0,
                  description="Maximum roll rate demand"),
        ParamSpec("RATE_P_MAX", 120.0, "deg/s", (10.0, 720.0), increment=1.0,
                  description="Maximum pitch rate demand"),
        ParamSpec("RATE_Y_MAX", 60.0, "deg/s", (10.0, 720.0), increment=1.0,
                  description="Maximum yaw rate demand"),
    ),
    pid_specs("ATC_RAT_RLL_", 0.15, 0.4, 0.003, ff=0.8, imax=0.3, fltd=20.0, what="Roll rate"),
    pid_specs("ATC_RAT_PIT_", 0.15, 0.4, 0.003, ff=0.8, imax=0.3, fltd=20.0, what="Pitch rate"),
    pid_specs("ATC_RAT_YAW_", 0.4, 0.3, 0.0, ff=0.3, imax=0.5, fltd=20.0, what="Yaw rate"),
    param_group(
        "H_",
        ParamSpec("COL_HOVER", 0.35, "", (-1.0, 1.0), increment=0.01,
                  description="Collective (normalised) that holds hover"),
        ParamSpec("COL_ZERO_THRST", -0.05, "", (-1.0, 1.0), increment=0.01, user="Advanced",
                  description="Collective (normalised) giving zero main-rotor thrust"),
        ParamSpec("COL_LAND_MIN", -0.15, "", (-1.0, 1.0), increment=0.01, user="Advanced",
                  description="Collective (normalised) held while landed"),
        ParamSpec("YAW_TRIM", 0.28, "", (-1.0, 1.0), increment=0.01,
                  description="Fixed pedal offset countering rotor torque in hover"),
        ParamSpec("CYC_MAX", 0.8, "", (0.1, 1.0), increment=0.01, user="Advanced",
                  description="Cyclic output limit (normalised)"),
    ),
)


class HeliAttitudeControl:
    """Angle → body-rate → stick for roll, pitch and yaw.

    Parameters
    ----------
    params : ParamStore
        Holding :data:`HELI_ATTITUDE_PARAMS`.
    """

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, HeliAttitudeParams, "ATC_")
        self._trim = BoundParams(params, HeliTrimParams, "H_")
        b_r = BoundParams(params, PidGains, "ATC_RAT_RLL_")
        b_p = BoundParams(params, PidGains, "ATC_RAT_PIT_")
        b_y = BoundParams(params, PidGains, "ATC_RAT_YAW_")
        self.roll_rate = Pid(lambda: b_r.value)
        self.pitch_rate = Pid(lambda: b_p.value)
        self.yaw_rate = Pid(lambda: b_y.value)
        self.rate_targets = (0.0, 0.0, 0.0)

    @property
    def trim(self) -> HeliTrimParams:
        return self._trim.value

    def reset(self) -> None:
        """Clear the integrators (on the ground, at mode changes into manual flight)."""
        self.roll_rate.reset()
        self.pitch_rate.reset()
        self.yaw_rate.reset()

    def update(self, nav: NavState, roll: float, pitch: float, dt: float,
               yaw: float | None = None, yaw_rate: float = 0.0,
               relax: bool = False,
               rate_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[float, float, float]:
        """Sticks ``(lateral, longitudinal, pedal)`` that fly the demanded attitude.

        Parameters
        ----------
        roll, pitch : float
            Demanded angles (rad).
        yaw : float, optional
            Demanded heading (rad); ``None`` flies ``yaw_rate`` instead.
        yaw_rate : float
            Feed-forward (or, without ``yaw``, the demanded) heading rate (rad/s).
        relax : bool
            On the ground: hold the integrators at zero.
        rate_offset : (p, q, r)
            Added to the body-rate targets after the angle loop (rad/s): the
            rate-level system-identification input, as ArduPilot's ``rate_bf_*_sysid``.
        """
        p = self._p.value
        rmax = math.radians(p.rate_r_max)
        pmax = math.radians(p.rate_p_max)
        ymax = math.radians(p.rate_y_max)
        roll_dot = clamp(p.ang_rll_p * (roll - nav.roll), -rmax, rmax)
        pitch_dot = clamp(p.ang_pit_p * (pitch - nav.pitch), -pmax, pmax)
        if yaw is None:
            yaw_dot = clamp(yaw_rate, -ymax, ymax)
        else:
            yaw_dot = clamp(p.ang_yaw_p * wrap_pi(yaw - nav.yaw) + yaw_rate, -ymax, ymax)
        # Euler-angle rates to body rates (inverse kinematics of the 3-2-1 sequence).
        sr, cr = math.sin(nav.roll), math.cos(nav.roll)
        sp, cp = math.sin(nav.pitch), math.cos(nav.pitch)
        p_t = roll_dot - sp * yaw_dot
        q_t = cr * pitch_dot + sr * cp * yaw_dot
        r_t = -sr * pitch_dot + cr * cp * yaw_dot
        p_t, q_t, r_t = p_t + rate_offset[0], q_t + rate_offset[1], r_t + rate_offset[2]
        self.rate_targets = (p_t, q_t, r_t)
        trim = self._trim.value
        lim = trim.cyc_max
        if relax:
            self.reset()
            dt_i = 0.0
        else:
            dt_i = dt
        rates = nav.rates
        lat = self.roll_rate.update(p_t, rates[0], dt_i, out_min=-lim, out_max=lim)
        lon = self.pitch_rate.update(q_t, rates[1], dt_i, out_min=-lim, out_max=lim)
        ped = self.yaw_rate.update(r_t, rates[2], dt_i, out_min=-1.0 - trim.yaw_trim,
                                   out_max=1.0 - trim.yaw_trim)
        return lat, lon, clamp(ped + trim.yaw_trim, -1.0, 1.0)
