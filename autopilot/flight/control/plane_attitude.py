"""Fixed-wing attitude control: bank and pitch → body rate → surface, and the turn coordinator.

As ArduPilot's AP_RollController / AP_PitchController / AP_YawController:

* roll: the bank error over ``RLL2SRV_TCONST`` is a roll-rate demand (limited
  to ``RLL2SRV_RMAX``); a PID with feed-forward (``RLL2SRV_P/I/D/FF/IMAX``)
  holds it;
* pitch: the same with ``PTCH2SRV_*``, plus the pitch rate a level banked turn
  needs (``g/V·tan φ·sin φ``, scaled by ``PTCH2SRV_RLL``);
* yaw: the rudder damps the (washed-out) yaw rate relative to the
  coordinated-turn rate (``YAW2SRV_DAMP``, ``YAW2SRV_RLL``); an integrator
  (``YAW2SRV_INT``) of that rate plus ``YAW2SRV_SLIP`` times the lateral
  specific force removes sideslip; ``KFF_RDDRMIX`` mixes aileron into rudder.

System identification (``SID_AXIS`` 24–28, :mod:`autopilot.flight.excitation.setup`)
enters through :meth:`PlaneAttitudeControl.set_excitation`: an angle input is added to
the bank or pitch demand before its limits (as ArduPlane's SystemID adds to
``nav_roll_cd`` / ``nav_pitch_cd``); a rate input to the roll- or pitch-rate demand
after the angle loop and its ``*_RMAX*`` limit (as ArduCopter's
``rate_bf_*_sysid``), or to the yaw damper's rate demand after the wash-out, so the
input reaches each loop unfiltered.

Rate loops are scaled by ``SCALING_SPEED / airspeed`` (limited to 0.5…2): the
rate a deflection gives grows with airspeed. Demands are limited to
``ROLL_LIMIT_DEG`` and ``PTCH_LIM_MIN_DEG…PTCH_LIM_MAX_DEG``; deflections to
``SURF_*_MAX``. Integrators are clamped and do not grow while their surface is
saturated.

:class:`SurfaceDemand` is in the airframe's convention: radians, positive
aileron rolls right, positive elevator pitches nose *down*, positive rudder
yaws nose *left* (Beard & McLain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.control.pid import Pid, PidGains, pid_specs
from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import clamp, rotate_inverse
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = [
    "SurfaceDemand", "SurfaceLimits", "RollParams", "PitchParams", "YawParams", "AttitudeLimits",
    "PLANE_ATTITUDE_PARAMS", "PlaneAttitudeControl", "speed_scaler", "specific_force_body",
]

GRAVITY = 9.81
SCALER_MIN, SCALER_MAX = 0.5, 2.0
YAW_INT_MAX = 0.3  # rad/s of yaw-rate demand the sideslip integrator may add
YAW_WASHOUT = 0.996008  # per 20 ms: ArduPilot's yaw-rate high-pass (about 5 s)


@dataclass(frozen=True, slots=True)
class SurfaceDemand:
    """Surface deflections (rad) in the airframe's sign convention (module docstring)."""

    aileron: float
    elevator: float
    rudder: float


@dataclass(frozen=True)
class SurfaceLimits:
    """``SURF_*``: largest deflection of each surface (rad)."""

    ail_max: float
    elev_max: float
    rud_max: float


@dataclass(frozen=True)
class RollParams:
    """``RLL2SRV_TCONST`` and ``RLL2SRV_RMAX``."""

    tconst: float
    rmax: float


@dataclass(frozen=True)
class PitchParams:
    """``PTCH2SRV_TCONST``, ``RMAX_UP``, ``RMAX_DN`` and ``RLL``."""

    tconst: float
    rmax_up: float
    rmax_dn: float
    rll: float


@dataclass(frozen=True)
class YawParams:
    """``YAW2SRV_*`` turn coordinator gains."""

    damp: float
    rll: float
    slip: float
    int: float


@dataclass(frozen=True)
class AttitudeLimits:
    """Bank and pitch demand limits (deg) and the speed the gains are tuned at."""

    roll_limit_deg: float
    ptch_lim_max_deg: float
    ptch_lim_min_deg: float
    scaling_speed: float
    kff_rddrmix: float


