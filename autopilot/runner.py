"""The vehicle runner: the one place where the simulator and the flight code meet.

Per control period (10 ms at the default rates) the runner samples the
simulated sensors from the true state into a :class:`~autopilot.hal.SensorFrame`,
lets the :class:`~autopilot.flight.FlightController` compute its
:class:`~autopilot.hal.ActuatorCommand`, maps it onto the airframe's inputs and
advances the physics by four 2.5 ms RK4 steps with the wind. Between periods
it polls the MAVLink endpoint (telemetry, commands, parameters), which reads
the runner's simulated clock.

Scheduling:

* real time (``speedup=1``) and ``speedup=X``: simulated time is held to X
  times wall-clock time by sleeping between periods (never busy-waiting);
* ``lockstep``: as fast as the host allows; every clock is simulated time.

A simple battery model (state-of-charge dependent open-circuit voltage, sag
with current through an internal resistance, current from rotor or propeller
load) feeds the battery readings. Ground contact is the simulator's.

Example
-------
>>> runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True))  # doctest: +SKIP
>>> runner.run_for(5.0)                                                    # doctest: +SKIP
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from autopilot.flight import FlightController, flight_param_groups
from autopilot.flight.estimator import TruthEstimator, make_estimator
from autopilot.flight.terrain_data import TerrainData
from autopilot.hal import ActuatorCommand, GpsReading, SensorFrame, TruthSample
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group
from autopilot.traffic import TrafficFeed, TrafficTable
from sim.airframe import get_airframe
from sim.errors import SimConfigError
from sim.geodesy import GeodeticPoint
from sim.rigid_body import PD, PE, PN, QW, QZ, U, W, air_velocity_body
from sim.rotations import quat_to_dcm
from sim.sensors import Baro, BaroConfig, Gps, GpsConfig, Imu, ImuConfig, Mag, MagConfig
from sim.terrain import Terrain
from sim.vehicle import Batch, Vehicle
from sim.wind import DrydenConfig, GustConfig, SteadyWindConfig, WindConfig, WindField

__all__ = [
    "RunnerConfig", "Runner", "BatteryModel", "parse_wind", "parse_home", "DEFAULT_HOME",
    "EndpointFactory", "BatchPhysics", "SimulatedLoop",
]

DEFAULT_HOME = (47.397742, 8.545594, 488.0)  # lat_deg, lon_deg, alt AMSL (PX4's SITL field)
HELI_TURBULENCE_AIRSPEED = 5.0   # m/s: frozen-turbulence speed floor for a hovering vehicle
PLANE_CRUISE = 25.0              # m/s, trim speed of the airborne start
PLANE_START_ALTITUDE = 100.0     # m above home for the airborne start
AIRSPEED_NOISE = 0.2             # m/s, 1σ of the simulated pitot

# RunnerConfig.estimator → AHRS_EKF_TYPE ("param" reads the parameter, "truth" is the test option).
ESTIMATOR_CHOICES = {"param": None, "complementary": 0, "ekf": 2, "hinf": 10, "truth": None}

# Simulator parameters (SITL's SIM_*): the runner's, never the flight code's.
SIM_PARAMS = (
    param_group(
        "SIM_",
        ParamSpec("GPS_DISABLE", 0, "", type=ParamType.INT8, values={0: "GPS on", 1: "GPS cut"},
                  description="Simulator: cut the GPS signal (receiver reports no fix)"),
    ),
)

EndpointFactory = Callable[[FlightController, ParamStore, Callable[[], float]], Any]


@dataclass(frozen=True)
class BatteryModel:
    """A lithium-polymer pack.

    Attributes
    ----------
    cells : int
    capacity_mah : float
    cell_full, cell_empty : float
        Open-circuit cell voltage at full and empty charge (V), linear in between.
    resistance : float
        Pack internal resistance (Ω).
    idle_current : float
        Avionics and idle draw (A).
    max_current : float
        Current at full collective or throttle (A).
    """

    cells: int = 12
    capacity_mah: float = 10000.0
    cell_full: float = 4.2
    cell_empty: float = 3.5
    resistance: float = 0.02
    idle_current: float = 1.0
    max_current: float = 120.0

    def voltage(self, consumed_mah: float, current: float) -> float:
        """Terminal voltage after ``consumed_mah`` drawing ``current`` amps."""
        soc = min(1.0, max(0.0, 1.0 - consumed_mah / self.capacity_mah))
        return self.cells * (self.cell_empty + (self.cell_full - self.cell_empty) * soc) - self.resistance * current

    def current(self, load: float) -> float:
        """Current for a load fraction 0..1 (power grows as load^1.5, like rotor power)."""
        load = min(1.0, max(0.0, load))
        return self.idle_current + self.max_current * load ** 1.5


@dataclass(frozen=True)
class RunnerConfig:
    """Everything needed to build and run one simulated vehicle.

    Attributes
    ----------
    frame : ``"heli"`` or ``"plane"``
    sysid : int
        MAVLink system id.
    links : tuple of str
        MAVLink connection strings; empty for no MAVLink (offline tests).
    home : (lat_deg, lon_deg, alt_amsl)
    speedup : float
        Simulated seconds per wall second (1 = real time); ignored in lockstep.
    lockstep : bool
        Run as fast as possible on the simulated clock.
    params_path : str or None
        ``.param`` file loaded at start and written on every accepted change.
    seed : int
        Seeds the sensors and the turbulence.
    wind : str
        Wind specification (see :func:`parse_wind`); ``""`` for calm air.
    estimator : ``"param"``, ``"complementary"``, ``"ekf"``, ``"hinf"`` or ``"truth"``
        ``"param"`` (default): the one ``AHRS_EKF_TYPE`` selects (0 complementary,
        2 EKF, 10 H∞); the names force one; ``"truth"`` (truth pass-through) is a
        test option only.
    airborne : bool
        Plane only: start in trimmed level flight at 25 m/s, 100 m above home.
    heading : float
        Initial heading (rad).
    physics_rate, control_rate : float
        Hz; the physics rate must be a whole multiple of the control rate.
    mavlink_rate : float
        Hz at which the endpoint is polled.
    position_rate : float or None
        Default GLOBAL_POSITION_INT rate (Hz) when no ground station asked (None:
        the endpoint's default); a swarm streams 10 Hz.
    log_dir : str or None
        Directory of the on-board DataFlash logs (one per arming, served over the
        MAVLink log protocol); ``None`` logs nothing.
    signing_key : str or None
        MAVLink 2 signing key file (see :mod:`autopilot.mavlink.signing`): used when it
        exists, written by SETUP_SIGNING, so signing survives a restart.
    imu_config, gps_config, baro_config, mag_config : sensor configs or None
        Error models of the simulated sensors (``sim.sensors``: coloured noise,
        vibration, GPS steps and outages, compass disturbances); ``None`` for the
        defaults. The runner still sets the IMU rate (control rate), the GPS home
        and the baro origin altitude.
    terrain : int or None
        Seed of the simulated terrain (``sim.terrain.Terrain`` with its default config,
        centred on home; heights up from home's level). The flight code gets it as an
        on-board terrain database resampled at ``TERRAIN_SPACING`` (see
        :mod:`autopilot.flight.terrain_data`). The ground stays flat for contact: the
        terrain is what terrain-frame missions fly over and what clearance is measured
        against. ``None``: no terrain.
    """

    frame: str = "heli"
    sysid: int = 1
    links: tuple[str, ...] = ("udpout:127.0.0.1:14550",)
    home: tuple[float, float, float] = DEFAULT_HOME
    speedup: float = 1.0
    lockstep: bool = False
    params_path: str | None = None
    seed: int = 0
    wind: str = ""
    estimator: str = "param"
    airborne: bool = False
    heading: float = 0.0
    physics_rate: float = 400.0
    control_rate: float = 100.0
    mavlink_rate: float = 50.0
    position_rate: float | None = None
    battery: BatteryModel = field(default_factory=BatteryModel)
    log_dir: str | None = None
    signing_key: str | None = None
    imu_config: ImuConfig | None = None
    gps_config: GpsConfig | None = None
    baro_config: BaroConfig | None = None
    mag_config: MagConfig | None = None
    terrain: int | None = None

    def __post_init__(self):
        if self.frame not in ("heli", "plane"):
            raise SimConfigError("frame", f"unknown frame {self.frame!r}; choose heli or plane")
        if not 1 <= int(self.sysid) <= 255:
            raise SimConfigError("sysid", f"must be 1..255, got {self.sysid}")
        if not (math.isfinite(self.speedup) and 0.01 <= self.speedup <= 1000.0):
            raise SimConfigError("speedup", f"must be 0.01..1000, got {self.speedup}")
        if self.estimator not in ESTIMATOR_CHOICES:
            raise SimConfigError("estimator", f"must be one of {', '.join(ESTIMATOR_CHOICES)}, "
                                              f"got {self.estimator!r}")
        ratio = self.physics_rate / self.control_rate
        if self.control_rate <= 0 or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise SimConfigError("physics_rate", "must be a whole multiple of control_rate")
        parse_home(self.home)
        if self.position_rate is not None and not (math.isfinite(self.position_rate)
                                                   and 0.0 < self.position_rate <= 50.0):
            raise SimConfigError("position_rate", f"must be in (0, 50] Hz, got {self.position_rate}")
        if self.terrain is not None and (isinstance(self.terrain, bool) or not isinstance(self.terrain, int)
                                         or self.terrain < 0):
            raise SimConfigError("terrain", f"must be a terrain seed >= 0, got {self.terrain!r}")


def parse_home(home) -> tuple[float, float, float]:
    """Validate ``(lat_deg, lon_deg, alt_amsl)`` (or the text ``"LAT,LON,ALT"``)."""
    if isinstance(home, str):
        parts = home.split(",")
        if len(parts) != 3:
            raise SimConfigError("home", f"expected LAT,LON,ALT, got {home!r}")
        try:
            home = tuple(float(p) for p in parts)
        except ValueError:
            raise SimConfigError("home", f"expected three numbers, got {home!r}") from None
    lat, lon, alt = (float(v) for v in home)
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise SimConfigError("home", "values must be finite")
    if not -89.0 <= lat <= 89.0:
        raise SimConfigError("home", f"latitude {lat:g} outside -89..89")
    if not -180.0 <= lon <= 180.0:
        raise SimConfigError("home", f"longitude {lon:g} outside -180..180")
    if not -500.0 <= alt <= 9000.0:
        raise SimConfigError("home", f"altitude {alt:g} outside -500..9000 m")
    return lat, lon, alt


def parse_wind(spec: str, frame: str = "heli", altitude: float = 10.0) -> WindConfig:
    """Wind from text: parts joined by ``+``.

    ``steady:SPEED,FROM_DEG[,DOWN]``
        Steady wind (m/s) blowing from FROM_DEG (clockwise from north).
    ``dryden:PRESET[,ALTITUDE]``
        Dryden turbulence; PRESET is ``light``, ``moderate``, ``severe`` (MIL-F-8785C
        low altitude at ALTITUDE m, default ``altitude``) or ``beard_mclain_light`` /
        ``beard_mclain_moderate``.
    ``gust:AMPLITUDE,LENGTH,START[,AXIS]``
        A 1 − cosine gust (m/s, m, s) on AXIS (north, east, down, u, v, w; default w).

    Raises
    ------
    SimConfigError
        naming the malformed part.
    """
    steady = SteadyWindConfig()
    gusts: list[GustConfig] = []
    turbulence = None
    airspeed = HELI_TURBULENCE_AIRSPEED if frame == "heli" else PLANE_CRUISE
    for part in (p.strip() for p in spec.split("+") if p.strip()):
        kind, _, args = part.partition(":")
        values = [a.strip() for a in args.split(",")] if args else []
        kind = kind.strip().lower()
        try:
            if kind == "steady":
                if len(values) not in (2, 3):
                    raise SimConfigError("wind", f"{part!r}: expected steady:SPEED,FROM_DEG[,DOWN]")
                nums = [float(v) for v in values]
                steady = SteadyWindConfig(speed=nums[0], direction_from=math.radians(nums[1]),
                                          down=nums[2] if len(nums) == 3 else 0.0)
            elif kind == "dryden":
                if len(values) not in (1, 2) or not values[0]:
                    raise SimConfigError("wind", f"{part!r}: expected dryden:PRESET[,ALTITUDE]")
                alt = float(values[1]) if len(values) == 2 else altitude
                turbulence = DrydenConfig.from_preset(values[0], airspeed=airspeed, altitude=alt)
            elif kind == "gust":
                if len(values) not in (3, 4):
                    raise SimConfigError("wind", f"{part!r}: expected gust:AMPLITUDE,LENGTH,START[,AXIS]")
                amp, length, start = (float(v) for v in values[:3])
                axis = values[3] if len(values) == 4 else "w"
                gusts.append(GustConfig(amplitude=amp, length=length, start_time=start, axis=axis,
                                        speed=airspeed))
            else:
                raise SimConfigError("wind", f"{part!r}: unknown kind {kind!r}; use steady, dryden or gust")
        except SimConfigError as exc:
            if exc.field == "wind":
                raise
            raise SimConfigError("wind", f"{part!r}: {exc}") from None
        except ValueError:
            raise SimConfigError("wind", f"{part!r}: values must be numbers") from None
    return WindConfig(steady=steady, gusts=tuple(gusts), turbulence=turbulence)


class SimulatedLoop:
    """Run-for, run-until and the paced main loop of anything stepped by control periods.

    The host class provides ``step(periods)``, ``time`` (simulated s), ``dt_control``,
    ``_stopping`` and ``config.lockstep`` / ``config.speedup``: one vehicle
    (:class:`Runner`) or a swarm of them (:class:`autopilot.swarm.Swarm`).

    Attributes
    ----------
    behind : int
        Times :meth:`run` fell more than 1 s behind its schedule and re-anchored.
    """

    behind = 0

    def run_for(self, seconds: float) -> None:
        """Advance ``seconds`` of simulated time as fast as possible."""
        self.step(max(0, int(round(seconds / self.dt_control))))

    def run_until(self, predicate: Callable[[Any], bool], timeout: float,
                  check_every: float = 0.1) -> bool:
        """Step until ``predicate(self)`` holds (True) or ``timeout`` simulated s pass (False)."""
        end = self.time + timeout
        n = max(1, int(round(check_every / self.dt_control)))
        while self.time < end - 1e-9:
            self.step(n)
            if predicate(self):
                return True
        return predicate(self)

    def run(self, duration: float | None = None, should_stop: Callable[[], bool] | None = None,
            sleep: Callable[[float], None] = _time.sleep,
            wall_clock: Callable[[], float] = _time.monotonic) -> None:
        """The main loop, paced by the configured scheduling, until stopped.

        Parameters
        ----------
        duration : float, optional
            Simulated seconds to run (default: until stopped).
        should_stop : callable() -> bool, optional
            Polled every period (signal handlers set it).
        """
        end = math.inf if duration is None else self.time + duration
        wall0, sim0 = wall_clock(), self.time
        rate = None if self.config.lockstep else self.config.speedup
        while self.time < end - 1e-9 and not self._stopping:
            if should_stop is not None and should_stop():
                break
            self.step()
            if rate is not None:
                ahead = (self.time - sim0) / rate - (wall_clock() - wall0)
                if ahead > 0.0:
                    sleep(ahead)
                elif ahead < -1.0:
                    # Far behind (host too slow): re-anchor rather than sprint to catch up.
                    self.behind += 1
                    wall0, sim0 = wall_clock(), self.time

    def stop(self) -> None:
        """Ask :meth:`run` to return after the current period."""
        self._stopping = True


class Runner(SimulatedLoop):
    """One simulated vehicle with its flight code (and MAVLink endpoint).

    Parameters
    ----------
    config : RunnerConfig
    endpoint_factory : callable(flight, params, clock) -> endpoint, optional
        Builds the MAVLink endpoint (anything with ``poll(now)`` and ``close()``);
        the default builds :class:`autopilot.mavlink.MavlinkEndpoint` on
        ``config.links`` (connection strings or opened links) when there are any.
    traffic : TrafficTable, optional
        Other vehicles' reported positions, shared by a swarm in one process (each
        vehicle's own GLOBAL_POSITION_INT is recorded there too, so the others hear it
        without a ground station); with one, the endpoint is built even without links.

    Attributes
    ----------
    flight : FlightController
    params : ParamStore
    vehicle : sim.vehicle.Vehicle
    time : float
        Simulated seconds since start.
    """

    def __init__(self, config: RunnerConfig | None = None, endpoint_factory: EndpointFactory | None = None,
                 traffic: TrafficTable | None = None):
        self.config = config = RunnerConfig() if config is None else config
        self.airframe = get_airframe(config.frame)
        self.dt_physics = 1.0 / config.physics_rate
        self.dt_control = 1.0 / config.control_rate
        self.substeps = int(round(config.physics_rate / config.control_rate))
        self.time = 0.0
        self._ticks = 0
        self._stopping = False

        lat, lon, alt = parse_home(config.home)
        self.home = GeodeticPoint(lat=math.radians(lat), lon=math.radians(lon), alt=alt)
        seeds = np.random.SeedSequence(config.seed).spawn(6)
        self.imu = Imu(replace(config.imu_config or ImuConfig(), rate=config.control_rate), seed=seeds[0])
        self.gps = Gps(replace(config.gps_config or GpsConfig(), home=self.home), seed=seeds[1])
        self.baro = Baro(replace(config.baro_config or BaroConfig(), origin_altitude=alt), seed=seeds[2])
        self.mag = Mag(config.mag_config or MagConfig(), seed=seeds[3])
        self._airspeed_rng = np.random.default_rng(seeds[4])
        start_alt = PLANE_START_ALTITUDE if config.frame == "plane" else 0.0
        self.wind = WindField(parse_wind(config.wind, config.frame, altitude=max(10.0, start_alt)),
                              dt=self.dt_physics, seed=seeds[5])

        self.vehicle = Vehicle(self.airframe, state=self._initial_state(), dt=self.dt_physics)
        self._u = self._neutral_input()
        self._wind_now = np.array(self.wind.value, dtype=float)
        self._winds = np.zeros((self.substeps, 6))
        self._work = np.empty((5, self.airframe.n_states))

        self.params = ParamStore(flight_param_groups(config.frame) + list(SIM_PARAMS))
        self.params.subscribe(self._sim_param_changed)
        # The magnetic model's declination, as ArduPilot's COMPASS_AUTODEC would find it.
        self.params.set("COMPASS_DEC", self.mag.config.declination, persist=False)
        if config.params_path is not None:
            path = Path(config.params_path)
            self.params.path = path
            if path.exists():
                self.warnings = self.params.load_file(path, persist=False)
            else:
                self.warnings = []
        else:
            self.warnings = []
        if config.frame == "plane" and config.airborne and "INITIAL_MODE" not in self._file_values():
            # An airborne start needs stabilisation from the first step.
            self.params.set("INITIAL_MODE", 5, persist=False)
        self.messages: list[tuple[float, int, str]] = []
        self.endpoint = None
        if config.estimator == "truth":
            estimator = TruthEstimator()
        else:
            kind = None if config.estimator == "param" else ESTIMATOR_CHOICES[config.estimator]
            estimator = make_estimator(self.params, rate=config.control_rate, kind=kind)
        self.gps.enabled = not self.params.get("SIM_GPS_DISABLE")
        self.flight = FlightController(config.frame, self.params, estimator, on_message=self._message)
        if config.frame == "plane" and config.airborne:
            # Launched from home earlier: home is the configured point on the ground.
            self.flight.set_home(lat, lon, alt)
            self.flight.land_detector.force(False, self.flight.nav)
            self.flight._was_landed = False
        self.terrain = None
        if config.terrain is not None:
            self.terrain = Terrain(seed=config.terrain)
            self._load_terrain()
            self.params.subscribe(self._terrain_param_changed)
        self._consumed_mah = 0.0
        self._current = config.battery.idle_current
        self._last_gps_time = -math.inf
        self._gps_reading = GpsReading()
        self.logger = None
        if config.log_dir is not None:
            from autopilot.onboard_log import LogStore, OnboardLogger

            self.logger = OnboardLogger(LogStore(config.log_dir), self.flight)
        self.endpoint = None
        shared = traffic is not None
        self.traffic = TrafficTable() if traffic is None else traffic
        self.flight.traffic = TrafficFeed(self.traffic, config.sysid)
        if endpoint_factory is not None:
            self.endpoint = endpoint_factory(self.flight, self.params, self.clock)
        elif config.links or shared:
            from autopilot.mavlink import MavlinkEndpoint
            from autopilot.mavlink.telemetry_server import GLOBAL_POSITION_INT

            logs = {} if self.logger is None else dict(log_store=self.logger.store,
                                                       log_flush=self.logger.flush,
                                                       log_busy=lambda: self.logger.logging)
            rates = None if config.position_rate is None else {GLOBAL_POSITION_INT: config.position_rate}
            self.endpoint = MavlinkEndpoint(self.flight, self.params, config.sysid, list(config.links),
                                            self.clock, signing_key_path=config.signing_key,
                                            traffic=self.traffic, publish_position=shared,
                                            default_rates=rates, **logs)
        self._mavlink_every = max(1, int(round(config.control_rate / config.mavlink_rate)))

    # ------------------------------------------------------------ building
    def _initial_state(self) -> np.ndarray:
        cfg = self.config
        params = self.airframe.default_params()
        if cfg.frame == "heli":
            return self.airframe.initial_state(params, yaw=cfg.heading)
        from sim.fixedwing import ground_state, initial_state

        if cfg.airborne:
            return initial_state(params, airspeed=PLANE_CRUISE, altitude=PLANE_START_ALTITUDE,
                                 heading=cfg.heading)
        return ground_state(params, heading=cfg.heading)

    def _file_values(self) -> dict[str, float]:
        """Parameters the user's file sets (empty without one)."""
        path = self.config.params_path
        if path is None or not Path(path).exists():
            return {}
        from autopilot.params.store import parse_param_text

        return parse_param_text(Path(path).read_text(), str(path))[0]

    def _neutral_input(self) -> np.ndarray:
        if self.config.frame == "plane" and self.config.airborne:
            from sim.fixedwing import trim_level

            return np.array(trim_level(airspeed=PLANE_CRUISE, altitude=PLANE_START_ALTITUDE,
                                       heading=self.config.heading).command, dtype=float)
        return np.zeros(self.airframe.n_inputs)

    def _message(self, severity: int, text: str) -> None:
        self.messages.append((self.time, severity, text))
        if getattr(self, "logger", None) is not None:
            self.logger.message(severity, text)
        if self.endpoint is not None and hasattr(self.endpoint, "statustext"):
            self.endpoint.statustext(severity, text)

    def _sim_param_changed(self, name: str, value: float) -> None:
        if name == "SIM_GPS_DISABLE" and hasattr(self, "gps"):
            self.gps.enabled = not value

    def _load_terrain(self) -> None:
        """Hand the flight code its terrain database: the terrain resampled at ``TERRAIN_SPACING``."""
        if self.terrain is None or self.config.frame != "plane":
            return
        half = self.terrain.config.half_extent
        spacing = self.params.get("TERRAIN_SPACING")
        axis = np.arange(-half, half + 1e-9, spacing)
        nn, ee = np.meshgrid(axis, axis, indexing="ij")
        home = (math.degrees(self.home.lat), math.degrees(self.home.lon), self.home.alt)
        self.flight.terrain = TerrainData(home, axis, axis, self.home.alt + self.terrain.height(nn, ee))

    def _terrain_param_changed(self, name: str, value: float) -> None:
        if name == "TERRAIN_SPACING":
            self._load_terrain()

    @property
    def true_height_above_terrain(self) -> float:
        """True height (m) above the simulated terrain directly below (NaN without terrain)."""
        if self.terrain is None:
            return math.nan
        x = self.vehicle.state
        return float(-x[PD] - self.terrain.height(x[PN], x[PE]))

    @property
    def gps_enabled(self) -> bool:
        """Whether the simulated receiver has signal (``SIM_GPS_DISABLE`` = 0)."""
        return self.gps.enabled

    def set_gps_enabled(self, enabled: bool) -> None:
        """Cut (``False``) or restore the GPS signal, as SITL's ``SIM_GPS_DISABLE``.

        Fixes already in the receiver's latency buffer are still delivered; then
        the receiver reports NO_FIX until the signal returns.
        """
        self.params.set("SIM_GPS_DISABLE", 0 if enabled else 1, persist=False)

    # --------------------------------------------------------------- clock
    def clock(self) -> float:
        """Simulated seconds (every MAVLink rate and timeout runs on it)."""
        return self.time

    # ------------------------------------------------------------- sensing
    def sense(self) -> SensorFrame:
        """Sample every sensor from the true state into a SensorFrame."""
        x = self.vehicle.state
        t = self.time
        xdot = self.airframe.derivative(x, self._u, self.vehicle.packed, self._wind_now)
        imu = self.imu.read(t, x, xdot)
        fix = self.gps.read(t, x)
        if fix is not None and fix.time != self._last_gps_time:
            self._last_gps_time = fix.time
            self._gps_reading = GpsReading(
                time=fix.time, lat_deg=math.degrees(fix.lat), lon_deg=math.degrees(fix.lon),
                alt_amsl=fix.alt, vel_ned=fix.vel_ned, fix_type=fix.fix_type,
                satellites=fix.satellites, hdop=fix.hdop, valid=fix.fix_type >= 2)
        baro = self.baro.read(t, x)
        mag = self.mag.read(t, x)
        airspeed = math.nan
        if self.config.frame == "plane":
            air = air_velocity_body(x, self._wind_now)
            airspeed = max(0.0, float(math.sqrt(air[0] ** 2 + air[1] ** 2 + air[2] ** 2))
                           + AIRSPEED_NOISE * float(self._airspeed_rng.standard_normal()))
        voltage = self.config.battery.voltage(self._consumed_mah, self._current)
        truth = self._truth() if self.config.estimator == "truth" else None
        return SensorFrame(time=t, gyro=imu.gyro, accel=imu.accel, gps=self._gps_reading,
                           baro_alt=baro.altitude, mag=mag.field, airspeed=airspeed,
                           battery_voltage=voltage, battery_current=self._current, truth=truth)

    def _truth(self) -> TruthSample:
        x = self.vehicle.state
        rot = quat_to_dcm(x[QW:QZ + 1])
        vel = rot @ x[U:W + 1]
        h = self.home
        return TruthSample(position_ned=(float(x[PN]), float(x[PE]), float(x[PD])),
                           velocity_ned=tuple(float(v) for v in vel),
                           quaternion=tuple(float(q) for q in x[QW:QZ + 1]),
                           rates=tuple(float(r) for r in x[10:13]),
                           origin=(math.degrees(h.lat), math.degrees(h.lon), h.alt))

    # ------------------------------------------------------------ actuating
    def actuate(self, command: ActuatorCommand) -> np.ndarray:
        """Map normalised channels onto the airframe's inputs (and the battery load)."""
        ch = command.channels
        lim = self.airframe.input_limits
        if self.config.frame == "heli":
            lateral, longitudinal, collective, pedal = ch
            raw = (lateral, longitudinal, collective, pedal)
            load = max(0.0, (collective + 0.05) / 1.05) if command.armed else 0.0
        else:
            aileron, elevator, throttle, rudder = ch
            throttle = throttle if command.armed else 0.0
            # Beard & McLain signs: +δe pitches nose down, +δr yaws nose left.
            raw = (-elevator * lim[0][1], aileron * lim[1][1], -rudder * lim[2][1], throttle)
            load = throttle
        # Plain floats, one array at the end: this runs every period of every vehicle.
        u = np.array([min(hi, max(lo, float(v) if math.isfinite(v) else 0.0))
                      for v, (lo, hi) in zip(raw, lim)])
        self._current = self.config.battery.current(load)
        return u

    # ----------------------------------------------------------------- loop
    def step(self, periods: int = 1) -> None:
        """Advance ``periods`` control periods (flight code once, physics ``substeps`` times)."""
        for _ in range(periods):
            self.control()
            vehicle = self.vehicle
            winds = self._winds
            for k in range(self.substeps):
                winds[k] = self.wind.update(self.dt_physics, vehicle.state)
            self._wind_now = winds[-1].copy()
            # one compiled call per period: dispatching per physics step costs more
            self.airframe.advance(vehicle.state, self._u, vehicle.packed, winds, self.dt_physics,
                                  self._work)
            self.finish_period()

    def control(self) -> None:
        """A period's flight-code half: sense, fly, actuate (the input held over the physics)."""
        frame = self.sense()
        command = self.flight.update(frame, self.dt_control)
        if self.logger is not None:
            self.logger.update()
        self._u = self.actuate(command)

    def finish_period(self) -> None:
        """After a period's physics: battery, clock, and the MAVLink poll when it is due."""
        self.vehicle.time += self.substeps * self.dt_physics
        self._consumed_mah += self._current * self.dt_control / 3.6
        self._ticks += 1
        self.time = self._ticks * self.dt_control
        if self.endpoint is not None and self._ticks % self._mavlink_every == 0:
            self.endpoint.poll(self.time)

    def close(self) -> None:
        """Close the MAVLink endpoint and the open log (idempotent)."""
        if self.endpoint is not None:
            self.endpoint.close()
            self.endpoint = None
        if self.logger is not None:
            self.logger.close()

    # ------------------------------------------------------------- truth
    @property
    def true_position_ned(self) -> tuple[float, float, float]:
        """True NED position about home (m)."""
        x = self.vehicle.state
        return float(x[PN]), float(x[PE]), float(x[PD])

    @property
    def true_velocity_ned(self) -> tuple[float, float, float]:
        x = self.vehicle.state
        vel = quat_to_dcm(x[QW:QZ + 1]) @ x[U:W + 1]
        return float(vel[0]), float(vel[1]), float(vel[2])

    @property
    def true_quaternion(self) -> tuple[float, float, float, float]:
        x = self.vehicle.state
        return tuple(float(q) for q in x[QW:QZ + 1])


class BatchPhysics:
    """The physics of several runners of one airframe stepped as one :class:`sim.vehicle.Batch`.

    For a swarm in one process: each runner's vehicle state becomes a row (a view)
    of the batch, so its sensors and truth read the batch, and one compiled call
    per physics step advances every vehicle (on every core from
    ``sim.vehicle.PARALLEL_MIN`` vehicles). The wind is one field with a row per
    vehicle (independent turbulence, seeded by ``seed``), updated once per step
    for all. The flight code still runs per runner (:meth:`Runner.control`), and
    :meth:`Runner.finish_period` then advances each runner's clock.

    Raises
    ------
    SimConfigError
        when the runners differ in airframe, rates or wind.
    """

    def __init__(self, runners, seed: int = 0, parallel: bool | None = None):
        self.runners = list(runners)
        if not self.runners:
            raise SimConfigError("runners", "need at least one runner")
        first = self.runners[0]
        for r in self.runners[1:]:
            same = (r.config.frame, r.config.physics_rate, r.config.control_rate, r.config.wind)
            if same != (first.config.frame, first.config.physics_rate, first.config.control_rate,
                        first.config.wind):
                raise SimConfigError("runners", "a batch needs one frame, one set of rates and one wind")
        self.substeps = first.substeps
        self.dt = first.dt_physics
        n = len(self.runners)
        self.batch = Batch(first.airframe, n, params=[r.vehicle.params for r in self.runners],
                           states=np.stack([r.vehicle.state for r in self.runners]), dt=self.dt,
                           parallel=parallel)
        for i, r in enumerate(self.runners):
            r.vehicle.state = self.batch.states[i]
        start_alt = PLANE_START_ALTITUDE if first.config.frame == "plane" else 0.0
        self.wind = WindField(parse_wind(first.config.wind, first.config.frame, altitude=max(10.0, start_alt)),
                              n=n, dt=self.dt, seed=np.random.SeedSequence(seed))
        self._inputs = np.zeros((n, first.airframe.n_inputs))
        self._set_wind_now(self.wind.value)

    def _set_wind_now(self, winds: np.ndarray) -> None:
        last = np.array(winds, dtype=float)
        for i, r in enumerate(self.runners):
            r._wind_now = last[i]

    def step(self) -> None:
        """One control period of physics for every runner (their inputs held)."""
        inputs = self._inputs
        for i, r in enumerate(self.runners):
            inputs[i] = r._u
        states = self.batch.states
        winds = None
        for _ in range(self.substeps):
            winds = self.wind.update(self.dt, states)
            self.batch.step(inputs, winds)
        self._set_wind_now(winds)

