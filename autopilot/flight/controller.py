"""The flight controller: estimator → mode → controllers, behind :class:`FlightInterface`.

:class:`FlightController` is what runs on board. The runner calls
:meth:`~FlightController.update` at the control rate with a
:class:`~autopilot.hal.SensorFrame` and applies the returned
:class:`~autopilot.hal.ActuatorCommand`; the MAVLink servers call the
:class:`~autopilot.interface.FlightInterface` methods and read
:meth:`~FlightController.status`.

Behaviour follows ArduPilot where it matters to ground stations:

* :meth:`set_mode` is the only way to change mode; it checks the mode's
  predicates (known number, position estimate, home) and the mode's own
  ``enter``, and logs the reason for every change or refusal.
* Home is set automatically at the first healthy position and again at arming.
* Arming runs the pre-arm checks (:mod:`autopilot.flight.arming`); the vehicle
  disarms by itself when a landing mode touches down, and after
  ``DISARM_DELAY`` seconds landed without taking off.
* A helicopter in a position mode that loses its position estimate for 2 s
  switches to LAND (the EKF failsafe).
* System identification (:mod:`autopilot.flight.sysid`): the helicopter's
  SYSTEMID mode (25), or on either vehicle MAV_CMD_DO_AUX_FUNCTION 184 (SystemID)
  high to start and low to stop; the plane excites in whatever mode it flies.
"""

from __future__ import annotations

import math
import time as _time
from collections import deque
from typing import Callable, Sequence

from autopilot.flight.arming import prearm_failure
from autopilot.flight.avoidance import Avoidance
from autopilot.flight.battery import BatteryMonitor
from autopilot.flight.estimator import Estimator, NavState, make_estimator
from autopilot.flight.failsafe import Failsafes
from autopilot.flight.geo import GeoReference
from autopilot.flight.land_detector import HeliLandDetector, PlaneLandDetector
from autopilot.flight.mission import MissionExecutor, validate_mission
from autopilot.flight.mission import commands as cmd
from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.registry import ModeRegistry, registry_for
from autopilot.flight.sysid import AUX_SYSTEMID, SystemId
from autopilot.flight.vecmath import wrap_2pi, wrap_pi
from autopilot.hal import ActuatorCommand, SensorFrame, channels_for
from autopilot.interface import CommandOutcome, MissionItem, Outcome, VehicleStatus
from autopilot.params import ParamStore
from autopilot.traffic import TrafficFeed

__all__ = ["FlightController", "Severity", "SENSOR_BITS"]

EKF_FAILSAFE_TIME = 2.0  # s of lost position in a position mode before the heli lands
_TECS_MODES = frozenset({10, 11, 12, 15})  # plane modes whose height loop SID_AXIS 23 moves
_ATTITUDE_AXES = frozenset(range(24, 29))  # plane SID_AXIS angle/rate inputs: not in MANUAL (0)


class Severity:
    """MAV_SEVERITY values for :attr:`FlightController.on_message`."""

    EMERGENCY, ALERT, CRITICAL, ERROR, WARNING, NOTICE, INFO, DEBUG = range(8)


# MAV_SYS_STATUS_SENSOR bits (the flight code does not import pymavlink).
SENSOR_BITS = {
    "gyro": 1, "accel": 2, "mag": 4, "baro": 8, "airspeed": 16, "gps": 32,
    "rate_control": 1024, "attitude": 2048, "yaw": 4096, "z_control": 8192,
    "xy_control": 16384, "motors": 32768, "ahrs": 2097152, "battery": 33554432,
    "prearm": 268435456,
}

# MAV_LANDED_STATE
LANDED_STATE_ON_GROUND, LANDED_STATE_IN_AIR, LANDED_STATE_TAKEOFF, LANDED_STATE_LANDING = 1, 2, 3, 4

Logger = Callable[[int, str], None]


