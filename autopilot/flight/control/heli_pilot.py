"""The helicopter's shared controllers behind one small API the modes call.

Modes decide *what* to fly (a position, a climb rate, a level attitude); this
module runs the cascade of :mod:`heli_position` and :mod:`heli_attitude` and
keeps the resulting stick outputs. On the ground the outer loops and
integrators are relaxed and the collective held at ``H_COL_LAND_MIN``, so
nothing winds up before take-off.

State-space angle loops (:mod:`statespace`, parameters ``SSH_*``): with a
committed controller, each axis ``SSH_ENABLE`` selects (bit 0 roll, bit 1
pitch; one SISO controller, a state per axis) replaces the angle loop's P term.
Input: the angle error (demand − estimate, rad); output: the Euler-rate demand
(rad/s), within ``±ATC_RATE_R_MAX``/``±ATC_RATE_P_MAX`` and ``SSH_UMIN…UMAX``,
which the rate PIDs then fly (cyclic). It is handed to
:class:`~heli_attitude.HeliAttitudeControl` as the angle whose P term gives that
rate, so the kinematics, limits and rate loops are the ones the default flies.
On the ground (relaxed loops) the default angle loop flies.
"""

from __future__ import annotations

import math

from autopilot.flight.control.heli_attitude import HeliAttitudeControl
from autopilot.flight.control.heli_position import HeliPositionControl
from autopilot.flight.control.statespace import StateSpaceSlot, ssc_params
from autopilot.flight.control.wpnav import TrackFollower
from autopilot.flight.estimator.base import NavState
from autopilot.flight.vecmath import wrap_pi
from autopilot.params import ParamStore

__all__ = ["HeliPilot", "HELI_SSC_PARAMS"]

HELI_SSC_PARAMS = ssc_params("SSH_", "angle loops (angle error rad -> rate demand rad/s); bitmask",
                             "rad", "rad/s", {0: "roll", 1: "pitch"}, 0, bitmask=True,
                             out_limit=10.0, grd_err=0.5)


