"""The plane's shared controllers behind one small API the modes call.

Lateral: L1 guidance (:mod:`l1`) gives a bank demand for a track, a loiter
circle or a heading. Longitudinal: TECS (:mod:`tecs`) gives pitch and throttle
for a height and an airspeed. The attitude loops (:mod:`plane_attitude`) turn
bank and pitch into surface deflections, which are normalised here for the
:class:`~autopilot.hal.ActuatorCommand` (positive aileron rolls right, positive
elevator pitches nose up, positive rudder yaws right).

State-space altitude loop (:mod:`statespace`, parameters ``SSC_*``): once a
controller is committed and ``SSC_ENABLE`` is 1, :meth:`PlanePilot.fly` takes
the pitch demand from it instead of TECS. Its input is the height error (m):
the TECS-shaped height reference (:class:`~statespace.HeightReference`, the
same reference TECS tracks) plus the SID axis-23 offset, minus the height; its
output is the pitch demand (rad) for the attitude loop, within
``TECS_PITCH_MIN…TECS_PITCH_MAX``, plus ``SSC_FF`` times the reference's climb
rate (the shaped climb-rate demand: a reference feed-forward, so a committed
2-DOF set needs no tracking error to climb; 0 by default); throttle comes from
TECS's autothrottle, which then holds the airspeed only (the airspeed is held separately, as in the
paper's architecture). The landing approach (``landing``: TECS's landing time
constant ``TECS_LAND_TCONST``, and ``TECS_LAND_SPDWGT``) and the take-off climb
always fly TECS. The axis-23 offset is added after the shaping
here, so a sweep reaches the loop unfiltered.

On the runway (below ``GROUND_STEER_ALT``) the rudder, which also turns the
nose wheel, comes from the ground steering controller (:mod:`plane_steer`)
instead of the yaw damper.

Navigation parameters that belong to the plane's modes (``WP_*``, ``RTL_*``,
``TKOFF_*``, ``LAND_*``, ``LEVEL_ROLL_LIMIT``) are declared here with the pilot
that flies them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.control.l1 import L1_PARAMS, L1Control, L1Output
from autopilot.flight.control.plane_attitude import (
    PLANE_ATTITUDE_PARAMS, PlaneAttitudeControl, SurfaceDemand, speed_scaler,
)
from autopilot.flight.control.plane_steer import STEER_PARAMS, GroundSteer
from autopilot.flight.control.statespace import HeightReference, StateSpaceSlot, ssc_params
from autopilot.flight.control.tecs import TECS_PARAMS, Tecs, TecsOutput
from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

__all__ = ["PlaneNavParams", "PLANE_NAV_PARAMS", "PLANE_PARAMS", "PLANE_SSC_PARAMS", "PlanePilot",
           "TakeoffParams",
           "PlaneLandParams"]


@dataclass(frozen=True)
class WpParams:
    """``WP_*``: waypoint acceptance and loiter radius."""

    radius: float
    loiter_rad: float


@dataclass(frozen=True)
class PlaneRtlParams:
    """``RTL_*``: return altitude and loiter radius."""

    altitude: float
    radius: float


@dataclass(frozen=True)
class TakeoffParams:
    """``TKOFF_*``: ground roll, rotation and climb-out."""

    alt: float
    thr_max: float
    pitch_deg: float
    rotate_spd: float
    lvl_alt: float
    tdrag_elev: float
    tdrag_spd1: float


@dataclass(frozen=True)
class PlaneLandParams:
    """``LAND_*``: approach and flare."""

    flare_alt: float
    flare_sec: float
    pitch_deg: float
    sink: float
    arspd: float


@dataclass(frozen=True)
class ServoParams:
    """``SERVO_*``: the surface throw at full servo output (rad) and the elevator trim."""

    ail_throw: float
    elev_throw: float
    rud_throw: float


@dataclass(frozen=True)
class PlaneNavParams:
    """All navigation parameter sets of the plane (for tools and tests)."""

    wp: WpParams
    rtl: PlaneRtlParams
    takeoff: TakeoffParams
    land: PlaneLandParams
    level_roll_limit: float


PLANE_NAV_PARAMS = (
    param_group(
        "SERVO_",
        ParamSpec("AIL_THROW", 0.5, "rad", (0.01, 1.5), increment=0.01, user="Advanced",
                  description="Aileron deflection at full servo output (airframe calibration)"),
        ParamSpec("ELEV_THROW", 0.6, "rad", (0.01, 1.5), increment=0.01, user="Advanced",
                  description="Elevator deflection at full servo output (airframe calibration)"),
        ParamSpec("RUD_THROW", 0.5, "rad", (0.01, 1.5), increment=0.01, user="Advanced",
                  description="Rudder deflection at full servo output (airframe calibration)"),
    ),
    (
        ParamSpec("SERVO2_TRIM", 1603, "PWM", (1000, 2000), increment=1.0,
                  description="Elevator trim pulse (1500 = neutral, higher = nose up)"),
        ParamSpec("AIRSPEED_CRUISE", 25.0, "m/s", (5.0, 100.0), increment=0.5,
                  description="Airspeed flown in automatic modes"),
        ParamSpec("INITIAL_MODE", 0, "", type=ParamType.INT8,
                  values={0: "MANUAL", 5: "FBWA", 10: "AUTO", 11: "RTL", 12: "LOITER", 13: "TAKEOFF",
                          15: "GUIDED"},
                  description="Mode at start-up"),
    ),
    param_group(
        "WP_",
        ParamSpec("RADIUS", 30.0, "m", (1.0, 500.0), increment=1.0,
                  description="Distance at which a waypoint counts as reached (turn anticipation)"),
        ParamSpec("LOITER_RAD", 80.0, "m", (-500.0, 500.0), increment=1.0,
                  description="Loiter radius; negative loiters anticlockwise"),
    ),
    param_group(
        "RTL_",
        ParamSpec("ALTITUDE", 100.0, "m", (-1.0, 1000.0), increment=1.0,
                  description="Height above home for RTL (-1 = keep the current height)"),
        ParamSpec("RADIUS", 0.0, "m", (-500.0, 500.0), increment=1.0,
                  description="Loiter radius over home (0 = WP_LOITER_RAD)"),
    ),
    param_group(
        "TKOFF_",
        ParamSpec("ALT", 50.0, "m", (5.0, 500.0), increment=1.0,
                  description="Take-off altitude above home in TAKEOFF mode"),
        ParamSpec("THR_MAX", 1.0, "", (0.1, 1.0), increment=0.05,
                  description="Throttle (0..1) during the take-off climb"),
        ParamSpec("PITCH_DEG", 10.0, "deg", (0.0, 30.0), increment=1.0,
                  description="Pitch during the take-off climb"),
        ParamSpec("ROTATE_SPD", 15.0, "m/s", (0.0, 50.0), increment=0.5,
                  description="Airspeed at which the ground roll rotates into the climb"),
        ParamSpec("LVL_ALT", 10.0, "m", (0.0, 100.0), increment=1.0,
                  description="Below this height the take-off bank is limited to LEVEL_ROLL_LIMIT"),
        ParamSpec("TDRAG_ELEV", -10.0, "%", (-100.0, 100.0), increment=1.0,
                  description="Elevator held on the ground roll below TKOFF_TDRAG_SPD1 "
                              "(negative: nose wheel pressed down for steering; 0 = none)"),
        ParamSpec("TDRAG_SPD1", 14.0, "m/s", (0.0, 50.0), increment=0.5,
                  description="Airspeed at which the held elevator gives way to pitch control"),
    ),
    param_group(
        "LAND_",
        ParamSpec("FLARE_ALT", 3.0, "m", (0.5, 20.0), increment=0.5,
                  description="Height above home where the landing flare starts"),
        ParamSpec("FLARE_SEC", 2.0, "s", (0.0, 10.0), increment=0.1,
                  description="Flare earlier when the ground is this many seconds away at the "
                              "current sink rate (0 = height only)"),
        ParamSpec("PITCH_DEG", 0.0, "deg", (-10.0, 15.0), increment=0.5,
                  description="Lowest pitch in the flare"),
        ParamSpec("SINK", 0.5, "m/s", (0.05, 2.0), increment=0.05,
                  description="Sink rate the flare path ends at, at touch-down (also sets the flare's "
                              "length: lower is gentler, and longer to float)"),
        ParamSpec("ARSPD", 20.0, "m/s", (5.0, 100.0), increment=0.5,
                  description="Airspeed on the final approach"),
    ),
    (
        ParamSpec("LEVEL_ROLL_LIMIT", 5.0, "deg", (0.0, 45.0), increment=1.0,
                  description="Bank limit close to the ground: take-off, flare and roll-out"),
        ParamSpec("TECS_LAND_SPDWGT", 0.0, "", (0.0, 2.0), increment=0.1,
                  description="TECS_SPDWEIGHT on the landing approach (0: pitch holds the glide "
                              "slope, throttle the speed)"),
    ),
)

PLANE_SSC_PARAMS = ssc_params("SSC_", "altitude loop (height error m -> pitch demand rad)", "m", "rad",
                              {0: "off", 1: "altitude loop"}, 1, bitmask=False, out_limit=1.0,
                              grd_err=25.0,
                              feedforward=("s/m", "reference climb rate (rad of pitch demand per m/s)"),
                              rate_feedback="climb-rate error, reference - estimated (rad per m/s)")

PLANE_PARAMS = (*PLANE_ATTITUDE_PARAMS, TECS_PARAMS, L1_PARAMS, *STEER_PARAMS, *PLANE_NAV_PARAMS,
                PLANE_SSC_PARAMS)


class PlanePilot:
    """L1, TECS and attitude control of one plane.

    Attributes
    ----------
    outputs : (aileron, elevator, throttle, rudder)
        Normalised outputs of the last step.
    airspeed_target : float or None
        DO_CHANGE_SPEED override (m/s); ``None`` flies ``TECS_THR_CRUISE``'s cruise speed.
    """

    def __init__(self, params: ParamStore):
        self.params = params
        self.attitude = PlaneAttitudeControl(params)
        self.tecs = Tecs(params)
        self.l1 = L1Control(params)
        self.wp = BoundParams(params, WpParams, "WP_")
        self.rtl = BoundParams(params, PlaneRtlParams, "RTL_")
        self.takeoff_params = BoundParams(params, TakeoffParams, "TKOFF_")
        self.land_params = BoundParams(params, PlaneLandParams, "LAND_")
        self.servo = BoundParams(params, ServoParams, "SERVO_")
        self.steer = GroundSteer(params)
        self.airspeed_target: float | None = None
        # System identification (axis 23): metres added to every TECS height demand of fly().
        self.height_offset = 0.0
        self.attitude.reset(self.trim_surfaces(), airspeed=self.cruise_speed)
        self.outputs = (0.0, self.elevator_trim(), 0.0, 0.0)
        self.nav_roll = 0.0
        self.nav_pitch = 0.0
        self.last_l1: L1Output | None = None
        self.last_tecs: TecsOutput | None = None
        self._engaged = False
        # state-space altitude loop: the slot, its reference and whether it flew the last step
        self.ssc = StateSpaceSlot(params, "SSC_", ("altitude",))
        self.height_ref = HeightReference()
        self.ssc_flying = False
        self._tecs_ticked = False  # TECS's height reference is current (it flew the last step)

    def set_excitation(self, injection) -> None:
        """This step's SID input (:class:`autopilot.flight.sysid.Injection`, or None).

        Axis 23 moves fly()'s height demand; angle and rate inputs (24–28) go to the
        attitude loops; mixer inputs (20–22) the flight controller adds to the outputs.
        """
        level = injection.level if injection is not None else None
        self.height_offset = injection.value if level == "altitude" else 0.0
        angle, rate = [0.0, 0.0], [0.0, 0.0, 0.0]
        if level == "angle":
            angle[("aileron", "elevator").index(injection.channel)] = injection.value
        elif level == "rate":
            rate[("aileron", "elevator", "rudder").index(injection.channel)] = injection.value
        self.attitude.set_excitation(tuple(angle), tuple(rate))

    # -- speeds ------------------------------------------------------------
    @property
    def cruise_speed(self) -> float:
        """The airspeed flown: DO_CHANGE_SPEED's, else ``AIRSPEED_CRUISE``."""
        if self.airspeed_target is not None:
            return self.airspeed_target
        return self.params.get("AIRSPEED_CRUISE")

    def elevator_trim(self) -> float:
        """Normalised elevator trim (``SERVO2_TRIM``), nose up positive."""
        return (self.params.get("SERVO2_TRIM") - 1500.0) / 500.0

    def trim_surfaces(self) -> SurfaceDemand:
        """The trim deflections in the airframe's convention (radians)."""
        return SurfaceDemand(0.0, -self.elevator_trim() * self.servo.value.elev_throw, 0.0)

    def set_speed(self, speed: float) -> None:
        self.airspeed_target = speed

    def check_speed(self, fc, speed: float) -> str | None:
        p = self.tecs.params
        if not p.spd_min <= speed <= p.spd_max:
            return f"airspeed {speed:g} m/s outside TECS_SPD_MIN..TECS_SPD_MAX ({p.spd_min:g}..{p.spd_max:g})"
        return None

    # -- outputs -----------------------------------------------------------
    def _set(self, surf: SurfaceDemand, throttle: float) -> None:
        t = self.servo.value
        # SurfaceDemand is in the airframe's convention (radians; +δe nose down,
        # +δr nose left); the normalised channels use the pilot's, scaled by the throw.
        clip = lambda x: min(1.0, max(-1.0, x))  # noqa: E731 - local shorthand
        self.outputs = (clip(surf.aileron / t.ail_throw), clip(-surf.elevator / t.elev_throw),
                        min(1.0, max(0.0, throttle)), clip(-surf.rudder / t.rud_throw))

    def reset(self) -> None:
        """Next automatic step starts TECS and the attitude loops from the vehicle's state."""
        self._engaged = False
        self.l1.reset()
        self.steer.reset()

    @property
    def level_roll_limit(self) -> float:
        """``LEVEL_ROLL_LIMIT`` (rad): the bank allowed close to the ground."""
        return math.radians(self.params.get("LEVEL_ROLL_LIMIT"))

    def _engage(self, nav: NavState) -> None:
        if not self._engaged:
            throttle = self.outputs[2]
            self.tecs.reset(nav, throttle=throttle)
            self._engaged = True
            self._tecs_ticked = False
            self.ssc_flying = False
            self.ssc.disengage()

    def _leave_ssc(self, nav: NavState) -> None:
        """TECS takes the pitch back, restarted from the vehicle's state (no bump)."""
        if self.ssc_flying:
            self.ssc_flying = False
            self.ssc.disengage()
            self.tecs.reset(nav, throttle=self.outputs[2])

    def _ssc_step(self, nav: NavState, dt: float, demand: float, airspeed: float,
                  max_climb_rate: float | None) -> tuple[float, TecsOutput] | None:
        """Pitch from the state-space slot and autothrottle, or None when TECS must fly."""
        p = self.tecs.params
        h = -nav.position_ned[2]
        if not self.ssc_flying:
            last = self.tecs.last
            if self._tecs_ticked and last is not None:
                self.height_ref.reset(last.height_demand, last.climb_rate_demand)
            else:
                self.height_ref.reset(h, -nav.velocity_ned[2])
        climb_max = p.clmb_max if max_climb_rate is None else min(p.clmb_max, max(0.1, max_climb_rate))
        ref = self.height_ref.update(demand, dt, p.hdem_tconst, climb_max, p.sink_max, p.vert_acc)
        error = ref + self.height_offset - h
        # the feed-forward acts on the shaped reference's climb rate (the axis-23 offset,
        # an identification input, stays on the error alone); SSC_KV's inner loop on that
        # rate less the estimated climb rate
        pitch = self.ssc.step("altitude", error, self.nav_pitch, dt, math.radians(p.pitch_min),
                              math.radians(p.pitch_max), reference_rate=self.height_ref.rate,
                              rate=-nav.velocity_ned[2])
        if pitch is None:
            return None
        self.ssc_flying = True
        self._tecs_ticked = False
        energy = self.tecs.update_autothrottle(nav, airspeed, dt)
        return pitch, energy

    def idle(self, nav: NavState) -> None:
        self.manual(nav)

    def manual(self, nav: NavState) -> None:
        """Neutral sticks: surfaces at trim, throttle at cruise (no RC transmitter)."""
        self._engaged = False
        self._tecs_ticked = False
        self.attitude.reset(self.trim_surfaces(), airspeed=nav.airspeed)
        self.nav_roll, self.nav_pitch = nav.roll, nav.pitch
        self.outputs = (0.0, self.elevator_trim(), self.tecs.params.thr_cruise, 0.0)

    def cut_throttle(self) -> None:
        a, e, _, r = self.outputs
        self.outputs = (a, e, 0.0, r)

    def fly_attitude(self, nav: NavState, dt: float, bank: float, pitch: float, throttle: float,
                     rudder: float | None = None, elevator: float | None = None) -> None:
        """Fly a bank and pitch with a given throttle (FBWA, take-off, flare).

        ``rudder`` (normalised, positive right), when given, replaces the yaw
        damper's output (steering on the ground). ``elevator`` (normalised,
        positive nose up), when given, is held instead of flying ``pitch``: the
        pitch loop restarts from it, so the hand-over is bumpless.
        """
        self._engaged = False
        self._tecs_ticked = False
        self.nav_roll, self.nav_pitch = bank, pitch
        surf = self.attitude.update(nav, bank, pitch, dt)
        self._set(surf, throttle)
        a, e, t, r = self.outputs
        if elevator is not None:
            e = min(1.0, max(-1.0, elevator))
            self.attitude.pitch_rate.reset()
            scale = speed_scaler(nav.airspeed, self.attitude.cruise_speed)
            self.attitude.pitch_rate.integrator = e * self.servo.value.elev_throw / scale
        if rudder is not None:
            r = min(1.0, max(-1.0, rudder))
        self.outputs = (a, e, t, r)

    def fly_climb(self, nav: NavState, dt: float, bank: float, height: float, min_pitch: float,
                  throttle: float, rudder: float | None = None) -> None:
        """Take-off climb: fixed ``throttle``, TECS pitch for ``height`` but never below ``min_pitch``.

        As ArduPlane's take-off: the surplus energy of full throttle goes into
        climb (pitch), and the speed is kept from bleeding off by TECS.
        """
        self._engage(nav)
        self._leave_ssc(nav)
        energy = self.tecs.update(nav, height, self.cruise_speed, dt)
        self.last_tecs = energy
        self._tecs_ticked = True
        pitch = max(energy.pitch, min_pitch)
        self.nav_roll, self.nav_pitch = bank, pitch
        self._set(self.attitude.update(nav, bank, pitch, dt), throttle)
        if rudder is not None:
            a, e, t, _ = self.outputs
            self.outputs = (a, e, t, min(1.0, max(-1.0, rudder)))

    def fly(self, nav: NavState, dt: float, bank: float, height: float,
            airspeed: float | None = None, max_climb_rate: float | None = None,
            spdweight: float | None = None, landing: bool = False) -> None:
        """Bank from guidance, pitch and throttle from TECS for ``height`` (m above the origin).

        ``spdweight`` overrides ``TECS_SPDWEIGHT`` for this step; ``landing`` flies TECS's
        landing-approach gains (``TECS_LAND_*``), never the ``SSC_*`` slot. Otherwise, with a
        committed ``SSC_*`` controller the pitch comes from it (see the module docstring).
        """
        self._engage(nav)
        speed = airspeed or self.cruise_speed
        result = None
        if spdweight is None and not landing and self.ssc.flies("altitude"):
            result = self._ssc_step(nav, dt, height, speed, max_climb_rate)
        if result is None:
            self._leave_ssc(nav)
            energy = self.tecs.update(nav, height + self.height_offset, speed, dt,
                                      max_climb_rate=max_climb_rate, spdweight=spdweight,
                                      landing=landing)
            self._tecs_ticked = True
            pitch = energy.pitch
        else:
            pitch, energy = result
        self.last_tecs = energy
        self.nav_roll, self.nav_pitch = bank, pitch
        self._set(self.attitude.update(nav, bank, pitch, dt), energy.throttle)

    def fly_track(self, nav: NavState, dt: float, prev_wp, next_wp, height: float,
                  airspeed: float | None = None, spdweight: float | None = None,
                  landing: bool = False) -> L1Output:
        out = self.l1.update_waypoint(nav, prev_wp, next_wp, dt)
        self.last_l1 = out
        self.fly(nav, dt, out.bank, height, airspeed=airspeed, spdweight=spdweight, landing=landing)
        return out

    def fly_loiter(self, nav: NavState, dt: float, center, radius: float, height: float) -> L1Output:
        direction = -1 if radius < 0 else 1
        out = self.l1.update_loiter(nav, center, abs(radius), direction)
        self.last_l1 = out
        self.fly(nav, dt, out.bank, height)
        return out

    def fly_heading(self, nav: NavState, dt: float, heading: float, height: float) -> L1Output:
        out = self.l1.update_heading_hold(nav, heading)
        self.last_l1 = out
        self.fly(nav, dt, out.bank, height)
        return out

    # -- what the flight controller asks of any pilot ------------------------
    def takeoff(self, fc, altitude: float):
        """GCS take-off: TAKEOFF mode climbing to ``altitude`` above home."""
        from autopilot.interface import CommandOutcome, Outcome

        fc.params.set("TKOFF_ALT", min(500.0, max(5.0, altitude)), persist=False)
        if fc.mode.mode_number == 13:
            return CommandOutcome(Outcome.ACCEPTED, "already in TAKEOFF")
        result = fc._switch_mode(13, "take-off")
        return result if result.ok else CommandOutcome(Outcome.DENIED, result.reason)

    def land(self, fc):
        """GCS land, as ArduPlane: fly the mission's landing sequence.

        The sequence starts at its ``DO_LAND_START`` marker, else at the first
        ``NAV_LAND``; the approach leg begins where the plane is. Without one the
        command is refused: a plane cannot land without an approach.
        """
        from autopilot.flight.mission import commands as cmd
        from autopilot.interface import CommandOutcome, Outcome

        items = fc.executor.items
        seq = next((i for i, item in enumerate(items) if i > 0 and item.command == cmd.DO_LAND_START), None)
        if seq is None:
            seq = next((i for i, item in enumerate(items) if i > 0 and item.command == cmd.NAV_LAND), None)
        if seq is None:
            return CommandOutcome(Outcome.DENIED, "no landing sequence in the mission (DO_LAND_START or "
                                                  "NAV_LAND): a plane needs an approach to land")
        if fc.landed:
            return CommandOutcome(Outcome.DENIED, "already on the ground")
        if fc.mode.mode_number == fc.registry.auto:
            fc.mode.approach_from_here()
        return fc.mission_start(seq)

    def throttle_fraction(self) -> float:
        return self.outputs[2]

    def nav_bearing(self, nav: NavState) -> float:
        return self.last_l1.nav_bearing if self.last_l1 is not None else nav.yaw

    def crosstrack_error(self) -> float:
        return self.last_l1.crosstrack_error if self.last_l1 is not None else 0.0

    @staticmethod
    def bearing(a, b) -> float:
        return math.atan2(b[1] - a[1], b[0] - a[0])