class FlightController:
    """One vehicle's flight code.

    Parameters
    ----------
    vehicle_type : ``"heli"`` or ``"plane"``
    params : ParamStore
        Holding :func:`autopilot.flight.parameters.flight_param_groups` of the type.
    estimator : Estimator, optional
        Default: the one ``AHRS_EKF_TYPE`` selects (:func:`~autopilot.flight.estimator.make_estimator`).
    on_message : callable(severity, text), optional
        Receives every log line (the runner forwards them as STATUSTEXT).
    """

    def __init__(self, vehicle_type: str, params: ParamStore, estimator: Estimator | None = None,
                 on_message: Logger | None = None):
        self.vehicle_type = vehicle_type
        self.channel_names = channels_for(vehicle_type)
        self.params = params
        self.estimator = estimator if estimator is not None else make_estimator(params)
        self.nav: NavState = self.estimator.state
        self.on_message = on_message
        self.messages: deque[tuple[float, int, str]] = deque(maxlen=200)
        self.time = 0.0
        self.dt = 0.0
        self.last_frame: SensorFrame | None = None
        self.armed = False
        self.home: GeoReference | None = None
        self.speed_override: float | None = None
        self.battery = BatteryMonitor(params)
        self.registry: ModeRegistry = registry_for(vehicle_type)
        if vehicle_type == "heli":
            from autopilot.flight.control.heli_pilot import HeliPilot

            self.pilot = HeliPilot(params)
            self.land_detector = HeliLandDetector(landed=True)
        else:
            from autopilot.flight.control.plane_pilot import PlanePilot

            self.pilot = PlanePilot(params)
            self.land_detector = PlaneLandDetector(landed=True)
        # the state-space slot reports refused commits and reverts as STATUSTEXT
        self.pilot.ssc.on_message = self.log
        self.executor = MissionExecutor(lambda item, seq: False, lambda item, seq: True,
                                       self.change_speed_silently, lambda: None,
                                       lambda text: self.log(Severity.INFO, text))
        self._mission_start_seq: int | None = None
        self._modes: dict[int, Mode] = {}
        initial = self.registry.default
        if "INITIAL_MODE" in params and int(params.get("INITIAL_MODE")) in self.registry.modes:
            initial = int(params.get("INITIAL_MODE"))
        self.mode: Mode = self._mode_instance(self.registry.modes[initial])
        self.mode.enter()
        self._deferred: tuple[int, str] | None = None
        self._landed_idle = 0.0
        self._no_position = 0.0
        self._was_landed = True
        self._load = 0.0
        self.sysid = SystemId(self)
        self.failsafe = Failsafes(self)  # GCS loss, low battery, geofence (autopilot/flight/failsafe.py)
        # Other vehicles' reported positions (FOLLOW, separation); the runner hands one in.
        self.traffic: TrafficFeed | None = None
        self.avoidance = Avoidance(self)
        if vehicle_type == "heli":
            self.pilot.position.velocity_adjust = self.avoidance.adjust
        self.output = ActuatorCommand(tuple(self.pilot.outputs), self.channel_names, False)

    # ------------------------------------------------------------------ loop
    def update(self, frame: SensorFrame, dt: float) -> ActuatorCommand:
        """One control step: estimate, decide, control. Returns the outputs."""
        start = _time.perf_counter()
        self.time = frame.time
        self.dt = dt
        self.last_frame = frame
        self.nav = nav = self.estimator.update(frame, dt)
        for severity, text in getattr(self.estimator, "drain_events", tuple)():
            self.log(severity, text)  # "GPS lost", "GPS recovered" as STATUSTEXT
        self.battery.update(frame.battery_voltage, frame.battery_current, dt)
        if self.home is None and nav.health.position and nav.origin is not None:
            self._set_home_here("home set at first position fix")
        self._update_landed(dt)
        self._failsafes(dt)
        self.failsafe.update(dt)
        self.avoidance.update(dt)
        injection = None
        if self.vehicle_type == "plane":
            # The plane's excitation rides on whatever mode flies: set before (height demand,
            # attitude loops), add after (mixer); set every step, so a stop clears it.
            injection = self.sysid.update()
            self.pilot.set_excitation(injection)
        if self.armed:
            self.mode.run(dt)
        else:
            self._run_disarmed(dt)
        if injection is not None and injection.level == "mixer":
            self._add_to_output(injection)
        if self._deferred is not None:
            number, reason = self._deferred
            self._deferred = None
            self._switch_mode(number, reason)
        self.output = ActuatorCommand(tuple(self.pilot.outputs), self.channel_names, self.armed)
        # A model-aided estimator (the EKF's rotor-flapping airspeed) needs what the servos get.
        feed = getattr(self.estimator, "set_controls", None)
        if feed is not None:
            feed(self.output, not self.land_detector.landed)
        if dt > 0.0:
            used = (_time.perf_counter() - start) / dt
            self._load += 0.05 * (used - self._load)
        return self.output

    def _add_to_output(self, injection) -> None:
        index = {"aileron": 0, "elevator": 1, "rudder": 3}[injection.channel]
        out = list(self.pilot.outputs)
        out[index] = min(1.0, max(-1.0, out[index] + injection.value))
        self.pilot.outputs = tuple(out)

    def _run_disarmed(self, dt: float) -> None:
        if self.vehicle_type == "heli":
            self.pilot.idle(self.nav)
        else:
            # A gliding plane keeps its stabilisation; the throttle stays shut.
            self.mode.run(dt)
            self.pilot.cut_throttle()

    def _update_landed(self, dt: float) -> None:
        nav = self.nav
        if self.vehicle_type == "heli":
            col = self.pilot.outputs[2]
            landed = self.land_detector.update(nav, dt, col, self.params.get("H_COL_HOVER"),
                                               self.params.get("H_COL_ZERO_THRST"))
        else:
            landed = self.land_detector.update(nav, dt, self.params.get("TECS_SPD_MIN"))
        if landed and not self._was_landed:
            self.log(Severity.INFO, "Landed")
            if self.executor.running:
                self.executor.update()  # a mission landing item completes on touch-down
            if self.armed and getattr(self.mode, "disarm_on_land", False):
                self._disarm("landed")
            self._landed_idle = 0.0
        elif not landed and self._was_landed:
            self.log(Severity.INFO, "Airborne")
        self._was_landed = landed
        delay = self.params.get("DISARM_DELAY")
        if self.armed and landed and delay > 0 and not getattr(self.mode, "taking_off", False):
            self._landed_idle += dt
            if self._landed_idle >= delay:
                self._disarm("auto disarm: landed")
        else:
            self._landed_idle = 0.0

    def _failsafes(self, dt: float) -> None:
        if self.mode.requires_position and not self.nav.health.position and not self.landed:
            self._no_position += dt
            if self._no_position >= EKF_FAILSAFE_TIME and self.vehicle_type == "heli":
                self.log(Severity.CRITICAL, f"EKF failsafe: {self.nav.health.reason}")
                self._no_position = 0.0
                self._switch_mode(self.registry.failsafe_land, "EKF failsafe")
        else:
            self._no_position = 0.0

    # ------------------------------------------------------------- helpers
    @property
    def landed(self) -> bool:
        return self.land_detector.landed

    @property
    def home_set(self) -> bool:
        return self.home is not None

    def log(self, severity: int, text: str) -> None:
        """Record a message for the pilot (STATUSTEXT)."""
        self.messages.append((self.time, severity, text))
        if self.on_message is not None:
            self.on_message(severity, text)

    def defer_mode(self, number: int, reason: str) -> None:
        """Switch mode after the current step (for modes that hand over, e.g. mission end)."""
        self._deferred = (number, reason)

    def takeoff_requested(self) -> None:
        """A take-off manoeuvre started: the auto-disarm timer restarts."""
        self._landed_idle = 0.0

    def height_above_home(self) -> float:
        return self.home_ned[2] - self.nav.position_ned[2]

    def item_altitude_rel(self, item: MissionItem) -> float:
        """The item's altitude as height above home (m)."""
        if item.frame in cmd.ABSOLUTE_FRAMES and self.home is not None:
            return item.alt - self.home.alt_amsl
        return item.alt

    def item_position(self, item: MissionItem) -> tuple[float, float, float]:
        """The item's position in the estimator frame (lat = lon = 0 means here)."""
        p = self.nav.position_ned
        down = self.home_ned[2] - self.item_altitude_rel(item)
        if item.lat_deg == 0.0 and item.lon_deg == 0.0:
            return (p[0], p[1], down)
        origin = self.nav.origin
        if origin is None:
            return (p[0], p[1], down)
        n, e, _ = origin.to_ned(item.lat_deg, item.lon_deg, origin.alt_amsl)
        return (n, e, down)

    def mission_start_seq(self) -> int | None:
        """Where AUTO starts: a requested item, else resume (from 1 after a finished mission)."""
        seq, self._mission_start_seq = self._mission_start_seq, None
        if seq is not None:
            return seq
        if self.executor.finished:
            return 1
        return None

    def change_speed_silently(self, speed: float) -> None:
        """DO_CHANGE_SPEED from the mission."""
        self.speed_override = speed
        self.pilot.set_speed(speed)
        self.log(Severity.INFO, f"speed set to {speed:.1f} m/s")

    def _set_home_here(self, why: str) -> None:
        nav = self.nav
        lat, lon, alt = nav.origin.to_geodetic(*nav.position_ned)
        self._set_home(lat, lon, alt)
        self.log(Severity.INFO, why)

    def _set_home(self, lat: float, lon: float, alt: float) -> None:
        self.home = GeoReference(lat, lon, alt)

    @property
    def home_ned(self) -> tuple[float, float, float]:
        """Home in the estimator frame (the origin until home is known)."""
        home, origin = self.home, self.nav.origin
        if home is None or origin is None:
            return (0.0, 0.0, 0.0)
        return origin.to_ned(home.lat_deg, home.lon_deg, home.alt_amsl)

    def _mode_instance(self, cls: type[Mode]) -> Mode:
        inst = self._modes.get(cls.mode_number)
        if inst is None:
            inst = self._modes[cls.mode_number] = cls(self)
        return inst

    def _switch_mode(self, number: int, reason: str) -> CommandOutcome:
        cls, problem = self.registry.lookup(number)
        if cls is None:
            self.log(Severity.WARNING, f"mode change to {number} refused: {problem}")
            return CommandOutcome(Outcome.UNSUPPORTED, problem)
        if cls.requires_position and not self.nav.health.position:
            why = f"{cls.name} needs a position estimate: {self.nav.health.reason}"
            self.log(Severity.WARNING, f"mode change refused: {why}")
            return CommandOutcome(Outcome.TEMPORARILY_REJECTED, why)
        new = self._mode_instance(cls)
        refusal = new.enter()
        if refusal:
            why = f"{cls.name}: {refusal}"
            self.log(Severity.WARNING, f"mode change refused: {why}")
            return CommandOutcome(Outcome.DENIED, why)
        old = self.mode
        if old is not new:
            old.exit()
        self.mode = new
        self.log(Severity.INFO, f"mode {old.name} -> {new.name} ({reason})")
        if old is not new:
            self.sysid.mode_changed(new.mode_number)
        return CommandOutcome(Outcome.ACCEPTED)

    def _disarm(self, why: str) -> None:
        self.armed = False
        self.sysid.abort("disarmed", fade=False)
        self.pilot.reset()
        self.log(Severity.INFO, f"Disarmed ({why})")

    # ------------------------------------------------------ FlightInterface
    def status(self) -> VehicleStatus:
        nav = self.nav
        origin = nav.origin
        if origin is not None:
            lat, lon, alt = origin.to_geodetic(*nav.position_ned)
        else:
            lat = lon = alt = 0.0
        home_alt = self.home.alt_amsl if self.home is not None else alt
        p, v, h = nav.position_ned, nav.velocity_ned, self.home_ned
        frame = self.last_frame
        gps = frame.gps if frame is not None else None
        gps_ok = gps is not None and gps.usable
        target = self.mode.nav_target() if self.armed else None
        if target is not None and len(target) == 3:
            dn, de = target[0] - p[0], target[1] - p[1]
            wp_distance = math.hypot(dn, de)
            target_bearing = wrap_2pi(math.atan2(de, dn)) if wp_distance > 0.1 else wrap_2pi(nav.yaw)
            alt_error = p[2] - target[2]
        else:
            wp_distance, target_bearing, alt_error = 0.0, wrap_2pi(nav.yaw), 0.0
        present = sum(SENSOR_BITS[k] for k in ("gyro", "accel", "mag", "baro", "gps", "rate_control",
                                               "attitude", "yaw", "z_control", "xy_control",
                                               "motors", "ahrs", "battery", "prearm"))
        if self.vehicle_type == "plane":
            present |= SENSOR_BITS["airspeed"]
        healthy = present
        report = getattr(self.estimator, "report", None)
        if not nav.health.attitude or (report is not None and report.flags & 1024):
            healthy &= ~SENSOR_BITS["ahrs"]  # 1024: EKF_UNINITIALIZED
        if not gps_ok:
            healthy &= ~SENSOR_BITS["gps"]
        if frame is not None and not math.isfinite(frame.baro_alt):
            healthy &= ~SENSOR_BITS["baro"]
        if frame is not None and not all(math.isfinite(x) for x in frame.mag):
            healthy &= ~SENSOR_BITS["mag"]
        if self.vehicle_type == "plane" and (frame is None or not math.isfinite(frame.airspeed)):
            healthy &= ~SENSOR_BITS["airspeed"]
        if not self.armed and prearm_failure(self) is not None:
            healthy &= ~SENSOR_BITS["prearm"]
        present, enabled, healthy = self.failsafe.sensor_bits(present, present, healthy)
        if self.landed:
            landed_state = LANDED_STATE_TAKEOFF if (self.armed and getattr(self.mode, "taking_off", False)) \
                else LANDED_STATE_ON_GROUND
        else:
            landing = getattr(getattr(self.mode, "_land", None), "descending", False)
            landed_state = LANDED_STATE_LANDING if landing else LANDED_STATE_IN_AIR
        airspeed = nav.airspeed if math.isfinite(nav.airspeed) else nav.groundspeed
        return VehicleStatus(
            time_boot=self.time, vehicle_type=self.vehicle_type, mode_number=self.mode.mode_number,
            armed=self.armed, flying=not self.landed, guided_enabled=self.mode.guided,
            lat_deg=lat, lon_deg=lon, alt_amsl=alt, alt_rel=alt - home_alt,
            position_ned=(p[0] - h[0], p[1] - h[1], p[2] - h[2]), velocity_ned=v,
            roll=nav.roll, pitch=nav.pitch, yaw=nav.yaw, rates=nav.rates,
            airspeed=airspeed, groundspeed=nav.groundspeed, climb_rate=-v[2],
            heading=wrap_2pi(nav.yaw), throttle=self.pilot.throttle_fraction(),
            battery_voltage=self.battery.voltage if math.isfinite(self.battery.voltage) else 0.0,
            battery_current=self.battery.current if math.isfinite(self.battery.current) else 0.0,
            battery_remaining=self.battery.remaining,
            gps_fix_type=gps.fix_type if gps is not None else 0,
            gps_satellites=gps.satellites if gps is not None else 0,
            gps_hdop=gps.hdop if gps is not None else 99.99,
            gps_lat_deg=gps.lat_deg if gps_ok else 0.0, gps_lon_deg=gps.lon_deg if gps_ok else 0.0,
            gps_alt_amsl=gps.alt_amsl if gps_ok else 0.0,
            home_lat_deg=self.home.lat_deg if self.home else 0.0,
            home_lon_deg=self.home.lon_deg if self.home else 0.0,
            home_alt_amsl=self.home.alt_amsl if self.home else 0.0, home_set=self.home is not None,
            mission_current=self.executor.current, mission_count=self.executor.count,
            mission_finished=self.executor.finished, wp_distance=wp_distance,
            nav_bearing=wrap_2pi(self.pilot.nav_bearing(nav)), target_bearing=target_bearing,
            nav_roll=self.pilot.nav_roll, nav_pitch=self.pilot.nav_pitch, alt_error=alt_error,
            xtrack_error=self.pilot.crosstrack_error(),
            servo_pwm=self.output.pwm(), rc_pwm=(), sensors_present=present, sensors_enabled=enabled,
            sensors_healthy=healthy, failsafe=self.failsafe.active, landed_state=landed_state,
            load=max(0.0, min(1.0, self._load)),
            reached=self.executor.drain_reached(),
            ekf_flags=report.flags if report is not None else -1,
            ekf_ratios=(report.velocity_ratio, report.pos_horiz_ratio, report.pos_vert_ratio,
                        report.compass_ratio) if report is not None else (0.0, 0.0, 0.0, 0.0),
        )

    def gcs_heartbeat(self, t: float) -> None:
        """A ground-station HEARTBEAT arrived at flight time ``t`` (for the GCS failsafe)."""
        self.failsafe.gcs_heartbeat(t)

    def arm(self, force: bool = False) -> CommandOutcome:
        if self.armed:
            return CommandOutcome(Outcome.ACCEPTED, "already armed")
        if not force:
            problem = prearm_failure(self)
            if problem:
                self.log(Severity.CRITICAL, f"PreArm: {problem}")
                return CommandOutcome(Outcome.FAILED, f"PreArm: {problem}")
        if self.nav.origin is not None and self.nav.health.position and self.landed:
            self._set_home_here("home set at arming")
        self.armed = True
        self._landed_idle = 0.0
        self.pilot.reset()
        self.log(Severity.INFO, "Arming motors" + (" (forced)" if force else ""))
        return CommandOutcome(Outcome.ACCEPTED)

    def disarm(self, force: bool = False) -> CommandOutcome:
        if not self.armed:
            return CommandOutcome(Outcome.ACCEPTED, "already disarmed")
        if not self.landed and not force:
            return CommandOutcome(Outcome.DENIED, "vehicle is flying: land first (or force)")
        self._disarm("forced" if force and not self.landed else "command")
        return CommandOutcome(Outcome.ACCEPTED)

    def set_mode(self, mode_number: int) -> CommandOutcome:
        try:
            number = int(mode_number)
        except (TypeError, ValueError):
            return CommandOutcome(Outcome.DENIED, f"mode {mode_number!r} is not a number")
        if number == self.mode.mode_number:
            return CommandOutcome(Outcome.ACCEPTED, f"already in {self.mode.name}")
        return self._switch_mode(number, "GCS command")

    def takeoff(self, altitude: float) -> CommandOutcome:
        if not (math.isfinite(altitude) and 0.5 <= altitude <= 1000.0):
            return CommandOutcome(Outcome.DENIED, f"take-off altitude {altitude} outside 0.5..1000 m")
        if not self.armed:
            return CommandOutcome(Outcome.TEMPORARILY_REJECTED, "vehicle is not armed")
        return self.pilot.takeoff(self, altitude)

    def land(self) -> CommandOutcome:
        return self.pilot.land(self)

    def return_to_launch(self) -> CommandOutcome:
        return self._switch_mode(self.registry.rtl, "GCS RTL") if self.mode.mode_number != self.registry.rtl \
            else CommandOutcome(Outcome.ACCEPTED, "already in RTL")

    def mission_start(self, first: int = 0, last: int = -1) -> CommandOutcome:
        if not self.executor.has_nav:
            return CommandOutcome(Outcome.DENIED, "no mission loaded")
        if self.mode.mode_number == self.registry.auto and first <= 0 and not self.executor.finished:
            # ArduPilot: MISSION_START in AUTO with a mission running leaves it running
            # (clients such as MAVSDK send it after switching to AUTO themselves)
            return CommandOutcome(Outcome.ACCEPTED)
        self._mission_start_seq = first if first > 0 else 1
        if self.mode.mode_number == self.registry.auto:
            self.executor.start(self.mission_start_seq(), last)
            return CommandOutcome(Outcome.ACCEPTED)
        result = self._switch_mode(self.registry.auto, "mission start")
        if result.ok and last > 0:
            self.executor.last = min(last, self.executor.count - 1)
        self._mission_start_seq = None
        return result

    def set_mission(self, items: Sequence[MissionItem]) -> CommandOutcome:
        problem = validate_mission(items)
        if problem:
            return CommandOutcome(Outcome.DENIED, problem)
        running = self.executor.running
        seq = self.executor.current
        self.executor.set_items(items)
        self.log(Severity.INFO, f"mission of {len(items)} items received")
        if running and self.mode.mode_number == self.registry.auto and self.executor.has_nav:
            self.executor.start(min(max(seq, 1), len(items) - 1))
        return CommandOutcome(Outcome.ACCEPTED)

    def mission(self) -> Sequence[MissionItem]:
        return tuple(self.executor.items)

    def set_mission_current(self, seq: int) -> CommandOutcome:
        if not self.executor.set_current(int(seq)):
            return CommandOutcome(Outcome.DENIED, f"no mission item {seq}")
        return CommandOutcome(Outcome.ACCEPTED)

    def change_speed(self, speed: float) -> CommandOutcome:
        if not (math.isfinite(speed) and 0.0 < speed <= 100.0):
            return CommandOutcome(Outcome.DENIED, f"speed {speed} outside 0..100 m/s")
        problem = self.pilot.check_speed(self, speed)
        if problem:
            return CommandOutcome(Outcome.DENIED, problem)
        self.change_speed_silently(speed)
        return CommandOutcome(Outcome.ACCEPTED)

    def set_home(self, lat_deg: float | None, lon_deg: float | None,
                 alt_amsl: float | None) -> CommandOutcome:
        if lat_deg is None or lon_deg is None:
            if self.nav.origin is None or not self.nav.health.position:
                return CommandOutcome(Outcome.TEMPORARILY_REJECTED, "no position estimate yet")
            lat, lon, alt = self.nav.origin.to_geodetic(*self.nav.position_ned)
            if alt_amsl is not None:
                alt = alt_amsl
        else:
            lat, lon = lat_deg, lon_deg
            alt = alt_amsl if alt_amsl is not None else (self.home.alt_amsl if self.home else None)
            if alt is None:
                return CommandOutcome(Outcome.DENIED, "altitude needed for the first home")
        if not all(math.isfinite(x) for x in (lat, lon, alt)) or not -90 < lat < 90 or not -180 <= lon <= 180:
            return CommandOutcome(Outcome.DENIED, "home position invalid")
        if self.nav.origin is not None:
            n, e, _ = self.nav.origin.to_ned(lat, lon, alt)
            if math.hypot(n, e) > 50_000.0:
                return CommandOutcome(Outcome.DENIED, "home more than 50 km away")
        self._set_home(lat, lon, alt)
        self.log(Severity.INFO, "home position set")
        return CommandOutcome(Outcome.ACCEPTED)

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl: float | None,
                   speed: float | None) -> CommandOutcome:
        origin = self.nav.origin
        if origin is None or not self.nav.health.position:
            return CommandOutcome(Outcome.TEMPORARILY_REJECTED, "no position estimate yet")
        if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)) or not -90 < lat_deg < 90:
            return CommandOutcome(Outcome.DENIED, "target position invalid")
        n, e, _ = origin.to_ned(lat_deg, lon_deg, origin.alt_amsl)
        down = self.nav.position_ned[2] if alt_amsl is None else origin.alt_amsl - alt_amsl
        if math.hypot(n - self.nav.position_ned[0], e - self.nav.position_ned[1]) > 50_000.0:
            return CommandOutcome(Outcome.DENIED, "target more than 50 km away")
        if self.mode.mode_number != self.registry.guided:
            result = self._switch_mode(self.registry.guided, "reposition")
            if not result.ok:
                return result
        problem = self.mode.set_position((n, e, down), speed=speed)
        if problem:
            return CommandOutcome(Outcome.DENIED, problem)
        return CommandOutcome(Outcome.ACCEPTED)

    def set_position_target(self, north: float | None, east: float | None, down: float | None,
                            vn: float | None, ve: float | None, vd: float | None,
                            yaw: float | None) -> CommandOutcome:
        if self.mode.mode_number != self.registry.guided:
            return CommandOutcome(Outcome.TEMPORARILY_REJECTED, f"not in GUIDED (in {self.mode.name})")
        values = [x for x in (north, east, down, vn, ve, vd, yaw) if x is not None]
        if not all(math.isfinite(x) for x in values):
            return CommandOutcome(Outcome.DENIED, "target not finite")
        p = self.nav.position_ned
        h = self.home_ned
        if north is not None or east is not None or down is not None:
            target = (h[0] + north if north is not None else p[0],
                      h[1] + east if east is not None else p[1],
                      h[2] + down if down is not None else p[2])
            problem = self.mode.set_position(target, yaw=wrap_pi(yaw) if yaw is not None else None)
        elif vn is not None or ve is not None or vd is not None:
            problem = self.mode.set_velocity((vn or 0.0, ve or 0.0, vd or 0.0),
                                             yaw=wrap_pi(yaw) if yaw is not None else None)
        else:
            return CommandOutcome(Outcome.DENIED, "no target given")
        if problem:
            return CommandOutcome(Outcome.DENIED, problem)
        return CommandOutcome(Outcome.ACCEPTED)

    def aux_function(self, function: int, position: int) -> CommandOutcome:
        """ArduPilot aux function ``function`` to switch ``position`` (0 low, 1 middle, 2 high).

        Only 184 (SystemID) is implemented: high starts the ``SID_*`` excitation
        (helicopter: by entering SYSTEMID; plane: in the current mode, which must be
        flying and not taking off), low stops it with a fade-out, middle does nothing.
        """
        if int(function) != AUX_SYSTEMID:
            return CommandOutcome(Outcome.UNSUPPORTED, f"aux function {function} not supported "
                                                       f"(only {AUX_SYSTEMID} SystemID)")
        if position == 0:
            if not self.sysid.active:
                return CommandOutcome(Outcome.ACCEPTED, "SystemID not running")
            self.sysid.abort("stopped by aux switch", fade=True)
            return CommandOutcome(Outcome.ACCEPTED)
        if position == 1:
            return CommandOutcome(Outcome.ACCEPTED)
        if self.sysid.active:
            return CommandOutcome(Outcome.ACCEPTED, "SystemID already running")
        if self.vehicle_type == "heli":
            return self._switch_mode(25, "aux SystemID")
        if not self.armed:
            return CommandOutcome(Outcome.TEMPORARILY_REJECTED, "SystemID: must be armed")
        if self.landed or getattr(self.mode, "taking_off", False):
            return CommandOutcome(Outcome.TEMPORARILY_REJECTED, "SystemID: must be flying (not landed "
                                                                "or taking off)")
        problem = self.sysid.check()
        if problem is None and int(self.params.get("SID_AXIS")) == 23 \
                and self.mode.mode_number not in _TECS_MODES:
            names = ", ".join(self.registry.modes[n].name for n in sorted(_TECS_MODES))
            problem = f"SID_AXIS 23 (altitude reference) needs a mode that flies TECS: {names}"
        axis = int(self.params.get("SID_AXIS"))
        if problem is None and axis in _ATTITUDE_AXES and self.mode.mode_number == 0:
            problem = f"SID_AXIS {axis} (angle or rate input) needs the attitude loops: MANUAL flies none"
        if problem:
            self.log(Severity.WARNING, f"SystemID refused: {problem}")
            return CommandOutcome(Outcome.DENIED, f"SystemID: {problem}")
        return self.sysid.start()
