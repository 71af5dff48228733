"""Plane manoeuvres shared by its modes: track, loiter, take-off, landing approach.

Each has ``start()``, ``run(dt)`` and ``done``. Heights are metres above the
estimator origin (what TECS flies); positions are estimator NED.

The take-off and the landing follow ArduPlane: a ground roll at take-off
throttle steering for the runway line, rotation at ``TKOFF_ROTATE_SPD``, a
wings-level climb at no less than the take-off pitch; an approach on the glide
slope from the previous waypoint to the land point, a flare at
``LAND_FLARE_ALT`` (or ``LAND_FLARE_SEC`` before touch-down) holding a sink
rate that decays to ``LAND_SINK`` with the throttle shut, and a roll-out
steering along the landing line until the land detector disarms.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from autopilot.flight.control.l1 import waypoint_reached

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["Track", "Loiter", "Takeoff", "Landing"]

RUNWAY_AHEAD = 1000.0     # m: length of the climb-out line along the runway heading
ROLLOUT_HEIGHT = 0.5      # m above home under which a flaring plane counts as on its wheels
ROLLOUT_CLIMB = 0.3       # m/s: ... and neither climbing nor sinking faster than this
ROLLOUT_TIME = 0.3        # s those conditions must hold for the roll-out to start
FLARE_PITCH_GAIN = 0.1    # rad of pitch per m/s of sink-rate error in the flare
FLARE_PITCH_I = 0.1       # rad per m of accumulated sink error (trims the flare pitch)
FLARE_PITCH_MAX = 12.0    # deg: the flare never pitches up further (tail and stall margin)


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


class Landing:
    """Approach ``point`` from ``origin`` on the glide slope, flare, touch down and roll out.

    * approach: L1 on the line from ``origin`` through ``point`` (extended
      beyond it), TECS at ``LAND_ARSPD`` on a glide slope from the origin's
      height down to the flare height at the flare distance before ``point``
      (as ArduPlane, so the float of the flare ends near the land point), and
      on below it, so a high plane keeps descending;
    * flare below ``LAND_FLARE_ALT``, or when the ground is less than
      ``LAND_FLARE_SEC`` away at the current sink rate: throttle shut, wings
      within ``LEVEL_ROLL_LIMIT``, pitch holding a sink rate proportional to
      the height (an exponential flare path that starts at the approach sink
      rate) down to ``LAND_SINK``, never below ``LAND_PITCH_DEG``;
    * roll-out once on the wheels: elevator at ``TKOFF_TDRAG_ELEV`` (nose
      wheel down), the rudder steering along the landing line.

    Done when the land detector says landed (AUTO then disarms).
    """

    def __init__(self, fc: "FlightController", point, origin=None):
        self.fc = fc
        self.point = tuple(point)
        self.origin = None if origin is None else tuple(origin)
        self.flaring = False
        self.rolling = False
        self.heading = 0.0
        self.flare_height = math.nan
        self.flare_sink = math.nan
        self._pitch_trim = 0.0
        self._wheels = 0.0
        self.flare_distance = 0.0
        self.aim_height = 0.0

    @property
    def destination(self):
        return self.point

    @property
    def descending(self) -> bool:
        return True

    def start(self) -> None:
        fc = self.fc
        p = fc.nav.position_ned
        if self.origin is None or math.hypot(self.point[0] - self.origin[0],
                                             self.point[1] - self.origin[1]) < 1.0:
            self.origin = p
        self.heading = math.atan2(self.point[1] - self.origin[1], self.point[0] - self.origin[0])
        self.flaring = False
        self.rolling = False
        self._wheels = 0.0
        self._plan_flare()
        fc.pilot.steer.reset()

    def _plan_flare(self) -> None:
        """Where the glide slope meets the flare height: the flare's float before the land point."""
        lp = self.fc.pilot.land_params.value
        o, d = self.origin, self.point
        length = math.hypot(d[0] - o[0], d[1] - o[1])
        drop = -o[2] + self.fc.home_ned[2]
        self.aim_height = lp.flare_alt
        self.flare_distance = 0.0
        if length < 1.0 or drop <= lp.flare_alt:
            return
        sink = lp.arspd * drop / length
        if lp.flare_sec > 0.0:
            self.aim_height = max(lp.flare_alt, min(2.0 * lp.flare_alt, sink * lp.flare_sec))
        # The exponential flare from the aim height at the approach sink rate
        # (time constant h/sink) is down to LAND_SINK after τ·ln(sink/LAND_SINK),
        # about when the wheels touch (the sink lags the demand a little).
        tau = self.aim_height / sink
        duration = tau * math.log(max(sink / lp.sink, 1.0))
        self.flare_distance = min(lp.arspd * duration, 0.5 * length)

    def _height_demand(self) -> float:
        """Glide-slope height (m above the origin frame) at the current position."""
        o, d = self.origin, self.point
        length = math.hypot(d[0] - o[0], d[1] - o[1])
        home_h = -self.fc.home_ned[2]
        if length < 1.0:
            return home_h
        nav = self.fc.nav
        p = nav.position_ned
        along = ((p[0] - o[0]) * (d[0] - o[0]) + (p[1] - o[1]) * (d[1] - o[1])) / length
        # TECS follows a height demand through a first-order lag (TECS_HDEM_TCONST),
        # which on a ramp trails it by rate × lag: ask for the slope's height that
        # far ahead, so the plane flies on the slope rather than above it.
        along += nav.groundspeed * self.fc.pilot.tecs.params.hdem_tconst
        aim = length - self.flare_distance
        aim_h = home_h + self.aim_height if self.flare_distance > 0.0 else home_h
        frac = max(0.0, along / aim)
        return -o[2] + frac * (aim_h - (-o[2]))

    def _start_flare(self) -> bool:
        lp = self.fc.pilot.land_params.value
        height = self.fc.height_above_home()
        sink = self.fc.nav.velocity_ned[2]
        if height <= lp.flare_alt:
            return True
        # Sinking fast: start early enough to round out in LAND_FLARE_SEC.
        return lp.flare_sec > 0.0 and sink > 0.0 and height <= 2.0 * lp.flare_alt \
            and height <= sink * lp.flare_sec

    def run(self, dt: float) -> None:
        fc = self.fc
        nav = fc.nav
        pilot = fc.pilot
        lp = pilot.land_params.value
        height = fc.height_above_home()
        if not self.flaring and self._start_flare():
            self.flaring = True
            self.flare_height = max(height, 0.1)
            self.flare_sink = max(nav.velocity_ned[2], lp.sink)
            self._pitch_trim = nav.pitch
            fc.log(6, f"Flare at {height:.1f} m, sink {self.flare_sink:.1f} m/s, "
                      f"airspeed {nav.airspeed:.1f} m/s")
        ahead = (self.point[0] + RUNWAY_AHEAD * math.cos(self.heading),
                 self.point[1] + RUNWAY_AHEAD * math.sin(self.heading), self.point[2])
        if not self.flaring:
            pilot.fly_track(nav, dt, self.origin, ahead, self._height_demand(), airspeed=lp.arspd,
                            spdweight=fc.params.get("TECS_LAND_SPDWGT"))
            return
        rudder = None
        if pilot.steer.active(height):
            rudder = pilot.steer.update(nav, pilot.steer.line_heading(nav, self.point, self.heading), dt,
                                        on_wheels=self.rolling)
        guidance = pilot.l1.update_waypoint(nav, self.origin, ahead, dt)
        pilot.last_l1 = guidance
        limit = pilot.level_roll_limit
        bank = max(-limit, min(limit, guidance.bank))
        if not self.rolling:
            on_wheels = height < ROLLOUT_HEIGHT and abs(nav.velocity_ned[2]) < ROLLOUT_CLIMB
            self._wheels = self._wheels + dt if on_wheels else 0.0
            if self._wheels >= ROLLOUT_TIME or fc.landed:
                self.rolling = True
                fc.log(6, "Touch-down: roll-out")
        if self.rolling:
            tp = pilot.takeoff_params.value
            pilot.fly_attitude(nav, dt, 0.0, 0.0, 0.0, rudder=rudder, elevator=0.01 * tp.tdrag_elev)
            return
        # Exponential flare: the demanded sink falls with height, settling at LAND_SINK;
        # its time constant makes it start at the sink rate the flare began with.
        tau = self.flare_height / self.flare_sink
        sink_dem = max(lp.sink, min(self.flare_sink, max(height, 0.0) / max(tau, 0.1)))
        error = nav.velocity_ned[2] - sink_dem  # sinking too fast: positive, pitch up
        self._pitch_trim += FLARE_PITCH_I * error * dt
        lo, hi = math.radians(lp.pitch_deg), math.radians(FLARE_PITCH_MAX)
        self._pitch_trim = max(lo, min(hi, self._pitch_trim))
        pitch = max(lo, min(hi, self._pitch_trim + FLARE_PITCH_GAIN * error))
        pilot.fly_attitude(nav, dt, bank, pitch, 0.0, rudder=rudder)

    @property
    def done(self) -> bool:
        return self.fc.landed