class HeliPilot:
    """Attitude, position and track controllers of one helicopter.

    Attributes
    ----------
    outputs : (lateral, longitudinal, collective, pedal)
        Normalised stick outputs of the last step.
    yaw_target : float or None
        Heading being held (rad); set on the first position or attitude step.
    """

    def __init__(self, params: ParamStore):
        self.params = params
        self.attitude = HeliAttitudeControl(params)
        self.position = HeliPositionControl(params)
        self.track = TrackFollower(params)
        self.outputs = (0.0, 0.0, params.get("H_COL_LAND_MIN"), params.get("H_YAW_TRIM"))
        self.yaw_target: float | None = None
        self.nav_roll = 0.0
        self.nav_pitch = 0.0
        self.accel_target = (0.0, 0.0, 0.0)  # NED demand of the last position step (logged)
        self.ssc = StateSpaceSlot(params, "SSH_", ("roll", "pitch"), bitmask=True)

    def _angles(self, nav: NavState, roll: float, pitch: float, dt: float,
                relax: bool = False) -> tuple[float, float]:
        """Roll and pitch for the attitude controller: the slot's rate demands, where it flies."""
        if relax or self.ssc.active is None:
            self.ssc.disengage()
            return roll, pitch
        out = []
        for axis, demand, angle, gain, limit in (
                ("roll", roll, nav.roll, "ATC_ANG_RLL_P", "ATC_RATE_R_MAX"),
                ("pitch", pitch, nav.pitch, "ATC_ANG_PIT_P", "ATC_RATE_P_MAX")):
            kp = self.params.get(gain)
            lim = math.radians(self.params.get(limit))
            error = demand - angle
            current = min(lim, max(-lim, kp * error))  # the default angle loop's rate demand
            rate = self.ssc.step(axis, error, current, dt, -lim, lim)
            out.append(demand if rate is None else angle + rate / kp)
        return out[0], out[1]

    def reset(self) -> None:
        """Forget integrators and the held heading (e.g. after landing)."""
        self.ssc.disengage()
        self.attitude.reset()
        self.position.reset_xy()
        self.position.reset_z()
        self.yaw_target = None

    def _yaw(self, nav: NavState, yaw: float | None) -> float:
        if yaw is not None:
            self.yaw_target = yaw
        elif self.yaw_target is None:
            self.yaw_target = nav.yaw
        return self.yaw_target

    def idle(self, nav: NavState) -> None:
        """Landed or disarmed: level cyclic, low collective, integrators held at zero."""
        trim = self.attitude.trim
        self.ssc.disengage()
        self.attitude.reset()
        self.position.reset_xy()
        self.position.reset_z()
        self.yaw_target = None
        self.nav_roll = self.nav_pitch = 0.0
        self.outputs = (0.0, 0.0, trim.col_land_min, trim.yaw_trim)

    def fly_to(self, nav: NavState, dt: float, pos, vel_ff=(0.0, 0.0, 0.0), yaw: float | None = None,
               climb_rate: float | None = None, on_ground: bool = False, injection=None,
               acc_ff=(0.0, 0.0, 0.0)) -> None:
        """Hold or track ``pos`` (estimator NED) with velocity feed-forward ``vel_ff``
        (and acceleration feed-forward ``acc_ff``, NED m/s/s).

        ``pos`` may be ``None`` to fly ``vel_ff`` only. ``on_ground`` relaxes the
        horizontal loop (taking off: the skids still hold the vehicle).
        ``injection`` (:class:`autopilot.flight.sysid.Injection`) adds a system-
        identification input at the angle, rate or mixer level.
        """
        out = self.position.update(nav, dt, pos, vel_ff, acc_ff, climb_rate=climb_rate, relax_xy=on_ground)
        self.accel_target = out.accel_ned
        roll, pitch = out.roll, out.pitch
        yaw_rate, rates = 0.0, [0.0, 0.0, 0.0]
        mixer = [0.0, 0.0, 0.0, 0.0]  # lateral, longitudinal, collective, pedal
        if injection is not None:
            value, channel = injection.value, injection.channel
            if injection.level == "angle":
                if channel == "roll":
                    roll += value
                elif channel == "pitch":
                    pitch += value
                else:
                    # a heading-rate input moves the heading target with it, as
                    # ArduPilot's input_euler_rate_yaw, so the heading loop does not undo it
                    yaw_rate = value
                    yaw = wrap_pi(self._yaw(nav, yaw) + value * dt)
            elif injection.level == "rate":
                rates[("roll", "pitch", "yaw").index(channel)] = value
            elif injection.level == "mixer":
                mixer[("roll", "pitch", "collective", "yaw").index(channel)] = value
        heading = self._yaw(nav, yaw)
        self.nav_roll, self.nav_pitch = roll, pitch
        roll, pitch = self._angles(nav, roll, pitch, dt, relax=on_ground)
        lat, lon, ped = self.attitude.update(nav, roll, pitch, dt, yaw=heading, yaw_rate=yaw_rate,
                                             relax=on_ground, rate_offset=tuple(rates))
        col = out.collective
        if injection is not None and injection.level == "mixer":
            lim = self.attitude.trim.cyc_max
            lat = min(lim, max(-lim, lat + mixer[0]))
            lon = min(lim, max(-lim, lon + mixer[1]))
            col = min(1.0, max(-1.0, col + mixer[2]))
            ped = min(1.0, max(-1.0, ped + mixer[3]))
        self.outputs = (lat, lon, col, ped)

    def fly_level(self, nav: NavState, dt: float, collective: float | None = None,
                  climb_rate: float | None = None, roll: float = 0.0, pitch: float = 0.0) -> None:
        """Level attitude (or ``roll``/``pitch``) with the heading held.

        Give ``collective`` to set it directly (STABILIZE), or ``climb_rate`` to
        hold a vertical speed with the collective loop (ALT_HOLD, LAND without GPS).
        """
        heading = self._yaw(nav, None)
        if collective is None:
            out = self.position.update(nav, dt, None, (0.0, 0.0, 0.0),
                                       climb_rate=0.0 if climb_rate is None else climb_rate, relax_xy=True)
            collective = out.collective
        self.nav_roll, self.nav_pitch = roll, pitch
        lat, lon, ped = self.attitude.update(nav, *self._angles(nav, roll, pitch, dt), dt, yaw=heading)
        self.outputs = (lat, lon, collective, ped)

    def hold_altitude(self, nav: NavState, dt: float, down: float) -> None:
        """Level attitude, height held at ``down`` (ALT_HOLD with centred sticks)."""
        heading = self._yaw(nav, None)
        out = self.position.update(nav, dt, (nav.position_ned[0], nav.position_ned[1], down),
                                   relax_xy=True)
        self.nav_roll = self.nav_pitch = 0.0
        lat, lon, ped = self.attitude.update(nav, *self._angles(nav, 0.0, 0.0, dt), dt, yaw=heading)
        self.outputs = (lat, lon, out.collective, ped)

    # -- what the flight controller asks of any pilot ------------------
    def takeoff(self, fc, altitude: float):
        """GCS take-off, MAVSDK-style: switch to GUIDED, then climb to ``altitude``."""
        from autopilot.interface import CommandOutcome, Outcome

        if fc.mode.mode_number != fc.registry.guided:
            result = fc._switch_mode(fc.registry.guided, "take-off")
            if not result.ok:
                return result
        problem = fc.mode.start_takeoff(altitude)
        if problem:
            return CommandOutcome(Outcome.DENIED, problem)
        return CommandOutcome(Outcome.ACCEPTED)

    def land(self, fc):
        """GCS land: LAND mode."""
        from autopilot.interface import CommandOutcome, Outcome

        if fc.mode.mode_number == fc.registry.failsafe_land:
            return CommandOutcome(Outcome.ACCEPTED, "already landing")
        return fc._switch_mode(fc.registry.failsafe_land, "GCS land")

    def set_speed(self, speed: float) -> None:
        self.track.speed_override = speed

    def check_speed(self, fc, speed: float) -> str | None:
        limit = self.position.limits.vel_xy_max
        if speed > limit:
            return f"speed {speed:g} m/s above PSC_VEL_XY_MAX {limit:g}"
        return None

    def cut_throttle(self) -> None:
        """Nothing to cut: the disarmed helicopter already idles."""

    def throttle_fraction(self) -> float:
        """Collective as 0..1 (VFR_HUD throttle)."""
        return min(1.0, max(0.0, 0.5 * (self.outputs[2] + 1.0)))

    def nav_bearing(self, nav: NavState) -> float:
        """Heading the controller is steering to (rad)."""
        return self.yaw_target if self.yaw_target is not None else nav.yaw

    def crosstrack_error(self) -> float:
        """Distance of the vehicle from the track (m); the carrot makes it small."""
        return 0.0

    @staticmethod
    def heading_to(nav: NavState, target) -> float | None:
        """Heading from the vehicle to ``target``, or None when it is within 2 m."""
        dn = target[0] - nav.position_ned[0]
        de = target[1] - nav.position_ned[1]
        if math.hypot(dn, de) < 2.0:
            return None
        return math.atan2(de, dn)

