"""Total energy control (as ArduPilot's AP_TECS): height and airspeed → pitch and throttle.

Per unit mass the specific potential energy is ``SPE = g h`` and the kinetic
``SKE = ½ V²``. Throttle changes the *total* ``STE = SPE + SKE`` (thrust minus
drag is the rate of total energy); pitch trades one for the other, so it holds
the *balance* ``SEB = w_p·SPE − w_k·SKE`` with the weights set by
``TECS_SPDWEIGHT`` (0: pitch flies height only, 2: pitch flies speed only).

* Demands are shaped first: the height demand follows a reference limited to
  ``TECS_CLMB_MAX``/``TECS_SINK_MAX`` and ``TECS_VERT_ACC`` with a first-order
  approach (``TECS_HDEM_TCONST``), so a step becomes a smooth climb whose rate
  is fed forward; the airspeed demand is rate-limited by what the throttle can
  deliver.
* Airspeed and its rate come from a second-order complementary filter of the
  airspeed with the longitudinal acceleration (``TECS_SPD_OMEGA``).
* Throttle: feed-forward of the demanded energy rate about ``TECS_THR_CRUISE``
  (full throttle at ``TECS_CLMB_MAX``, minimum at ``TECS_SINK_MIN``) plus
  proportional (``1/TECS_TIME_CONST``), damping (``TECS_THR_DAMP``) and
  integral (``TECS_INTEG_GAIN``) action on the total-energy error, plus the
  extra drag of a banked turn (``TECS_RLL2THR``).
* Pitch: the same structure on the balance error, divided by ``V·τ·g`` to
  give an angle; the integrator carries the angle of attack and is kept within
  the pitch limits (anti-windup); the demand is rate-limited by the vertical
  acceleration limit.
* Underspeed: below 90 % of ``TECS_SPD_MIN`` with the throttle at its limit,
  pitch flies speed only until the height is back.

:meth:`Tecs.update_autothrottle` is the airspeed-hold autothrottle for modes
whose pitch the pilot (or another law) flies: the height demand follows the
measured height, so throttle holds the airspeed and meets the energy rate of
whatever climb is being flown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import clamp, rotate_inverse
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = ["TecsParams", "TECS_PARAMS", "TecsOutput", "Tecs"]

GRAVITY = 9.81
_MIN_TAS = 3.0  # m/s floor in the divisions by airspeed


@dataclass(frozen=True)
class TecsParams:
    """Total-energy controller settings (``TECS_*``)."""

    clmb_max: float
    sink_min: float
    sink_max: float
    time_const: float
    thr_damp: float
    ptch_damp: float
    integ_gain: float
    spdweight: float
    vert_acc: float
    hdem_tconst: float
    spd_omega: float
    rll2thr: float
    pitch_max: float
    pitch_min: float
    thr_cruise: float
    thr_max: float
    thr_min: float
    spd_min: float
    spd_max: float
    land_tconst: float
    land_pmax: float


@dataclass(frozen=True, slots=True)
class TecsOutput:
    """Demands of one :class:`Tecs` step and the shaped references behind them.

    Attributes
    ----------
    pitch : float
        Pitch demand (rad).
    throttle : float
        Throttle demand (0…1, within ``TECS_THR_MIN…TECS_THR_MAX``).
    height_demand, climb_rate_demand : float
        Shaped height reference (m) and its rate (m/s).
    airspeed_demand : float
        Rate-limited airspeed reference (m/s).
    airspeed_estimate, airspeed_rate : float
        Filtered airspeed (m/s) and its rate (m/s²).
    underspeed : bool
        Underspeed protection active (pitch flies speed only).
    """

    pitch: float
    throttle: float
    height_demand: float
    climb_rate_demand: float
    airspeed_demand: float
    airspeed_estimate: float
    airspeed_rate: float
    underspeed: bool


TECS_PARAMS = param_group(
    "TECS_",
    ParamSpec("CLMB_MAX", 5.0, "m/s", (0.1, 20.0), increment=0.1,
              description="Climb rate reached at full throttle and cruise speed"),
    ParamSpec("SINK_MIN", 3.0, "m/s", (0.1, 10.0), increment=0.1,
              description="Sink rate at minimum throttle and cruise speed"),
    ParamSpec("SINK_MAX", 5.0, "m/s", (0.1, 20.0), increment=0.1,
              description="Largest sink rate demanded"),
    ParamSpec("TIME_CONST", 4.0, "s", (1.0, 20.0), increment=0.2,
              description="Energy loop time constant (height and speed error response)"),
    ParamSpec("THR_DAMP", 0.5, "", (0.0, 2.0), increment=0.05,
              description="Throttle damping on the total-energy rate error"),
    ParamSpec("PTCH_DAMP", 0.3, "", (0.0, 2.0), increment=0.05,
              description="Pitch damping on the energy-balance rate error"),
    ParamSpec("INTEG_GAIN", 0.1, "", (0.0, 1.0), increment=0.02,
              description="Integrator gain of the throttle and pitch loops (1/s)"),
    ParamSpec("SPDWEIGHT", 1.0, "", (0.0, 2.0), increment=0.1,
              description="Weight of speed against height in pitch (0 height only, 2 speed only)"),
    ParamSpec("VERT_ACC", 4.0, "m/s/s", (0.5, 10.0), increment=0.5,
              description="Vertical acceleration limit of the height reference and pitch"),
    ParamSpec("HDEM_TCONST", 3.0, "s", (0.5, 20.0), increment=0.1,
              description="Time constant of the height reference's approach to the demand"),
    ParamSpec("SPD_OMEGA", 2.0, "rad/s", (0.5, 10.0), increment=0.1, user="Advanced",
              description="Bandwidth of the airspeed complementary filter"),
    ParamSpec("RLL2THR", 10.0, "", (0.0, 100.0), increment=1.0,
              description="Energy rate demand (m²/s³) per unit of 1/cos(bank)−1 (turn drag)"),
    ParamSpec("PITCH_MAX", 15.0, "deg", (0.0, 45.0), increment=1.0,
              description="Maximum pitch demand in automatic flight"),
    ParamSpec("PITCH_MIN", -15.0, "deg", (-45.0, 0.0), increment=1.0,
              description="Minimum pitch demand in automatic flight (negative)"),
    ParamSpec("THR_CRUISE", 0.6, "", (0.0, 1.0), increment=0.01,
              description="Throttle (0..1) holding level flight at the cruise airspeed"),
    ParamSpec("THR_MAX", 1.0, "", (0.0, 1.0), increment=0.01,
              description="Maximum throttle (0..1) in automatic flight"),
    ParamSpec("THR_MIN", 0.0, "", (0.0, 1.0), increment=0.01,
              description="Minimum throttle (0..1) in automatic flight"),
    ParamSpec("SPD_MIN", 18.0, "m/s", (3.0, 100.0), increment=0.5,
              description="Minimum airspeed demand (and the underspeed reference)"),
    ParamSpec("SPD_MAX", 32.0, "m/s", (3.0, 100.0), increment=0.5,
              description="Maximum airspeed demand"),
    ParamSpec("LAND_TCONST", 2.0, "s", (1.0, 5.0), increment=0.2, user="Advanced",
              description="Land controller time constant: the TECS time constant while landing; "
                          "smaller than TECS_TIME_CONST, so the glide slope is held tighter in gusts"),
    ParamSpec("LAND_PMAX", 15.0, "deg", (-5.0, 40.0), increment=1.0, user="Advanced",
              description="Maximum pitch during the final stage of landing (the flare), to keep the "
                          "tail off the runway and a stall margin (0 = PTCH_LIM_MAX_DEG)"),
)


class Tecs:
    """Total energy control.

    Parameters
    ----------
    params : ParamStore
        Holding :data:`TECS_PARAMS`.

    Notes
    -----
    Heights are ``−position_ned[2]`` (metres above the navigation origin); the
    height demand must be given in the same frame. Call :meth:`reset` when the
    controller takes over, so every state starts from the vehicle's.
    """

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, TecsParams, "TECS_")
        self._initialised = False
        self._preload_throttle: float | None = None
        self.last: TecsOutput | None = None

    @property
    def params(self) -> TecsParams:
        return self._p.value

    def reset(self, nav: NavState | None = None, throttle: float | None = None) -> None:
        """Start again from ``nav`` (or at the next update when ``None``).

        Parameters
        ----------
        throttle : float, optional
            Throttle flown until now, preloaded into the integrator (bumpless engage).
        """
        self._initialised = False
        self._preload_throttle = throttle
        if nav is not None:
            self._initialise(nav)

    def _initialise(self, nav: NavState) -> None:
        p = self._p.value
        h = -nav.position_ned[2]
        tas = self._measured_airspeed(nav)
        self._tas = tas
        self._tas_rate = 0.0
        self._speed_integ = 0.0
        self._tas_dem = clamp(tas, p.spd_min, p.spd_max)
        self._hgt_ref = h
        self._hgt_rate_ref = -nav.velocity_ned[2]
        self._pitch_dem = nav.pitch
        gain_inv = max(tas, _MIN_TAS) * p.time_const * GRAVITY
        # Integrators chosen so that zero error reproduces the current pitch and throttle.
        self._integ_seb = nav.pitch * gain_inv
        self._tconst = p.time_const  # the time constant the pitch integrator is scaled for
        thr = self._preload_throttle
        self._integ_thr = 0.0 if thr is None else thr - p.thr_cruise
        self._throttle = p.thr_cruise if thr is None else thr
        self._underspeed = False
        self._initialised = True

    @staticmethod
    def _measured_airspeed(nav: NavState) -> float:
        v = nav.airspeed
        if not math.isfinite(v):
            # No airspeed sensor: ground speed along the nose, as a synthetic airspeed.
            v = rotate_inverse(nav.dcm, nav.velocity_ned)[0]
        return max(v, _MIN_TAS)

    def _update_speed(self, nav: NavState, dt: float) -> None:
        """Second-order complementary filter of airspeed with longitudinal acceleration."""
        p = self._p.value
        accel_x = rotate_inverse(nav.dcm, nav.accel_ned)[0]
        err = self._measured_airspeed(nav) - self._tas
        w = p.spd_omega
        self._speed_integ += err * w * w * dt
        self._tas_rate = self._speed_integ + accel_x + err * w * math.sqrt(2.0)
        self._tas = max(self._tas + self._tas_rate * dt, _MIN_TAS)

    def _update_speed_demand(self, airspeed_dem: float, ste_rate_max: float,
                             ste_rate_min: float, dt: float) -> float:
        p = self._p.value
        target = clamp(airspeed_dem, p.spd_min, max(p.spd_min, p.spd_max))
        # Accelerate at no more than half of what the throttle can add or remove.
        up = 0.5 * ste_rate_max / self._tas
        down = 0.5 * ste_rate_min / self._tas
        step = clamp(target - self._tas_dem, down * dt, up * dt)
        self._tas_dem += step
        return step / dt if dt > 0.0 else 0.0

    def _update_height_demand(self, hgt_dem: float, climb_max: float, dt: float) -> None:
        """Move the height reference towards ``hgt_dem`` within the rate and acceleration limits."""
        p = self._p.value
        err = hgt_dem - self._hgt_ref
        rate = clamp(err / p.hdem_tconst, -p.sink_max, climb_max)
        # Never faster than a stop at the vertical acceleration limit allows.
        stop = math.sqrt(2.0 * p.vert_acc * abs(err))
        rate = clamp(rate, -stop, stop)
        step = p.vert_acc * dt
        self._hgt_rate_ref += clamp(rate - self._hgt_rate_ref, -step, step)
        self._hgt_ref += self._hgt_rate_ref * dt

    def update(self, nav: NavState, hgt_dem: float, airspeed_dem: float, dt: float,
               max_climb_rate: float | None = None, spdweight: float | None = None,
               landing: bool = False) -> TecsOutput:
        """One step: pitch and throttle demands.

        Parameters
        ----------
        nav : NavState
        hgt_dem : float
            Demanded height above the origin (m).
        airspeed_dem : float
            Demanded airspeed (m/s), limited to ``TECS_SPD_MIN…TECS_SPD_MAX``.
        dt : float
            Step (s).
        max_climb_rate : float, optional
            A lower climb-rate limit for this call (e.g. a gentle mission climb).
        spdweight : float, optional
            ``TECS_SPDWEIGHT`` for this call (a landing approach flies height
            with pitch: ArduPlane's ``TECS_LAND_SPDWGT``).
        landing : bool
            On a landing approach (ArduPlane's ``is_doing_auto_land``): the loops run
            with the time constant ``TECS_LAND_TCONST``.
        """
        return self._step(nav, hgt_dem, airspeed_dem, dt, max_climb_rate, follow_height=False,
                          spdweight=spdweight, landing=landing)

    def update_autothrottle(self, nav: NavState, airspeed_dem: float, dt: float) -> TecsOutput:
        """Throttle holding ``airspeed_dem`` while something else flies the pitch.

        The height reference follows the measured height and climb rate, so the
        throttle loop sees only the kinetic-energy error plus the energy rate of
        the climb being flown. ``pitch`` in the result is the speed-holding pitch
        TECS would fly, for information.
        """
        return self._step(nav, -nav.position_ned[2], airspeed_dem, dt, None, follow_height=True)

    def _step(self, nav: NavState, hgt_dem: float, airspeed_dem: float, dt: float,
              max_climb_rate: float | None, follow_height: bool,
              spdweight: float | None = None, landing: bool = False) -> TecsOutput:
        if not self._initialised:
            self._initialise(nav)
        p = self._p.value
        tconst = p.land_tconst if landing else p.time_const
        if tconst != self._tconst:
            # The pitch integrator is held in energy units over V·τ·g: rescale it so a
            # change of time constant (starting the approach) does not step the pitch.
            self._integ_seb *= tconst / self._tconst
            self._tconst = tconst
        h = -nav.position_ned[2]
        climb = -nav.velocity_ned[2]
        dt = max(dt, 0.0)
        if dt > 0.0:
            self._update_speed(nav, dt)
        ste_rate_max = p.clmb_max * GRAVITY
        ste_rate_min = -p.sink_min * GRAVITY
        tas_rate_dem = self._update_speed_demand(airspeed_dem, ste_rate_max, ste_rate_min, dt)
        if follow_height:
            self._hgt_ref, self._hgt_rate_ref = h, climb
        else:
            climb_max = p.clmb_max
            if max_climb_rate is not None:
                climb_max = min(climb_max, max(0.1, max_climb_rate))
            self._update_height_demand(hgt_dem, climb_max, dt)

        # Underspeed: give pitch to speed until the height is regained.
        thr_lo, thr_hi = min(p.thr_min, p.thr_max), p.thr_max
        self._underspeed = ((self._tas < 0.9 * p.spd_min and self._throttle >= 0.95 * thr_hi)
                            or (self._underspeed and h < self._hgt_ref))

        spe_dem = self._hgt_ref * GRAVITY
        ske_dem = 0.5 * self._tas_dem * self._tas_dem
        spe_rate_dem = self._hgt_rate_ref * GRAVITY
        ske_rate_dem = self._tas * tas_rate_dem
        spe_est = h * GRAVITY
        ske_est = 0.5 * self._tas * self._tas
        spe_rate = climb * GRAVITY
        ske_rate = self._tas * self._tas_rate

        # Throttle: total energy.
        span = ste_rate_max - ste_rate_min
        ste_err = (spe_dem - spe_est) + (ske_dem - ske_est)
        ste_rate_dem = clamp(spe_rate_dem + ske_rate_dem, ste_rate_min, ste_rate_max)
        cos_bank = max(math.cos(nav.roll), 0.1)
        ste_rate_dem += p.rll2thr * (1.0 / cos_bank - 1.0)
        ste_rate_err = ste_rate_dem - (spe_rate + ske_rate)
        k_thr = 1.0 / (tconst * span)
        # Feed-forward about cruise throttle, piecewise: full throttle gives
        # TECS_CLMB_MAX, minimum throttle TECS_SINK_MIN (thrust is not linear
        # in throttle, so one slope through both would over-drive one side).
        if ste_rate_dem >= 0.0:
            ff = p.thr_cruise + ste_rate_dem / ste_rate_max * (thr_hi - p.thr_cruise)
        else:
            ff = p.thr_cruise + ste_rate_dem / -ste_rate_min * (p.thr_cruise - thr_lo)
        if self._underspeed:
            throttle = thr_hi
        else:
            pd = (ste_err + ste_rate_err * p.thr_damp) * k_thr + ff
            if dt > 0.0 and p.integ_gain > 0.0:
                # Integrate only while the integrator can still move the output.
                candidate = self._integ_thr + ste_err * p.integ_gain * dt * k_thr
                lo, hi = thr_lo - pd, thr_hi - pd
                held = self._integ_thr
                self._integ_thr = clamp(candidate, min(lo, held), max(hi, held))
                self._integ_thr = clamp(self._integ_thr, -1.0, 1.0)
            elif p.integ_gain <= 0.0:
                self._integ_thr = 0.0
            throttle = pd + self._integ_thr
        throttle = clamp(throttle, thr_lo, thr_hi)
        self._throttle = throttle

        # Pitch: energy balance.
        weight = p.spdweight if spdweight is None else spdweight
        ske_w = 2.0 if self._underspeed else clamp(weight, 0.0, 2.0)
        spe_w = 2.0 - ske_w
        seb_dem = spe_dem * spe_w - ske_dem * ske_w
        seb_rate_dem = spe_rate_dem * spe_w - ske_rate_dem * ske_w
        seb_err = seb_dem - (spe_est * spe_w - ske_est * ske_w)
        seb_rate_err = seb_rate_dem - (spe_rate * spe_w - ske_rate * ske_w)
        gain_inv = self._tas * tconst * GRAVITY
        temp = seb_err + seb_rate_err * p.ptch_damp + seb_rate_dem * tconst
        pmax, pmin = math.radians(p.pitch_max), math.radians(p.pitch_min)
        if dt > 0.0 and p.integ_gain > 0.0:
            candidate = self._integ_seb + seb_err * p.integ_gain * dt
            lo, hi = pmin * gain_inv - temp, pmax * gain_inv - temp
            # Anti-windup: the integrator may not push the demand further past a limit.
            self._integ_seb = clamp(candidate, min(lo, self._integ_seb), max(hi, self._integ_seb))
        pitch_unc = (temp + self._integ_seb) / gain_inv
        pitch_unc = clamp(pitch_unc, pmin, pmax)
        # Limit the pitch rate to what the vertical acceleration limit allows.
        incr = dt * p.vert_acc / self._tas
        self._pitch_dem = clamp(pitch_unc, self._pitch_dem - incr, self._pitch_dem + incr)

        self.last = TecsOutput(
            pitch=self._pitch_dem, throttle=throttle, height_demand=self._hgt_ref,
            climb_rate_demand=self._hgt_rate_ref, airspeed_demand=self._tas_dem,
            airspeed_estimate=self._tas, airspeed_rate=self._tas_rate, underspeed=self._underspeed,
        )
        return self.last