PLANE_ATTITUDE_PARAMS = (
    param_group(
        "SURF_",
        ParamSpec("AIL_MAX", 0.5, "rad", (0.01, 1.5), increment=0.01,
                  description="Largest aileron deflection"),
        ParamSpec("ELEV_MAX", 0.6, "rad", (0.01, 1.5), increment=0.01,
                  description="Largest elevator deflection"),
        ParamSpec("RUD_MAX", 0.5, "rad", (0.01, 1.5), increment=0.01,
                  description="Largest rudder deflection"),
    ),
    param_group(
        "RLL2SRV_",
        ParamSpec("TCONST", 0.5, "s", (0.2, 2.0), increment=0.05,
                  description="Time constant from bank error to roll-rate demand"),
        ParamSpec("RMAX", 75.0, "deg/s", (0.0, 180.0), increment=1.0,
                  description="Largest roll-rate demand (0 = no limit)"),
    ),
    pid_specs("RLL2SRV_", 0.08, 0.15, 0.003, ff=0.15, imax=0.15, fltd=20.0, what="Roll rate",
              p_max=5.0, imax_max=1.5),
    param_group(
        "PTCH2SRV_",
        ParamSpec("TCONST", 0.5, "s", (0.2, 2.0), increment=0.05,
                  description="Time constant from pitch error to pitch-rate demand"),
        ParamSpec("RMAX_UP", 45.0, "deg/s", (0.0, 180.0), increment=1.0,
                  description="Largest nose-up pitch-rate demand (0 = no limit)"),
        ParamSpec("RMAX_DN", 45.0, "deg/s", (0.0, 180.0), increment=1.0,
                  description="Largest nose-down pitch-rate demand (0 = no limit)"),
        ParamSpec("RLL", 1.0, "", (0.5, 2.0), increment=0.05,
                  description="Scale of the pitch rate added to hold height in a banked turn"),
    ),
    pid_specs("PTCH2SRV_", 0.4, 0.3, 0.01, ff=0.6, imax=0.4, fltd=20.0, what="Pitch rate",
              p_max=5.0, imax_max=1.5),
    param_group(
        "YAW2SRV_",
        ParamSpec("DAMP", 0.3, "", (0.0, 2.0), increment=0.05,
                  description="Rudder (rad) per rad/s of yaw rate away from the coordinated turn"),
        ParamSpec("RLL", 1.0, "", (0.0, 2.0), increment=0.05,
                  description="Scale of the coordinated-turn yaw rate demanded from the bank"),
        ParamSpec("SLIP", 0.0, "", (0.0, 4.0), increment=0.1,
                  description="Weight of the lateral specific force (s) in the yaw integrator"),
        ParamSpec("INT", 0.0, "", (0.0, 2.0), increment=0.05,
                  description="Yaw integrator gain (1/s)"),
    ),
    (
        ParamSpec("ROLL_LIMIT_DEG", 45.0, "deg", (5.0, 80.0), increment=1.0,
                  description="Largest bank angle demand"),
        ParamSpec("PTCH_LIM_MAX_DEG", 20.0, "deg", (0.0, 45.0), increment=1.0,
                  description="Largest nose-up pitch demand"),
        ParamSpec("PTCH_LIM_MIN_DEG", -25.0, "deg", (-45.0, 0.0), increment=1.0,
                  description="Largest nose-down pitch demand"),
        ParamSpec("SCALING_SPEED", 25.0, "m/s", (5.0, 100.0), increment=0.5,
                  description="Airspeed at which the rate gains apply unscaled"),
        ParamSpec("KFF_RDDRMIX", 0.0, "", (0.0, 1.0), increment=0.01,
                  description="Rudder mixed in per unit of aileron (adverse yaw)"),
    ),
)


def speed_scaler(airspeed: float, scaling_speed: float) -> float:
    """``scaling_speed / airspeed`` limited to 0.5…2 (2 without a usable airspeed)."""
    if not (math.isfinite(airspeed) and airspeed > 0.0):
        return SCALER_MAX
    return clamp(scaling_speed / airspeed, SCALER_MIN, SCALER_MAX)


def specific_force_body(nav: NavState) -> tuple[float, float, float]:
    """What body-axis accelerometers read: kinematic acceleration minus gravity, in body axes."""
    a = nav.accel_ned
    return rotate_inverse(nav.dcm, (a[0], a[1], a[2] - GRAVITY))


