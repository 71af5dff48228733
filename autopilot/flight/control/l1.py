"""L1 lateral guidance (as ArduPilot's AP_L1_Control): tracks, loiter circles, headings.

Park, Deyst & How's L1 law steers towards a reference point a distance
``L1 = ζ·T·V/π`` ahead on the track (``T`` = ``NAVL1_PERIOD``, ``ζ`` =
``NAVL1_DAMPING``, ``V`` ground speed). With ``η`` the angle between the ground
velocity and the line to that point, the lateral acceleration demand is
``a = K·V²/L1·sin η`` with ``K = 4ζ²``: a second-order track response of
period ``T`` and damping ``ζ``. A small cross-track integrator
(``NAVL1_XTRACK_I``) removes the steady offset a crosswind leaves.

A loiter blends two laws, as ArduPilot does: the L1 capture law pointing at
the centre while far outside the circle, and on the circle a PD on the radius
error plus the centripetal acceleration ``V²/R``. The bank demand is
``atan(a/g)·cos θ``, limited to ``ROLL_LIMIT_DEG``.

Positions are local NED ``(north, east)`` metres, bearings radians clockwise
from north, crosstrack error positive when the vehicle is *left* of the track
(ArduPilot's sign), loiter crosstrack error the distance outside the circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import clamp, wrap_pi
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = [
    "L1Params", "L1_PARAMS", "L1Output", "L1Control", "turn_distance", "passed_point",
    "waypoint_reached",
]

GRAVITY = 9.81
_XTRACK_I_LIMIT = 0.1  # rad: the integrator may only trim the intercept angle slightly
_XTRACK_I_WINDOW = math.radians(5.0)  # integrate only once nearly on track
_NU_INDECISION = 0.9 * math.pi


@dataclass(frozen=True)
class L1Params:
    """L1 guidance settings (``NAVL1_*``)."""

    period: float
    damping: float
    xtrack_i: float


@dataclass(frozen=True)
class _RollLimit:
    roll_limit_deg: float


@dataclass(frozen=True, slots=True)
class L1Output:
    """What one guidance step demands and reports.

    Attributes
    ----------
    bank : float
        Bank angle demand (rad, right positive), within ``ROLL_LIMIT_DEG``.
    lateral_accel : float
        Lateral acceleration demand (m/s², right positive) before the bank limit.
    crosstrack_error : float
        Track: distance from the line (m, positive left of it); loiter: distance
        outside the circle (m).
    nav_bearing : float
        Direction the vehicle is being steered towards (rad).
    target_bearing : float
        Bearing from the vehicle to the waypoint or loiter centre (rad).
    bearing_error : float
        ``η``, the angle from the ground track to the L1 point (rad).
    l1_distance : float
        The L1 look-ahead distance (m).
    on_circle : bool
        Loiter only: flying the circle rather than capturing it.
    """

    bank: float
    lateral_accel: float
    crosstrack_error: float
    nav_bearing: float
    target_bearing: float
    bearing_error: float
    l1_distance: float
    on_circle: bool = False


L1_PARAMS = param_group(
    "NAVL1_",
    ParamSpec("PERIOD", 15.0, "s", (1.0, 60.0), increment=0.5,
              description="Period of the track response (smaller is tighter)"),
    ParamSpec("DAMPING", 0.75, "", (0.6, 1.0), increment=0.05,
              description="Damping ratio of the track response"),
    ParamSpec("XTRACK_I", 0.02, "", (0.0, 0.1), increment=0.01,
              description="Cross-track integrator gain against steady crosswind offsets"),
)


def turn_distance(l1_distance: float, wp_radius: float, turn_angle: float | None = None) -> float:
    """Distance before a waypoint at which to start the turn onto the next leg (m).

    As ``AP_L1_Control::turn_distance``: at most ``wp_radius`` and the L1
    distance, scaled down for turns gentler than 90° (``turn_angle`` in rad;
    ``None`` for an unknown next leg).
    """
    d90 = min(wp_radius, l1_distance)
    if turn_angle is None:
        return d90
    a = abs(turn_angle)
    return d90 if a >= 0.5 * math.pi else d90 * a / (0.5 * math.pi)


def passed_point(position, prev_wp, next_wp) -> bool:
    """The vehicle is past the line through ``next_wp`` perpendicular to the leg.

    As ArduPilot's ``location_passed_point``; all arguments ``(north, east)`` m.
    """
    an, ae = next_wp[0] - prev_wp[0], next_wp[1] - prev_wp[1]
    bn, be = position[0] - next_wp[0], position[1] - next_wp[1]
    if an * an + ae * ae < 1e-6:
        return False
    return an * bn + ae * be >= 0.0


def waypoint_reached(position, prev_wp, next_wp, acceptance: float) -> tuple[bool, str]:
    """Whether the leg to ``next_wp`` is done, and why (``"distance"`` or ``"passed"``).

    ``acceptance`` is the distance (m) at which the waypoint counts as reached,
    typically :func:`turn_distance` of the waypoint radius and the next turn.
    """
    dist = math.hypot(next_wp[0] - position[0], next_wp[1] - position[1])
    if dist <= acceptance:
        return True, "distance"
    if passed_point(position, prev_wp, next_wp):
        return True, "passed"
    return False, ""


class L1Control:
    """L1 guidance: :meth:`update_waypoint`, :meth:`update_loiter`, :meth:`update_heading_hold`.

    Parameters
    ----------
    params : ParamStore
        Holding :data:`L1_PARAMS` and ``ROLL_LIMIT_DEG``
        (:data:`~autopilot.flight.control.plane_attitude.PLANE_ATTITUDE_PARAMS`).
    """

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, L1Params, "NAVL1_")
        self._roll = BoundParams(params, _RollLimit, "")
        self.reset()

    @property
    def params(self) -> L1Params:
        return self._p.value

    def reset(self) -> None:
        """Forget the cross-track integrator and the turn-direction memory."""
        self._xtrack_i = 0.0
        self._xtrack_i_gain_prev = -1.0
        self._last_nu = 0.0
        self.last: L1Output | None = None

    def l1_distance(self, groundspeed: float) -> float:
        """The L1 look-ahead distance at ``groundspeed`` (m)."""
        p = self._p.value
        return p.damping * p.period * groundspeed / math.pi

    def _ground(self, nav: NavState) -> tuple[float, float, float]:
        vn, ve = nav.velocity_ned[0], nav.velocity_ned[1]
        speed = math.hypot(vn, ve)
        if speed < 0.1:
            # Hardly moving: steer as though flying along the nose at walking pace.
            vn, ve, speed = 0.1 * math.cos(nav.yaw), 0.1 * math.sin(nav.yaw), 0.1
        return vn, ve, speed

    def _prevent_indecision(self, nu: float, target_bearing: float, yaw: float) -> float:
        """Keep turning the same way when the target is almost straight behind."""
        if (abs(nu) > _NU_INDECISION and abs(self._last_nu) > _NU_INDECISION
                and abs(wrap_pi(target_bearing - yaw)) > math.radians(120.0)
                and nu * self._last_nu < 0.0):
            nu = self._last_nu
        self._last_nu = nu
        return nu

    def _bank(self, lat_acc: float, pitch: float) -> float:
        lim = math.radians(self._roll.value.roll_limit_deg)
        bank = math.atan(lat_acc / GRAVITY) * math.cos(pitch)
        return clamp(bank, -lim, lim)

    def update_waypoint(self, nav: NavState, prev_wp, next_wp, dt: float,
                        dist_min: float = 0.0) -> L1Output:
        """Follow the track from ``prev_wp`` to ``next_wp`` (``(north, east)`` m).

        Far behind the start point the vehicle first flies back to it; well past
        the end point it turns back to that; otherwise it follows the line.

        Parameters
        ----------
        dt : float
            Step (s), for the cross-track integrator.
        dist_min : float
            Lower bound of the L1 distance (m).
        """
        p = self._p.value
        pn, pe = nav.position_ned[0], nav.position_ned[1]
        vn, ve, speed = self._ground(nav)
        l1 = max(self.l1_distance(speed), dist_min, 0.1)
        k_l1 = 4.0 * p.damping * p.damping
        target_bearing = math.atan2(next_wp[1] - pe, next_wp[0] - pn)

        abn, abe = next_wp[0] - prev_wp[0], next_wp[1] - prev_wp[1]
        ab_len = math.hypot(abn, abe)
        if ab_len < 1e-6:
            abn, abe = next_wp[0] - pn, next_wp[1] - pe
            ab_len = math.hypot(abn, abe)
            if ab_len < 1e-6:
                abn, abe, ab_len = math.cos(nav.yaw), math.sin(nav.yaw), 1.0
        abn, abe = abn / ab_len, abe / ab_len
        an, ae = pn - prev_wp[0], pe - prev_wp[1]
        crosstrack = an * abe - ae * abn
        wp_a_dist = math.hypot(an, ae)
        along = an * abn + ae * abe

        if wp_a_dist > l1 and along / max(wp_a_dist, 1.0) < -0.7071:
            # Far behind the start and pointing away from the leg: fly to the start.
            un, ue = an / wp_a_dist, ae / wp_a_dist
            nu = math.atan2(vn * (-ue) - ve * (-un), vn * (-un) + ve * (-ue))
            nav_bearing = math.atan2(-ue, -un)
        elif along > ab_len + speed * 3.0 and ab_len > 1e-6:
            # Well past the end: fly back to it.
            bn, be = pn - next_wp[0], pe - next_wp[1]
            b_len = max(math.hypot(bn, be), 1e-6)
            un, ue = bn / b_len, be / b_len
            nu = math.atan2(vn * (-ue) - ve * (-un), vn * (-un) + ve * (-ue))
            nav_bearing = math.atan2(-ue, -un)
        else:
            xtrack_vel = vn * abe - ve * abn
            ltrack_vel = vn * abn + ve * abe
            nu2 = math.atan2(xtrack_vel, ltrack_vel)
            nu1 = math.asin(clamp(crosstrack / l1, -0.7071, 0.7071))
            if p.xtrack_i <= 0.0 or p.xtrack_i != self._xtrack_i_gain_prev:
                self._xtrack_i = 0.0
                self._xtrack_i_gain_prev = p.xtrack_i
            elif abs(nu1) < _XTRACK_I_WINDOW and dt > 0.0:
                self._xtrack_i = clamp(self._xtrack_i + nu1 * p.xtrack_i * dt,
                                       -_XTRACK_I_LIMIT, _XTRACK_I_LIMIT)
            nu1 += self._xtrack_i
            nu = nu1 + nu2
            nav_bearing = math.atan2(abe, abn) + nu1

        nu = self._prevent_indecision(nu, target_bearing, nav.yaw)
        nu = clamp(nu, -0.5 * math.pi, 0.5 * math.pi)
        lat_acc = k_l1 * speed * speed / l1 * math.sin(nu)
        self.last = L1Output(self._bank(lat_acc, nav.pitch), lat_acc, crosstrack,
                             wrap_pi(nav_bearing), target_bearing, nu, l1)
        return self.last

    def update_loiter(self, nav: NavState, center, radius: float, direction: int = 1) -> L1Output:
        """Capture and fly a circle about ``center`` (``(north, east)`` m).

        Parameters
        ----------
        radius : float
            Circle radius (m), > 0.
        direction : int
            1 clockwise (right turns), −1 counter-clockwise.
        """
        p = self._p.value
        direction = 1 if direction >= 0 else -1
        radius = max(abs(radius), 1.0)
        pn, pe = nav.position_ned[0], nav.position_ned[1]
        vn, ve, speed = self._ground(nav)
        omega = 2.0 * math.pi / p.period
        kx = omega * omega
        kv = 2.0 * p.damping * omega
        k_l1 = 4.0 * p.damping * p.damping
        l1 = max(self.l1_distance(speed), 0.1)
        target_bearing = math.atan2(center[1] - pe, center[0] - pn)

        an, ae = pn - center[0], pe - center[1]
        dist = math.hypot(an, ae)
        if dist > 0.1:
            un, ue = an / dist, ae / dist
        else:
            un, ue = vn / speed, ve / speed
        # Components of the ground velocity about the radial direction.
        xtrack_vel_cap = un * ve - ue * vn
        ltrack_vel_cap = -(vn * un + ve * ue)
        nu = math.atan2(xtrack_vel_cap, ltrack_vel_cap)
        nu = self._prevent_indecision(nu, target_bearing, nav.yaw)
        nu = clamp(nu, -0.5 * math.pi, 0.5 * math.pi)
        lat_acc_cap = k_l1 * speed * speed / l1 * math.sin(nu)

        xtrack_err = dist - radius
        xtrack_vel_circ = -ltrack_vel_cap  # outward radial speed
        lat_acc_pd = xtrack_err * kx + xtrack_vel_circ * kv
        vel_tangent = xtrack_vel_cap * direction
        if ltrack_vel_cap < 0.0 and vel_tangent < 0.0:
            # Moving outwards the wrong way round: no PD pull that would tighten the wrong turn.
            lat_acc_pd = max(lat_acc_pd, 0.0)
        lat_acc_ctr = vel_tangent * vel_tangent / max(0.5 * radius, radius + xtrack_err)
        lat_acc_circ = direction * (lat_acc_pd + lat_acc_ctr)
        nav_bearing = math.atan2(-ue, -un)
        if xtrack_err > 0.0 and direction * lat_acc_cap < direction * lat_acc_circ:
            self.last = L1Output(self._bank(lat_acc_cap, nav.pitch), lat_acc_cap, xtrack_err,
                                 nav_bearing, target_bearing, nu, l1, on_circle=False)
        else:
            self.last = L1Output(self._bank(lat_acc_circ, nav.pitch), lat_acc_circ, xtrack_err,
                                 nav_bearing, target_bearing, 0.0, l1, on_circle=True)
        return self.last

    def update_heading_hold(self, nav: NavState, heading: float) -> L1Output:
        """Turn onto and hold ``heading`` (rad from north).

        ``a = 2 V ω sin(heading error)`` with ``ω = 2π/NAVL1_PERIOD``: a
        first-order heading response of time constant ``1/(2ω)``.
        """
        p = self._p.value
        omega = 2.0 * math.pi / p.period
        _, _, speed = self._ground(nav)
        nu = wrap_pi(heading - nav.yaw)
        nu_c = clamp(nu, -0.5 * math.pi, 0.5 * math.pi)
        lat_acc = 2.0 * math.sin(nu_c) * speed * omega
        self.last = L1Output(self._bank(lat_acc, nav.pitch), lat_acc, 0.0, wrap_pi(heading),
                             wrap_pi(heading), nu, speed / omega)
        return self.last

    def turn_distance(self, nav: NavState, wp_radius: float,
                      turn_angle: float | None = None) -> float:
        """:func:`turn_distance` at the current ground speed."""
        return turn_distance(self.l1_distance(nav.groundspeed), wp_radius, turn_angle)
