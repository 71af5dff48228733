"""Plane manoeuvres shared by its modes: track, loiter, take-off, landing approach.

Each has ``start()``, ``run(dt)`` and ``done``. Heights are metres above the
estimator origin (what TECS flies); positions are estimator NED.

The take-off and the landing follow ArduPlane: a ground roll at take-off
throttle steering for the runway line, rotation at ``TKOFF_ROTATE_SPD``, a
wings-level climb at no less than the take-off pitch; an approach on the glide
slope from the previous waypoint to the land point, a flare at
``LAND_FLARE_ALT`` (or ``LAND_FLARE_SEC`` before touch-down) along a path
planned to end at ``LAND_SINK`` just past the land point, with the throttle
shut, and a roll-out steering along the landing line until the land detector
disarms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from autopilot.flight.control.l1 import waypoint_reached

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["Track", "Loiter", "Takeoff", "Landing", "FlarePath", "flare_path", "natural_flare_distance"]

RUNWAY_AHEAD = 1000.0     # m: length of the climb-out line along the runway heading
# m above home under which a flaring plane counts as on its wheels (the estimate reads
# -0.1..+0.07 m on them; at 0.5 m the roll-out started with the wheels still up)
ROLLOUT_HEIGHT = 0.1
ROLLOUT_CLIMB = 0.3       # m/s: ... and neither climbing nor sinking faster than this
ROLLOUT_TIME = 0.3        # s those conditions must hold for the roll-out to start
ROLLOUT_PITCH_RATE = 4.0  # deg/s: how fast the nose is lowered to level at roll-out
DECRAB_SEC = 0.5          # s before touch-down (at the current sink) that the crab is taken out
FLARE_PITCH_GAIN = 0.2    # rad of pitch per m/s of sink-rate error in the flare
FLARE_PITCH_I = 0.3       # rad per m of accumulated sink error (trims the flare pitch)
FLARE_HGT_TCONST = 1.0    # s over which a height off the flare path is asked back as sink rate
FLARE_TOUCH_TCONST = 2.0  # s: near the ground the sink demand is LAND_SINK + height / this
FLARE_SINK_FILT = 0.5     # s: low-pass of the sink rate that may trigger the flare (gusts)
# m past the land point where the flare path meets the ground: short of the point is the
# worse miss (as a pilot aims past the threshold), and sinking air puts a plane down short
# more readily than rising air holds it up (the round-out is capped by the pitch limit and
# the speed left, the push-down is not)
FLARE_AIM_PAST = 10.0


def _height(point) -> float:
    return -point[2]


class Track:
    """Fly from ``origin`` to ``destination`` on the L1 track.

    The height demand slides linearly along the leg (ArduPilot's altitude
    slope), so a climb between waypoints is spread over the leg. Done within
    the acceptance distance (``radius``, else ``WP_RADIUS``, shortened for
    gentle turns) or when past the line through the destination.
    """

    def __init__(self, fc: "FlightController", destination, origin=None, radius: float | None = None):
        self.fc = fc
        self.destination = tuple(destination)
        self.origin = None if origin is None else tuple(origin)
        self.radius = radius if radius and radius > 0.0 else None
        self.reason = ""
        self._done = False

    def start(self) -> None:
        if self.origin is None:
            p = self.fc.nav.position_ned
            self.origin = (p[0], p[1], self.destination[2])
        self._done = False

    def _height_demand(self) -> float:
        o, d = self.origin, self.destination
        length = math.hypot(d[0] - o[0], d[1] - o[1])
        if length < 1.0:
            return _height(d)
        p = self.fc.nav.position_ned
        s = ((p[0] - o[0]) * (d[0] - o[0]) + (p[1] - o[1]) * (d[1] - o[1])) / (length * length)
        s = min(1.0, max(0.0, s))
        return _height(o) + s * (_height(d) - _height(o))

    def run(self, dt: float) -> None:
        fc = self.fc
        fc.pilot.fly_track(fc.nav, dt, self.origin, self.destination, self._height_demand())
        if not self._done:
            radius = self.radius or fc.pilot.wp.value.radius
            acceptance = fc.pilot.l1.turn_distance(fc.nav, radius)
            self._done, self.reason = waypoint_reached(fc.nav.position_ned, self.origin,
                                                       self.destination, acceptance)

    @property
    def done(self) -> bool:
        return self._done


class Loiter:
    """Circle ``center`` at ``radius`` (negative: anticlockwise); ``duration`` s once on it."""

    def __init__(self, fc: "FlightController", center, radius: float | None = None,
                 duration: float | None = None):
        self.fc = fc
        self.center = tuple(center)
        self.radius = radius
        self.duration = duration
        self.elapsed = 0.0
        self.reached = False

    @property
    def destination(self):
        return self.center

    def start(self) -> None:
        if not self.radius:
            self.radius = self.fc.pilot.wp.value.loiter_rad
        self.elapsed = 0.0
        self.reached = False

    def run(self, dt: float) -> None:
        fc = self.fc
        out = fc.pilot.fly_loiter(fc.nav, dt, self.center, self.radius, _height(self.center))
        if not self.reached:
            p = fc.nav.position_ned
            dist = math.hypot(p[0] - self.center[0], p[1] - self.center[1])
            self.reached = out.on_circle or dist <= abs(self.radius) + 5.0
        if self.reached:
            self.elapsed += dt

    @property
    def done(self) -> bool:
        return self.duration is not None and self.reached and self.elapsed >= self.duration


class Takeoff:
    """Take-off from the runway (or a climb-out if already flying) to ``altitude`` above home.

    Stages, as ArduPlane's:

    * ground roll: ``TKOFF_THR_MAX``, wings level, the elevator held at
      ``TKOFF_TDRAG_ELEV`` below ``TKOFF_TDRAG_SPD1`` (then pitch level), the
      rudder and nose wheel steering for the line along the initial heading;
    * rotation at ``TKOFF_ROTATE_SPD``: pitch to ``TKOFF_PITCH_DEG`` (or the
      mission item's minimum pitch, if larger);
    * climb: TECS pitch for the take-off height, never below that pitch, at
      take-off throttle, tracking the runway line with the bank limited to
      ``LEVEL_ROLL_LIMIT`` below ``TKOFF_LVL_ALT``.

    Done at ``altitude``.
    """

    def __init__(self, fc: "FlightController", altitude: float, min_pitch_deg: float = 0.0):
        self.fc = fc
        self.altitude = altitude
        self.min_pitch = min_pitch_deg
        self.heading = fc.nav.yaw
        self.point = fc.nav.position_ned
        self.rotated = False
        self.ground_roll = False

    @property
    def destination(self):
        p, h = self.point, self.heading
        return (p[0] + RUNWAY_AHEAD * math.cos(h), p[1] + RUNWAY_AHEAD * math.sin(h),
                self.fc.home_ned[2] - self.altitude)

    def start(self) -> None:
        fc = self.fc
        self.heading = fc.nav.yaw
        self.point = fc.nav.position_ned
        # Already flying fast enough (a climb-out ordered in the air): no ground roll.
        self.ground_roll = fc.landed
        self.rotated = not self.ground_roll
        fc.pilot.steer.reset()
        fc.takeoff_requested()

    def run(self, dt: float) -> None:
        fc = self.fc
        pilot = fc.pilot
        tp = pilot.takeoff_params.value
        nav = fc.nav
        airspeed = nav.airspeed if math.isfinite(nav.airspeed) else nav.groundspeed
        height = fc.height_above_home()
        pitch_min = math.radians(max(tp.pitch_deg, self.min_pitch))
        rudder = None
        if pilot.steer.active(height):
            rudder = pilot.steer.update(nav, pilot.steer.line_heading(nav, self.point, self.heading), dt,
                                        on_wheels=True)
        if not self.rotated and airspeed >= tp.rotate_spd:
            self.rotated = True
            fc.log(6, f"Takeoff rotate at {airspeed:.1f} m/s")
        if not self.rotated:
            elevator = None
            if tp.tdrag_elev != 0.0 and airspeed < tp.tdrag_spd1:
                elevator = 0.01 * tp.tdrag_elev
            pilot.last_l1 = pilot.l1.update_heading_hold(nav, self.heading)  # telemetry
            pilot.fly_attitude(nav, dt, 0.0, 0.0, tp.thr_max, rudder=rudder, elevator=elevator)
            return
        # Climb-out along the runway line; the wings stay nearly level low down.
        guidance = pilot.l1.update_waypoint(nav, self.point, self.destination[:2] + (0.0,), dt)
        pilot.last_l1 = guidance
        limit = pilot.level_roll_limit if height < tp.lvl_alt else math.pi
        bank = max(-limit, min(limit, guidance.bank))
        if (self.ground_roll and fc.landed) or height < pilot.steer.altitude:
            # Rotating on the main wheels: fly the rotation pitch, TECS not yet engaged.
            pilot.fly_attitude(nav, dt, bank, pitch_min, tp.thr_max, rudder=rudder)
            return
        target = fc.home_ned[2] - self.altitude
        pilot.fly_climb(nav, dt, bank, -target, pitch_min, tp.thr_max, rudder=rudder)

    @property
    def done(self) -> bool:
        return not self.fc.landed and self.fc.height_above_home() >= self.altitude - 1.0


@dataclass(frozen=True)
class FlarePath:
    """The flare as a height over the ground track: ``h(x) = (h0 + b)·e^(−x/L) − b``.

    ``x`` is the distance flown from where the flare started (m). The path
    reaches the ground ``distance`` ahead with the slope ``sink / speed``
    (``LAND_SINK`` at the ground speed), so a plane that flies it touches down
    at that sink rate on the spot, wherever the flare began. ``L`` infinite:
    the straight descent at ``sink`` (the aim is too far for a round-out: even
    ``sink`` all the way reaches the ground before it).
    """

    h0: float
    length: float   # L (m)
    offset: float   # b (m)
    slope: float    # sink / speed: the straight path's gradient

    def height(self, x: float) -> float:
        if math.isinf(self.length):
            return self.h0 - self.slope * x
        return (self.h0 + self.offset) * math.exp(-x / self.length) - self.offset

    def gradient(self, x: float) -> float:
        """−dh/dx: the descent per metre flown (sink rate = gradient × ground speed)."""
        if math.isinf(self.length):
            return self.slope
        return (self.h0 + self.offset) * math.exp(-x / self.length) / self.length


def flare_path(height: float, distance: float, speed: float, sink: float) -> FlarePath:
    """The exponential from ``height`` to the ground ``distance`` ahead, ending at ``sink``.

    With ``u = distance / L`` and ``b = L·sink/speed`` the end condition
    ``(h0 + b)·e^(−u) = b`` becomes ``c·u = e^u − 1``, ``c = h0·speed / (distance·sink)``:
    one positive root when ``c > 1``; otherwise even ``sink`` all the way reaches the
    ground first, and the path is that straight descent.
    """
    slope = sink / max(speed, 1.0)
    distance = max(distance, 1.0)
    c = height / (distance * slope)
    if c <= 1.0 + 1e-6:
        return FlarePath(height, math.inf, 0.0, slope)
    # f(u) = e^u − 1 − c·u is convex: Newton from the right of the root falls onto it.
    u = max(2.0, 2.0 * math.log(c) + 2.0)
    for _ in range(50):
        step = (math.expm1(u) - c * u) / (math.exp(u) - c)
        u -= step
        if abs(step) < 1e-10:
            break
    length = distance / u
    return FlarePath(height, length, length * slope, slope)


def natural_flare_distance(height: float, speed: float, sink_start: float, sink_end: float) -> float:
    """Ground covered by the flare path that starts at ``sink_start`` and ends at ``sink_end``.

    Matching the initial gradient ``(h0 + b)/L`` to ``sink_start/speed`` gives
    ``L = h0·speed / (sink_start − sink_end)`` and a distance ``L·ln(sink_start/sink_end)``.
    """
    if sink_start <= sink_end:
        return height * speed / sink_end  # no round-out: straight down at sink_end
    return height * speed * math.log(sink_start / sink_end) / (sink_start - sink_end)


class Landing:
    """Approach ``point`` from ``origin`` on the glide slope, flare, touch down and roll out.

    * approach: L1 on the line from ``origin`` through ``point`` (extended
      beyond it), TECS at ``LAND_ARSPD`` with its landing time constant
      (``TECS_LAND_TCONST``, tighter on the slope in gusts) and
      ``TECS_LAND_SPDWGT``, on a glide slope from the origin's height down to
      the flare height at the flare point, and on below it, so a high plane
      keeps descending. The flare point is where the flare path entered at the
      approach sink rate would touch down ``FLARE_AIM_PAST`` beyond ``point``
      (:func:`natural_flare_distance`);
    * flare at ``LAND_FLARE_ALT`` once at the flare point (a plane a downdraft
      has put low before it flies on under TECS, which climbs it back with the
      throttle, instead of flaring early into a long float with the throttle
      shut), at any height past ``point``, or whenever the ground is less than
      ``LAND_FLARE_SEC`` away at the gust-filtered sink rate: throttle shut,
      wings within ``LEVEL_ROLL_LIMIT``. The flare path (:class:`FlarePath`)
      is re-planned from where the flare starts to the touch-down point,
      ending at ``LAND_SINK``: a plane that reaches it high and late rounds
      out on a steeper path, so the wheels still touch near the point. Pitch
      holds the path's sink rate plus a correction for the height off it
      (never faster than the plane came in, and little more than ``LAND_SINK``
      close to the ground), within ``LAND_PITCH_DEG…TECS_LAND_PMAX``;
    * the crab into a crosswind is held until about ``DECRAB_SEC`` before
      the wheels touch, then the rudder turns the nose along the runway;
    * roll-out once on the wheels: the nose lowered to level at
      ``ROLLOUT_PITCH_RATE``, the elevator at ``TKOFF_TDRAG_ELEV`` (nose wheel
      down) below ``TKOFF_TDRAG_SPD1``, the rudder steering along the landing line.

    Done when the land detector says landed (AUTO then disarms).
    """

    def __init__(self, fc: "FlightController", point, origin=None):
        self.fc = fc
        self.point = tuple(point)
        self.origin = None if origin is None else tuple(origin)
        self.flaring = False
        self.rolling = False
        self.heading = 0.0
        self.length = 0.0            # m from the origin to the land point
        self.flare_distance = 0.0    # m from the flare point to the touch-down point
        self.aim_height = 0.0        # m above home at the flare point
        self.flare_height = math.nan
        self.flare_sink = math.nan
        self.path: FlarePath | None = None
        self._approach_sink = 0.0
        self._flare_along = 0.0
        self._sink_filt = 0.0
        self._pitch_trim = 0.0
        self._rollout_pitch = 0.0
        self._wheels = 0.0

    @property
    def destination(self):
        return self.point

    @property
    def descending(self) -> bool:
        return True

    @property
    def touchdown(self) -> float:
        """Where the flare path meets the ground: m along the landing line from the origin."""
        return self.length + FLARE_AIM_PAST

    def start(self) -> None:
        fc = self.fc
        p = fc.nav.position_ned
        if self.origin is None or math.hypot(self.point[0] - self.origin[0],
                                             self.point[1] - self.origin[1]) < 1.0:
            self.origin = p
        self.length = math.hypot(self.point[0] - self.origin[0], self.point[1] - self.origin[1])
        self.heading = math.atan2(self.point[1] - self.origin[1], self.point[0] - self.origin[0])
        self.flaring = False
        self.rolling = False
        self.path = None
        self._wheels = 0.0
        self._sink_filt = fc.nav.velocity_ned[2]
        self._plan_flare()
        fc.pilot.steer.reset()

    def _plan_flare(self) -> None:
        """Where the glide slope meets the flare height: the flare's float before the touch-down."""
        lp = self.fc.pilot.land_params.value
        drop = -self.origin[2] + self.fc.home_ned[2]
        self.aim_height = lp.flare_alt
        self.flare_distance = 0.0
        self._approach_sink = lp.sink
        if self.length < 1.0 or drop <= lp.flare_alt:
            return
        sink = lp.arspd * drop / self.length
        self._approach_sink = sink
        if lp.flare_sec > 0.0:
            self.aim_height = max(lp.flare_alt, min(2.0 * lp.flare_alt, sink * lp.flare_sec))
        self.flare_distance = min(natural_flare_distance(self.aim_height, lp.arspd, sink, lp.sink),
                                  0.5 * self.length)

    def _along(self) -> float:
        """Distance flown along the landing line from the origin (m)."""
        p, o = self.fc.nav.position_ned, self.origin
        return (p[0] - o[0]) * math.cos(self.heading) + (p[1] - o[1]) * math.sin(self.heading)

    def _track_speed(self) -> float:
        """Ground speed along the landing line (m/s)."""
        v = self.fc.nav.velocity_ned
        return v[0] * math.cos(self.heading) + v[1] * math.sin(self.heading)

    def _height_demand(self) -> float:
        """Glide-slope height (m above the origin frame) at the current position."""
        home_h = -self.fc.home_ned[2]
        if self.length < 1.0:
            return home_h
        # TECS follows a height demand through a first-order lag (TECS_HDEM_TCONST),
        # which on a ramp trails it by rate × lag: ask for the slope's height that
        # far ahead, so the plane flies on the slope rather than above it.
        along = self._along() + self.fc.nav.groundspeed * self.fc.pilot.tecs.params.hdem_tconst
        aim = self.touchdown - self.flare_distance
        aim_h = home_h + self.aim_height if self.flare_distance > 0.0 else home_h
        frac = max(0.0, along / aim)
        return -self.origin[2] + frac * (aim_h - (-self.origin[2]))

    def _start_flare(self, height: float) -> bool:
        """Whether the flare starts now (see the class docstring)."""
        lp = self.fc.pilot.land_params.value
        along = self._along()
        if along >= self.length:
            return True  # past the land point: flare whatever the height says (as ArduPlane)
        # Sinking fast: start early enough to round out in LAND_FLARE_SEC. The sink is
        # filtered, so a gust's moment of fast sink does not start the flare high.
        sink = self._sink_filt
        if lp.flare_sec > 0.0 and sink > 0.0 and height <= 2.0 * lp.flare_alt \
                and height <= sink * lp.flare_sec:
            return True
        reached = self.flare_distance <= 0.0 or along >= self.touchdown - self.flare_distance
        return height <= lp.flare_alt and reached

    def _begin_flare(self, height: float) -> None:
        """Plan the flare path from here to the touch-down point."""
        fc = self.fc
        nav = fc.nav
        lp = fc.pilot.land_params.value
        self.flaring = True
        self.flare_height = max(height, 0.1)
        # A high plane's re-planned path starts steep: it is never asked to sink faster
        # than it came in.
        self.flare_sink = max(self._sink_filt, self._approach_sink, lp.sink)
        self._pitch_trim = nav.pitch
        self._flare_along = self._along()
        speed = max(self._track_speed(), 0.5 * lp.arspd)
        self.path = flare_path(self.flare_height, self.touchdown - self._flare_along, speed, lp.sink)
        fc.log(6, f"Flare at {height:.1f} m, {self.length - self._flare_along:.0f} m before the point, "
                  f"sink {nav.velocity_ned[2]:.1f} m/s, airspeed {nav.airspeed:.1f} m/s")

    def _flare_sink_demand(self, height: float) -> float:
        """Sink rate (m/s) that flies the flare path from here."""
        lp = self.fc.pilot.land_params.value
        x = self._along() - self._flare_along
        speed = max(self._track_speed(), 1.0)
        demand = self.path.gradient(x) * speed + (height - self.path.height(x)) / FLARE_HGT_TCONST
        # Near the ground the demand is held to LAND_SINK plus a little per metre up, so
        # neither a height error after a gust nor the path's end slams the wheels down.
        ceiling = min(self.flare_sink, lp.sink + max(height, 0.0) / FLARE_TOUCH_TCONST)
        return max(0.0, min(demand, ceiling))

    def run(self, dt: float) -> None:
        fc = self.fc
        nav = fc.nav
        pilot = fc.pilot
        lp = pilot.land_params.value
        height = fc.height_above_home()
        self._sink_filt += (nav.velocity_ned[2] - self._sink_filt) * min(1.0, dt / FLARE_SINK_FILT)
        if not self.flaring and self._start_flare(height):
            self._begin_flare(height)
        ahead = (self.point[0] + RUNWAY_AHEAD * math.cos(self.heading),
                 self.point[1] + RUNWAY_AHEAD * math.sin(self.heading), self.point[2])
        if not self.flaring:
            pilot.fly_track(nav, dt, self.origin, ahead, self._height_demand(), airspeed=lp.arspd,
                            spdweight=fc.params.get("TECS_LAND_SPDWGT"), landing=True)
            return
        guidance = pilot.l1.update_waypoint(nav, self.origin, ahead, dt)
        pilot.last_l1 = guidance
        limit = pilot.level_roll_limit
        bank = max(-limit, min(limit, guidance.bank))
        climb = -nav.velocity_ned[2]
        if not self.rolling:
            on_wheels = height < ROLLOUT_HEIGHT and abs(climb) < ROLLOUT_CLIMB
            self._wheels = self._wheels + dt if on_wheels else 0.0
            if self._wheels >= ROLLOUT_TIME or fc.landed:
                self.rolling = True
                self._rollout_pitch = max(0.0, nav.pitch)
                fc.log(6, "Touch-down: roll-out")
        # The crab into a crosswind is kept until the wheels are about to touch: taken
        # out any earlier, the wings-level plane drifts downwind for the rest of the float.
        decrab = self.rolling or max(height, 0.0) <= DECRAB_SEC * max(-climb, lp.sink)
        rudder = None
        if pilot.steer.active(height) and decrab:
            rudder = pilot.steer.update(nav, pilot.steer.line_heading(nav, self.point, self.heading), dt,
                                        on_wheels=self.rolling)
        else:
            pilot.steer.reset()
        if self.rolling:
            # Lower the nose to level at a gentle rate, and press the nose wheel down only
            # below TKOFF_TDRAG_SPD1 (as the take-off roll holds it): were the main wheels
            # still a hand's breadth up, a sudden nose-down would drop the plane.
            tp = pilot.takeoff_params.value
            self._rollout_pitch = max(0.0, self._rollout_pitch - math.radians(ROLLOUT_PITCH_RATE) * dt)
            airspeed = nav.airspeed if math.isfinite(nav.airspeed) else nav.groundspeed
            if self._rollout_pitch > 0.0 or airspeed >= tp.tdrag_spd1:
                pilot.fly_attitude(nav, dt, 0.0, self._rollout_pitch, 0.0, rudder=rudder)
            else:
                pilot.fly_attitude(nav, dt, 0.0, 0.0, 0.0, rudder=rudder, elevator=0.01 * tp.tdrag_elev)
            return
        error = nav.velocity_ned[2] - self._flare_sink_demand(height)  # sinking too fast: pitch up
        lo = math.radians(lp.pitch_deg)
        hi = max(lo, math.radians(pilot.tecs.params.land_pmax or fc.params.get("PTCH_LIM_MAX_DEG")))
        self._pitch_trim = max(lo, min(hi, self._pitch_trim + FLARE_PITCH_I * error * dt))
        pitch = max(lo, min(hi, self._pitch_trim + FLARE_PITCH_GAIN * error))
        pilot.fly_attitude(nav, dt, bank, pitch, 0.0, rudder=rudder)

    @property
    def done(self) -> bool:
        return self.fc.landed