class PlaneAttitudeControl:
    """Roll, pitch and yaw loops (see the module docstring).

    Attributes
    ----------
    demands : (bank, pitch)
        The limited demands of the last update (rad).
    roll_rate, pitch_rate : Pid
    """

    def __init__(self, params: ParamStore):
        self._surf = BoundParams(params, SurfaceLimits, "SURF_")
        self._roll = BoundParams(params, RollParams, "RLL2SRV_")
        self._pitch = BoundParams(params, PitchParams, "PTCH2SRV_")
        self._yaw = BoundParams(params, YawParams, "YAW2SRV_")
        self._limits = BoundParams(params, _LimitNames, "")
        b_r = BoundParams(params, PidGains, "RLL2SRV_")
        b_p = BoundParams(params, PidGains, "PTCH2SRV_")
        self.roll_rate = Pid(lambda: b_r.value)
        self.pitch_rate = Pid(lambda: b_p.value)
        self.demands = (0.0, 0.0)
        self.yaw_integrator = 0.0
        self._r_hp = 0.0
        self._r_last = 0.0
        self.angle_offset = (0.0, 0.0)       # rad added to the bank, pitch demand
        self.rate_offset = (0.0, 0.0, 0.0)   # rad/s added to the roll, pitch, yaw rate demand

    def set_excitation(self, angle: tuple[float, float] = (0.0, 0.0),
                       rate: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """The system-identification input of the coming updates (rad, rad/s); zeros: none."""
        self.angle_offset = angle
        self.rate_offset = rate

    @property
    def surfaces(self) -> SurfaceLimits:
        return self._surf.value

    @property
    def limits(self) -> AttitudeLimits:
        v = self._limits.value
        return AttitudeLimits(v.roll_limit_deg, v.ptch_lim_max_deg, v.ptch_lim_min_deg,
                              v.scaling_speed, v.kff_rddrmix)

    @property
    def cruise_speed(self) -> float:
        """The speed the gains are tuned at (``SCALING_SPEED``)."""
        return self._limits.value.scaling_speed

    def reset(self, previous: SurfaceDemand | None = None, airspeed: float = math.nan) -> None:
        """Clear the loops; with ``previous``, preload them so the next output equals it."""
        self.roll_rate.reset()
        self.pitch_rate.reset()
        self.yaw_integrator = 0.0
        self._r_hp = 0.0
        self._r_last = 0.0
        if previous is not None:
            scale = speed_scaler(airspeed, self._limits.value.scaling_speed)
            s = self._surf.value
            self.roll_rate.integrator = clamp(previous.aileron, -s.ail_max, s.ail_max) / scale
            self.pitch_rate.integrator = clamp(-previous.elevator, -s.elev_max, s.elev_max) / scale

    def update(self, nav: NavState, bank: float, pitch: float, dt: float) -> SurfaceDemand:
        """Deflections that fly ``bank`` and ``pitch`` (rad); ``dt`` ≤ 0 skips integration."""
        lim = self._limits.value
        s = self._surf.value
        roll_max = math.radians(lim.roll_limit_deg)
        bank_in, pitch_in = self.angle_offset
        p_in, q_in, r_in = self.rate_offset
        bank = clamp((bank if math.isfinite(bank) else 0.0) + bank_in, -roll_max, roll_max)
        pitch = clamp((pitch if math.isfinite(pitch) else 0.0) + pitch_in, math.radians(lim.ptch_lim_min_deg),
                      math.radians(lim.ptch_lim_max_deg))
        self.demands = (bank, pitch)
        airspeed = nav.airspeed
        scale = speed_scaler(airspeed, lim.scaling_speed)
        v = airspeed if math.isfinite(airspeed) and airspeed > 1.0 else lim.scaling_speed
        v = max(v, 0.5 * lim.scaling_speed)
        p, q, r = nav.rates
        roll_now = clamp(nav.roll, -1.4, 1.4)
        # Roll.
        rp = self._roll.value
        p_dem = (bank - nav.roll) / rp.tconst
        if rp.rmax > 0.0:
            p_dem = clamp(p_dem, -math.radians(rp.rmax), math.radians(rp.rmax))
        p_dem += p_in
        a_lim = s.ail_max / scale
        aileron = scale * self.roll_rate.update(p_dem, p, dt, out_min=-a_lim, out_max=a_lim)
        # Pitch (nose-up positive here, negated for the airframe at the end).
        pp = self._pitch.value
        turn_q = pp.rll * GRAVITY / v * math.tan(roll_now) * math.sin(roll_now) * math.cos(nav.pitch)
        q_dem = (pitch - nav.pitch) / pp.tconst * math.cos(roll_now) + turn_q
        if pp.rmax_up > 0.0:
            q_dem = min(q_dem, math.radians(pp.rmax_up))
        if pp.rmax_dn > 0.0:
            q_dem = max(q_dem, -math.radians(pp.rmax_dn))
        q_dem += q_in
        e_lim = s.elev_max / scale
        nose_up = scale * self.pitch_rate.update(q_dem, q, dt, out_min=-e_lim, out_max=e_lim)
        # Yaw (ArduPilot's AP_YawController): the yaw rate relative to the coordinated
        # turn, washed out so a bias in that estimate does not stick, is damped; the
        # integrator also drives the lateral specific force (sideslip) to zero.
        yp = self._yaw.value
        ay = specific_force_body(nav)[1]
        if not math.isfinite(ay):
            ay = 0.0
        r_err = r - yp.rll * GRAVITY / v * math.sin(roll_now) * math.cos(nav.pitch)
        if dt > 0.0:
            self._r_hp = YAW_WASHOUT ** (dt / 0.02) * self._r_hp + r_err - self._r_last
            self._r_last = r_err
            if yp.int > 0.0:
                self.yaw_integrator = clamp(self.yaw_integrator - yp.int * (yp.slip * ay + self._r_hp) * dt,
                                            -YAW_INT_MAX, YAW_INT_MAX)
        if yp.int <= 0.0:
            self.yaw_integrator = 0.0
        yaw_right = scale * yp.damp * (self.yaw_integrator + r_in - self._r_hp) + lim.kff_rddrmix * aileron
        return SurfaceDemand(
            aileron=clamp(aileron, -s.ail_max, s.ail_max),
            elevator=clamp(-nose_up, -s.elev_max, s.elev_max),
            rudder=clamp(-yaw_right, -s.rud_max, s.rud_max),
        )


@dataclass(frozen=True)
class _LimitNames:
    """The unprefixed limit parameters, bound as one set."""

    roll_limit_deg: float
    ptch_lim_max_deg: float
    ptch_lim_min_deg: float
    scaling_speed: float
    kff_rddrmix: float
