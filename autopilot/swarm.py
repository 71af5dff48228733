"""Many vehicles in one process: ``autopilot --count N --sysid-base K``.

Each vehicle is a full :class:`~autopilot.runner.Runner` (its own flight code,
parameters, sensors and MAVLink endpoint with its own system id); their physics
is stepped as one batch (:class:`~autopilot.runner.BatchPhysics`), and they share
one :class:`~autopilot.traffic.TrafficTable`, so every vehicle's GLOBAL_POSITION_INT
reaches the others inside the process (FOLLOW and separation need no ground
station). One control period of the swarm: every vehicle's flight code, then the
batched physics, then every vehicle's clock and MAVLink poll.

Ports:

* per vehicle (default): every listening connection (``udpin:``, ``udp:``,
  ``tcpin:``) gets port + i for vehicle i, like SITL's instance offsets;
  outgoing ones (``udpout:``, ``tcp:``) keep their destination, each vehicle
  on its own socket. Default: ``udpin:127.0.0.1:14560`` (+ i).
* shared (``--shared-port``): each connection is opened once and routed by
  target system id (:mod:`autopilot.mavlink.shared_link`).

Placement: a square grid (``grid_spacing`` m, row-major, north then east from
home) or a ``.csv`` / ``.json`` file of ``sysid,north,east[,alt][,heading]`` or
``sysid,lat,lon,alt[,heading]`` rows. Each vehicle's home is its start point.

Swarm-mode rates (measured with ``bench/swarm_capacity.py``, see BENCHMARKS.md):
the flight code runs at 50 Hz with the complementary filter by default (the
single vehicle's 100 Hz EKF costs 2.5–3× as much per vehicle: about 8 against
21–23 ms of CPU per simulated second, so one core holds some 120 swarm vehicles
but only about 45 default ones), positions are streamed at 10 Hz and the
endpoints are polled at 20 Hz. All are settings. Per vehicle, the flight code
is about half the cost, the simulated sensors a quarter, MAVLink a fifth, and
the batched physics under a tenth; vehicles are stepped on one core (Python),
the physics on both from ``sim.vehicle.PARALLEL_MIN`` vehicles.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from autopilot.flight.geo import GeoReference
from autopilot.runner import DEFAULT_HOME, BatchPhysics, Runner, RunnerConfig, SimulatedLoop, parse_home
from autopilot.traffic import TrafficTable

__all__ = [
    "SwarmConfigError", "VehiclePlacement", "SwarmConfig", "Swarm", "grid_placement",
    "load_placement", "check_placement", "vehicle_links", "swarm_config_from", "DEFAULT_SWARM_LINK",
    "MIN_SPACING",
]

DEFAULT_SWARM_LINK = "udpin:127.0.0.1:14560"
MIN_SPACING = 1.0  # m: two vehicles placed closer than this are a mistake
_LISTENING = ("udpin", "udp", "tcpin")
_OUTGOING = ("udpout", "tcp")


class SwarmConfigError(ValueError):
    """A swarm set-up is wrong (ids, ports, placement file); the message is one line."""


@dataclass(frozen=True)
class VehiclePlacement:
    """Where one vehicle starts: its system id and home (degrees, m AMSL), heading (rad)."""

    sysid: int
    lat_deg: float
    lon_deg: float
    alt_amsl: float
    heading: float = 0.0


@dataclass(frozen=True)
class SwarmConfig:
    """A swarm of one airframe.

    Attributes
    ----------
    frame : ``"heli"`` or ``"plane"``
    count : int
        Number of vehicles (ignored when ``placement`` is given: one per entry).
    sysid_base : int
        System id of the first vehicle; vehicle i has ``sysid_base + i``.
    placement : tuple of VehiclePlacement, optional
        Explicit start points (from :func:`load_placement`); default a grid.
    grid_spacing : float
        m between grid neighbours.
    links : tuple of str
        Connection strings (per-vehicle offsets or shared, see the module docs);
        empty for no sockets at all (in-process tests).
    shared_port : bool
        Open each connection once for every vehicle, routed by system id.
    home : (lat_deg, lon_deg, alt_amsl)
        The grid's origin.
    control_rate, mavlink_rate, position_rate : float
        Hz: flight code, endpoint polling, default GLOBAL_POSITION_INT stream.
    estimator : str
        As :class:`RunnerConfig` (``"complementary"`` by default here).
    params_template : str, optional
        ``.param`` path per vehicle; must contain ``{sysid}`` when there are several.
    log_dir : str, optional
        On-board logs in ``log_dir/sysid<N>``; None writes none.
    physics_parallel : bool, optional
        Batch physics on every core (default: from ``sim.vehicle.PARALLEL_MIN`` vehicles).
    """

    frame: str = "heli"
    count: int = 2
    sysid_base: int = 1
    placement: tuple[VehiclePlacement, ...] | None = None
    grid_spacing: float = 10.0
    links: tuple[str, ...] = (DEFAULT_SWARM_LINK,)
    shared_port: bool = False
    home: tuple[float, float, float] = DEFAULT_HOME
    speedup: float = 1.0
    lockstep: bool = False
    seed: int = 0
    wind: str = ""
    estimator: str = "complementary"
    airborne: bool = False
    control_rate: float = 50.0
    mavlink_rate: float = 20.0
    position_rate: float = 10.0
    params_template: str | None = None
    log_dir: str | None = None
    physics_parallel: bool | None = None

    def __post_init__(self):
        if self.placement is None:
            if isinstance(self.count, bool) or not isinstance(self.count, int) or not 1 <= self.count <= 255:
                raise SwarmConfigError(f"--count must be 1..255, got {self.count!r}")
            last = self.sysid_base + self.count - 1
            if not 1 <= self.sysid_base <= 255 or last > 255:
                raise SwarmConfigError(f"system ids {self.sysid_base}..{last} do not fit 1..255 "
                                       f"(--sysid-base {self.sysid_base} --count {self.count})")
            if not (math.isfinite(self.grid_spacing) and self.grid_spacing >= MIN_SPACING):
                raise SwarmConfigError(f"--grid-spacing must be at least {MIN_SPACING:g} m, "
                                       f"got {self.grid_spacing:g}")
        else:
            check_placement(self.placement, "placement")
        if not (math.isfinite(self.position_rate) and 0.0 < self.position_rate <= 50.0):
            raise SwarmConfigError(f"--position-rate must be in (0, 50] Hz, got {self.position_rate:g}")
        if self.params_template is not None and self.size > 1 and "{sysid}" not in self.params_template:
            raise SwarmConfigError(f"--params {self.params_template!r} would be shared by {self.size} "
                                   "vehicles; put {sysid} in the name (e.g. v{sysid}.param)")

    @property
    def size(self) -> int:
        return len(self.placement) if self.placement is not None else self.count

    def placements(self) -> tuple[VehiclePlacement, ...]:
        if self.placement is not None:
            return self.placement
        return grid_placement(self.count, self.sysid_base, self.grid_spacing, self.home)


# -- placement ------------------------------------------------------------------------
def grid_placement(count: int, sysid_base: int, spacing: float,
                   home=DEFAULT_HOME) -> tuple[VehiclePlacement, ...]:
    """``count`` vehicles on a square grid (ceil √count columns) north and east of ``home``."""
    lat, lon, alt = parse_home(home)
    ref = GeoReference(lat, lon, alt)
    cols = max(1, math.ceil(math.sqrt(count)))
    out = []
    for i in range(count):
        la, lo, al = ref.to_geodetic((i // cols) * spacing, (i % cols) * spacing, 0.0)
        out.append(VehiclePlacement(sysid_base + i, la, lo, al))
    return tuple(out)


def check_placement(placements: Sequence[VehiclePlacement], where: str = "placement") -> None:
    """Refuse duplicate or out-of-range system ids and vehicles placed on top of each other."""
    if not placements:
        raise SwarmConfigError(f"{where}: no vehicles")
    seen: dict[int, int] = {}
    for k, p in enumerate(placements):
        if not 1 <= p.sysid <= 255:
            raise SwarmConfigError(f"{where}: system id {p.sysid} outside 1..255")
        if p.sysid in seen:
            raise SwarmConfigError(f"{where}: duplicate system id {p.sysid} (entries {seen[p.sysid] + 1} "
                                   f"and {k + 1})")
        seen[p.sysid] = k
    ref = GeoReference(placements[0].lat_deg, placements[0].lon_deg, placements[0].alt_amsl)
    n, e, d = ref.to_ned_arrays(np.array([p.lat_deg for p in placements]),
                                np.array([p.lon_deg for p in placements]),
                                np.array([p.alt_amsl for p in placements]))
    pos = np.stack([n, e, d], axis=1)
    for i in range(len(placements) - 1):
        gaps = np.linalg.norm(pos[i + 1:] - pos[i], axis=1)
        j = int(np.argmin(gaps))
        if gaps[j] < MIN_SPACING:
            raise SwarmConfigError(f"{where}: system ids {placements[i].sysid} and "
                                   f"{placements[i + 1 + j].sysid} are placed {gaps[j]:.1f} m apart "
                                   f"(minimum {MIN_SPACING:g} m)")


def _number(value, name: str, where: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SwarmConfigError(f"{where}: {name} {value!r} is not a number") from None
    if not math.isfinite(x):
        raise SwarmConfigError(f"{where}: {name} must be finite")
    return x


def _row_placement(row: dict, where: str, ref: GeoReference) -> VehiclePlacement:
    row = {str(k).strip().lower(): v for k, v in row.items() if k is not None}
    if row.get("sysid") in (None, ""):
        raise SwarmConfigError(f"{where}: missing sysid")
    sysid_f = _number(row["sysid"], "sysid", where)
    if sysid_f != int(sysid_f):
        raise SwarmConfigError(f"{where}: sysid {row['sysid']!r} is not a whole number")
    sysid = int(sysid_f)
    if not 1 <= sysid <= 255:
        raise SwarmConfigError(f"{where}: sysid {sysid} outside 1..255")
    heading = math.radians(_number(row["heading"], "heading", where)) if row.get("heading") not in (None, "") else 0.0
    has = {k for k, v in row.items() if v not in (None, "")}
    if {"lat", "lon"} <= has:
        if "alt" not in has:
            raise SwarmConfigError(f"{where}: lat,lon rows need alt (m AMSL)")
        lat = _number(row["lat"], "lat", where)
        lon = _number(row["lon"], "lon", where)
        alt = _number(row["alt"], "alt", where)
        try:
            lat, lon, alt = parse_home((lat, lon, alt))
        except ValueError as exc:  # SimConfigError: say what is wrong, not which field of "home"
            raise SwarmConfigError(f"{where}: {getattr(exc, 'reason', exc)}") from None
        return VehiclePlacement(sysid, lat, lon, alt, heading)
    if {"north", "east"} <= has:
        north = _number(row["north"], "north", where)
        east = _number(row["east"], "east", where)
        up = _number(row["alt"], "alt", where) if "alt" in has else 0.0
        if math.hypot(north, east) > 50_000.0:
            raise SwarmConfigError(f"{where}: more than 50 km from home")
        lat, lon, alt = ref.to_geodetic(north, east, -up)
        return VehiclePlacement(sysid, lat, lon, alt, heading)
    raise SwarmConfigError(f"{where}: need sysid with north,east or lat,lon,alt")


def load_placement(path, home=DEFAULT_HOME) -> tuple[VehiclePlacement, ...]:
    """Start points from a ``.csv`` (header row) or ``.json`` (list of objects) file.

    ``north``/``east`` (and optional ``alt``, m up) are about ``home``; ``lat``/``lon``
    with ``alt`` (m AMSL) are absolute; ``heading`` (degrees) is optional.

    Raises
    ------
    SwarmConfigError
        naming the file and line (CSV) or entry (JSON) of the first problem.
    """
    path = Path(path)
    lat, lon, alt = parse_home(home)
    ref = GeoReference(lat, lon, alt)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise SwarmConfigError(f"placement {path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    out: list[VehiclePlacement] = []
    lines: list[str] = []
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SwarmConfigError(f"placement {path}: not JSON: {exc.msg} (line {exc.lineno})") from None
        if isinstance(data, dict) and isinstance(data.get("vehicles"), list):
            data = data["vehicles"]
        if not isinstance(data, list):
            raise SwarmConfigError(f"placement {path}: expected a list of vehicles")
        for k, item in enumerate(data, start=1):
            where = f"placement {path} entry {k}"
            if not isinstance(item, dict):
                raise SwarmConfigError(f"{where}: expected an object with sysid and a position")
            out.append(_row_placement(item, where, ref))
            lines.append(where)
    elif path.suffix.lower() == ".csv":
        rows = [ln for ln in text.splitlines()]
        reader = csv.DictReader(ln for ln in rows if ln.strip() and not ln.lstrip().startswith("#"))
        if not reader.fieldnames or "sysid" not in [f.strip().lower() for f in reader.fieldnames]:
            raise SwarmConfigError(f"placement {path}: the first line must be a header with sysid "
                                   "and north,east or lat,lon,alt")
        for row in reader:
            where = f"placement {path} line {reader.line_num}"
            if None in row:
                raise SwarmConfigError(f"{where}: more fields than the header")
            out.append(_row_placement(row, where, ref))
            lines.append(where)
    else:
        raise SwarmConfigError(f"placement {path}: use a .csv or .json file")
    seen: dict[int, str] = {}
    for p, where in zip(out, lines):
        if p.sysid in seen:
            raise SwarmConfigError(f"{where}: duplicate sysid {p.sysid} (also {seen[p.sysid].split(' ', 2)[-1]})")
        seen[p.sysid] = where
    check_placement(out, f"placement {path}")
    return tuple(out)


# -- ports ---------------------------------------------------------------------------------
def vehicle_links(links: Sequence[str], count: int) -> list[list[str]]:
    """Each vehicle's connection strings: listening ports offset by the vehicle's index.

    Raises
    ------
    SwarmConfigError
        for a serial link shared by several vehicles, ports beyond 65535, or two
        vehicles listening on one port.
    """
    out: list[list[str]] = [[] for _ in range(count)]
    used: dict[tuple[str, str, int], int] = {}
    for conn in links:
        scheme, sep, rest = conn.strip().partition(":")
        if sep and scheme in _OUTGOING:
            for i in range(count):
                out[i].append(conn)
            continue
        if not (sep and scheme in _LISTENING):
            if count > 1:
                raise SwarmConfigError(f"{conn!r} cannot be shared by {count} vehicles; use --shared-port "
                                       "or a udpin/udpout/tcp/tcpin link")
            out[0].append(conn)
            continue
        host, sep2, port_text = rest.rpartition(":")
        try:
            port = int(port_text)
        except ValueError:
            raise SwarmConfigError(f"{conn!r}: port {port_text!r} is not a number") from None
        if not sep2:
            raise SwarmConfigError(f"{conn!r}: expected HOST:PORT")
        if port == 0 and count > 1:
            raise SwarmConfigError(f"{conn!r}: port 0 cannot be offset per vehicle")
        if port + count - 1 > 65535:
            raise SwarmConfigError(f"{conn!r}: ports {port}..{port + count - 1} go beyond 65535")
        kind = "tcp" if scheme == "tcpin" else "udp"
        for i in range(count):
            key = (kind, host or "127.0.0.1", port + i)
            if key in used and port != 0:
                raise SwarmConfigError(f"port {port + i} would be used by vehicles {used[key] + 1} and {i + 1}")
            used[key] = i
            out[i].append(f"{scheme}:{host}:{port + i}")
    return out


# -- the swarm ----------------------------------------------------------------------------------
class Swarm(SimulatedLoop):
    """N runners with batched physics, a shared traffic table and one clock.

    ``run_for``, ``run_until`` and the paced ``run`` are :class:`~autopilot.runner.SimulatedLoop`'s.

    Attributes
    ----------
    runners : list of Runner
        In placement order.
    time : float
        Simulated seconds since start.
    reference : GeoReference
        The first vehicle's home: :meth:`true_positions_ned` are about it.
    """

    def __init__(self, config: SwarmConfig):
        self.config = config
        placements = config.placements()
        self.traffic = TrafficTable()
        self.reference = GeoReference(placements[0].lat_deg, placements[0].lon_deg, placements[0].alt_amsl)
        self.runners: list[Runner] = []
        self._transports = []
        self._stopping = False
        try:
            links = self._links(placements)
            for i, p in enumerate(placements):
                self.runners.append(Runner(self._runner_config(i, p, links[i]), traffic=self.traffic))
            self.physics = BatchPhysics(self.runners, seed=config.seed, parallel=config.physics_parallel)
        except BaseException:
            self.close()
            raise
        self._by_sysid = {r.config.sysid: r for r in self.runners}
        self._offsets = np.array([self.reference.to_ned(p.lat_deg, p.lon_deg, p.alt_amsl) for p in placements])
        self.dt_control = self.runners[0].dt_control
        self.time = 0.0
        self.warnings = [w for r in self.runners for w in r.warnings]

    def _links(self, placements) -> list[list]:
        cfg = self.config
        if not cfg.shared_port:
            return vehicle_links(cfg.links, len(placements))
        from autopilot.mavlink import open_link
        from autopilot.mavlink.shared_link import SharedTransport

        per_vehicle: list[list] = [[] for _ in placements]
        for conn in cfg.links:
            transport = SharedTransport(open_link(conn, placements[0].sysid))
            self._transports.append(transport)
            for i, p in enumerate(placements):
                per_vehicle[i].append(transport.view(p.sysid))
        return per_vehicle

    def _runner_config(self, i: int, p: VehiclePlacement, links) -> RunnerConfig:
        cfg = self.config
        params = cfg.params_template.replace("{sysid}", str(p.sysid)) if cfg.params_template else None
        log_dir = str(Path(cfg.log_dir) / f"sysid{p.sysid}") if cfg.log_dir else None
        return RunnerConfig(frame=cfg.frame, sysid=p.sysid, links=tuple(links),
                            home=(p.lat_deg, p.lon_deg, p.alt_amsl), heading=p.heading,
                            speedup=cfg.speedup, lockstep=cfg.lockstep, seed=cfg.seed + i, wind=cfg.wind,
                            estimator=cfg.estimator, airborne=cfg.airborne,
                            control_rate=cfg.control_rate, mavlink_rate=cfg.mavlink_rate,
                            position_rate=cfg.position_rate, params_path=params, log_dir=log_dir)

    # -- access -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.runners)

    def runner(self, sysid: int) -> Runner:
        """The vehicle with system id ``sysid`` (KeyError if none)."""
        return self._by_sysid[sysid]

    @property
    def sysids(self) -> list[int]:
        return [r.config.sysid for r in self.runners]

    @property
    def home_offsets(self) -> np.ndarray:
        """Each vehicle's home (n, 3) about :attr:`reference` (m, NED)."""
        return self._offsets.copy()

    def true_positions_ned(self) -> np.ndarray:
        """True positions (n, 3) about :attr:`reference` (m): each vehicle's NED plus its home's offset."""
        states = self.physics.batch.states
        return self._offsets + states[:, 0:3]

    # -- stepping -------------------------------------------------------------------------
    def step(self, periods: int = 1) -> None:
        """Advance ``periods`` control periods of every vehicle."""
        runners = self.runners
        physics = self.physics
        for _ in range(periods):
            for r in runners:
                r.control()
            physics.step()
            for r in runners:
                r.finish_period()
            self.time = runners[0].time

    def close(self) -> None:
        """Close every vehicle's endpoint and log (idempotent)."""
        for r in self.runners:
            r.close()
        for t in self._transports:
            if t.views:  # built before its vehicles' endpoints (a failed start)
                t.link.close()
        self._transports = []


def swarm_config_from(placement_file: str | None = None, **kwargs) -> SwarmConfig:
    """A :class:`SwarmConfig`, reading ``placement_file`` (about ``home``) when given."""
    if placement_file is not None:
        kwargs["placement"] = load_placement(placement_file, kwargs.get("home", DEFAULT_HOME))
    return SwarmConfig(**kwargs)

