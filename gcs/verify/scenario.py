"""Verification scenarios as data files (JSON), read strictly.

A scenario says what is flown and what it is flown through; the controllers come
separately. Every field is checked before anything runs: an unknown field, a missing
one, a wrong type or an out-of-range value raises :class:`ScenarioError` naming the
file and the field's dotted path; an impossible route (terrain plus clearance above
the ceiling) is refused by the planner (``gcs.route``) and reported the same way.

Format (``"format": "skyloop-scenario"``, ``"version": 1``)::

    name, description            text
    airframe                     "plane" (the only airframe with an altitude loop here)
    duration                     s flown
    airspeed, initial_altitude   m/s (trim, held by the autothrottle), m (staircase start)
    control_rate, physics_rate   Hz (100, 400: the emulator's; physics a whole multiple)
    reference                    {"kind": "staircase", "levels": [m...], "start": s,
                                  "hold": s, "shaping": "tecs"|"none"}
                               | {"kind": "terrain_route", "terrain": {"seed": int,
                                  "config": {TerrainConfig fields}}, "points": [[n, e]...],
                                  "route": {RouteSpec fields}, "kernel": "cubic"}
    gust                         null | {"shape": "rise_fall"|"ramp_hold", "axis": "u"|"v"|"w",
                                  "amplitude": m/s, "start_time": s,
                                  "length": m  |  "paper_length": m, "paper_speed": m/s}
    noise                        null | {"signal": "altitude", "variance": m² per sample,
                                  "sample_rate": Hz}
    actuators                    {"elevator_limit": rad, "elevator_tau": s, "elevator_rate": rad/s}
    metrics                      {"recovery_band": m, "recovery_window": s, "saturation_margin": rad}
    monte_carlo                  {"runs": int, "seed": int, "gust_start": [lo, hi] s,
                                  "gust_amplitude": [lo, hi] m/s,
                                  "parameters": {FixedWingParams field: relative half-range}}

Gust length. The seed paper flies its gust (120 m) at 172 m/s; the Aerosonde flies at
25 m/s. ``paper_length``/``paper_speed`` scale the length by ``airspeed/paper_speed``
(120 m → 17.4 m), so the gust builds up over the same 0.70 s — the same time against
the short-period and altitude-loop dynamics — instead of lasting 6.9 times longer. The
gust is penetrated at the trim airspeed, a fixed function of time (the benchmark's
gust is the same for every controller).

Measurement noise. ``variance`` is the variance of white Gaussian noise added to the
height every controller reads, per sample at ``sample_rate`` (which must be the control
rate): the paper's "noise power 0.9" is read as 0.9 m² per 100 Hz sample (σ = 0.95 m),
a two-sided PSD of 0.9/100 = 0.009 m²/Hz. Simulink's band-limited white noise would
take 0.9 as the PSD itself (variance 0.9/Ts = 90 m² at 100 Hz, σ = 9.5 m), an altitude
sensor no small UAV flies with; σ ≈ 1 m is what a fused baro/GPS height gives.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import ScenarioError

__all__ = ["Scenario", "StaircaseSpec", "RouteReferenceSpec", "GustScenario", "NoiseScenario",
           "ActuatorScenario", "MetricsScenario", "MonteCarloSpec", "load_scenario", "parse_scenario",
           "scenario_names", "strict_fields", "FORMAT"]

FORMAT = "skyloop-scenario"
_PACKAGE = "gcs.verify"


def strict_fields(source, path, obj, allowed, required=()):
    """Refuse a non-object, an unknown key or a missing required key (naming the field)."""
    where = path or "(top level)"
    if not isinstance(obj, dict):
        raise ScenarioError(source, where, f"must be an object, got {type(obj).__name__}")
    for key in obj:
        if key not in allowed:
            name = f"{path}.{key}" if path else key
            raise ScenarioError(source, name, f"unknown field (known: {', '.join(sorted(allowed))})")
    for key in required:
        if key not in obj:
            name = f"{path}.{key}" if path else key
            raise ScenarioError(source, name, "missing")


class _Reader:
    """Typed access to one JSON object with dotted-path errors."""

    def __init__(self, source, path, obj, allowed, required=()):
        strict_fields(source, path, obj, allowed, required)
        self.source, self.path, self.obj = source, path, obj

    def name(self, key):
        return f"{self.path}.{key}" if self.path else key

    def error(self, key, reason):
        return ScenarioError(self.source, self.name(key), reason)

    def number(self, key, default=None, lo=None, hi=None, positive=False, integer=False):
        if key not in self.obj:
            if default is None:
                raise self.error(key, "missing")
            return default
        v = self.obj[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, f"must be a number, got {v!r}")
        if integer and not (isinstance(v, int) or float(v).is_integer()):
            raise self.error(key, f"must be a whole number, got {v!r}")
        v = int(v) if integer else float(v)
        if not math.isfinite(v):
            raise self.error(key, f"must be finite, got {v!r}")
        if positive and not v > 0:
            raise self.error(key, f"must be > 0, got {v!r}")
        if lo is not None and v < lo:
            raise self.error(key, f"must be >= {lo:g}, got {v!r}")
        if hi is not None and v > hi:
            raise self.error(key, f"must be <= {hi:g}, got {v!r}")
        return v

    def text(self, key, default=None, choices=None):
        if key not in self.obj:
            if default is None:
                raise self.error(key, "missing")
            return default
        v = self.obj[key]
        if not isinstance(v, str):
            raise self.error(key, f"must be text, got {v!r}")
        if choices is not None and v not in choices:
            raise self.error(key, f"must be one of {', '.join(repr(c) for c in choices)}, got {v!r}")
        return v

    def interval(self, key, default, lo=None):
        if key not in self.obj:
            return default
        v = self.obj[key]
        if (not isinstance(v, list) or len(v) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                                           or not math.isfinite(x) for x in v)):
            raise self.error(key, f"must be [low, high] (two numbers), got {v!r}")
        if v[0] > v[1]:
            raise self.error(key, f"low {v[0]!r} above high {v[1]!r}")
        if lo is not None and v[0] < lo:
            raise self.error(key, f"must be >= {lo:g}, got {v!r}")
        return (float(v[0]), float(v[1]))

    def sub(self, key, allowed, required=()):
        return _Reader(self.source, self.name(key), self.obj[key], allowed, required)


@dataclass(frozen=True)
class StaircaseSpec:
    """Altitude demands ``levels`` (m) for ``hold`` s each from ``start`` s; ``shaping``
    "tecs" measures the error against (and lets the linear controllers track) TECS's
    shaped reference, "none" against the steps themselves."""

    levels: tuple
    start: float
    hold: float
    shaping: str = "tecs"
    kind: str = "staircase"


@dataclass(frozen=True)
class RouteReferenceSpec:
    """A terrain route planned and smoothed by ``gcs.route`` (see the module docstring)."""

    terrain_seed: int
    terrain_config: dict
    points: tuple
    route: dict
    kernel: str = "cubic"
    kind: str = "terrain_route"


@dataclass(frozen=True)
class GustScenario:
    shape: str
    axis: str
    amplitude: float
    start_time: float
    length: float
    paper_length: float | None = None
    paper_speed: float | None = None

    def describe(self, airspeed) -> str:
        shape = "rise and fall over 2 lengths" if self.shape == "rise_fall" else "ramp to V_m over the length, then hold"
        text = (f"1 - cosine gust ({shape}), body {self.axis} axis, {self.amplitude:g} m/s from "
                f"t = {self.start_time:g} s, length {self.length:.2f} m")
        if self.paper_length is not None:
            text += (f" (the paper's {self.paper_length:g} m at {self.paper_speed:g} m/s scaled by "
                     f"{airspeed:g}/{self.paper_speed:g}: builds up over {self.length / airspeed:.2f} s "
                     "as in the paper)")
        return text


@dataclass(frozen=True)
class NoiseScenario:
    signal: str
    variance: float
    sample_rate: float

    @property
    def std(self) -> float:
        return math.sqrt(self.variance)

    def describe(self) -> str:
        return (f"white Gaussian noise on the measured {self.signal}: {self.variance:g} m^2 per "
                f"{self.sample_rate:g} Hz sample (sigma {self.std:.3f} m; two-sided PSD "
                f"{self.variance / self.sample_rate:.4g} m^2/Hz)")


@dataclass(frozen=True)
class ActuatorScenario:
    elevator_limit: float = 0.6
    elevator_tau: float | None = None
    elevator_rate: float | None = None


@dataclass(frozen=True)
class MetricsScenario:
    recovery_band: float = 2.0
    recovery_window: float = 15.0
    saturation_margin: float = 1e-3


@dataclass(frozen=True)
class MonteCarloSpec:
    runs: int = 1000
    seed: int = 2026
    gust_start: tuple | None = None
    gust_amplitude: tuple | None = None
    parameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    """A checked scenario (see the module docstring for the fields)."""

    name: str
    description: str
    duration: float
    airspeed: float
    initial_altitude: float
    control_rate: float
    physics_rate: float
    reference: Any
    gust: GustScenario | None
    noise: NoiseScenario | None
    actuators: ActuatorScenario
    metrics: MetricsScenario
    monte_carlo: MonteCarloSpec
    source: str = "<dict>"

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_rate

    @property
    def substeps(self) -> int:
        return int(round(self.physics_rate / self.control_rate))

    def airframe_params(self):
        """The Aerosonde set with the scenario's elevator travel and servo model."""
        from sim.fixedwing import FixedWingParams

        a = self.actuators
        changes = dict(max_elevator=a.elevator_limit)
        if a.elevator_tau is not None:
            changes["tau_elevator"] = a.elevator_tau
        if a.elevator_rate is not None:
            changes["rate_elevator"] = a.elevator_rate
        return dataclasses.replace(FixedWingParams(), **changes)

    def loop_params(self):
        from .loops import PlaneLoopParams

        return PlaneLoopParams(elev_max=self.actuators.elevator_limit, airspeed_cruise=self.airspeed)

    def without_disturbance(self) -> "Scenario":
        """The same scenario in calm air with a perfect altitude measurement."""
        return dataclasses.replace(self, gust=None, noise=None)


# ------------------------------------------------------------------------ parsing
_TOP = ("format", "version", "name", "description", "airframe", "duration", "airspeed",
        "initial_altitude", "control_rate", "physics_rate", "reference", "gust", "noise",
        "actuators", "metrics", "monte_carlo")


def parse_scenario(doc, source="<dict>") -> Scenario:
    """Check ``doc`` (the parsed JSON) and build the :class:`Scenario`."""
    top = _Reader(source, "", doc, _TOP, ("format", "version", "name", "airframe", "duration", "reference"))
    if doc["format"] != FORMAT:
        raise top.error("format", f"must be {FORMAT!r}, got {doc['format']!r}")
    if top.number("version", integer=True) != 1:
        raise top.error("version", f"only version 1 is known, got {doc['version']!r}")
    name = top.text("name")
    description = top.text("description", "")
    top.text("airframe", choices=("plane",))
    control_rate = top.number("control_rate", 100.0, positive=True, hi=1000.0)
    physics_rate = top.number("physics_rate", 400.0, positive=True, hi=10000.0)
    ratio = physics_rate / control_rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise top.error("physics_rate", f"must be a whole multiple of control_rate ({control_rate:g} Hz)")
    airspeed = top.number("airspeed", 25.0, lo=15.0, hi=35.0)
    initial_altitude = top.number("initial_altitude", 100.0, lo=10.0, hi=5000.0)
    duration = top.number("duration", positive=True, hi=3600.0)

    ref = top.sub("reference", ("kind", "levels", "start", "hold", "shaping", "terrain", "points",
                                "route", "kernel"), ("kind",))
    kind = ref.text("kind", choices=("staircase", "terrain_route"))
    if kind == "staircase":
        for key in ("terrain", "points", "route", "kernel"):
            if key in ref.obj:
                raise ref.error(key, "belongs to a terrain_route reference, not a staircase")
        levels = ref.obj.get("levels")
        if (not isinstance(levels, list) or not levels
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                       for v in levels)):
            raise ref.error("levels", f"must be a non-empty list of numbers (m), got {levels!r}")
        if any(not 10.0 <= v <= 5000.0 for v in levels):
            raise ref.error("levels", "every level must be 10..5000 m")
        reference = StaircaseSpec(tuple(float(v) for v in levels), ref.number("start", lo=0.0),
                                  ref.number("hold", positive=True),
                                  ref.text("shaping", "tecs", choices=("tecs", "none")))
    else:
        for key in ("levels", "start", "hold", "shaping"):
            if key in ref.obj:
                raise ref.error(key, "belongs to a staircase reference, not a terrain_route")
        for key in ("terrain", "points", "route"):
            if key not in ref.obj:
                raise ref.error(key, "missing")
        ter = ref.sub("terrain", ("seed", "config"), ("seed",))
        seed = ter.number("seed", integer=True, lo=0)
        config = ter.obj.get("config", {})
        from sim.terrain import TerrainConfig

        strict_fields(source, ter.name("config"), config, [f.name for f in dataclasses.fields(TerrainConfig)])
        pts = ref.obj["points"]
        if (not isinstance(pts, list) or len(pts) < 2
                or any(not isinstance(p, list) or len(p) != 2 or any(
                    isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in p)
                       for p in pts)):
            raise ref.error("points", f"must be at least two [north, east] pairs (m), got {pts!r}")
        from gcs.route import RouteSpec

        route = ref.obj["route"]
        strict_fields(source, ref.name("route"), route, [f.name for f in dataclasses.fields(RouteSpec)])
        reference = RouteReferenceSpec(seed, dict(config), tuple(tuple(float(x) for x in p) for p in pts),
                                       dict(route), ref.text("kernel", "cubic"))

    gust = None
    if doc.get("gust") is not None:
        g = top.sub("gust", ("shape", "axis", "amplitude", "start_time", "length", "paper_length",
                             "paper_speed"), ("amplitude", "start_time"))
        has_len = "length" in g.obj
        has_paper = "paper_length" in g.obj or "paper_speed" in g.obj
        if has_len == has_paper:
            raise g.error("length", "give either length (m) or paper_length and paper_speed (scaled to "
                                    "the airspeed), not both or neither")
        if has_paper:
            pl, ps = g.number("paper_length", positive=True), g.number("paper_speed", positive=True)
            length = pl * airspeed / ps
        else:
            pl = ps = None
            length = g.number("length", positive=True)
        gust = GustScenario(g.text("shape", "rise_fall", choices=("rise_fall", "ramp_hold")),
                            g.text("axis", "w", choices=("u", "v", "w")),
                            g.number("amplitude", lo=-30.0, hi=30.0), g.number("start_time", lo=0.0),
                            length, pl, ps)
    noise = None
    if doc.get("noise") is not None:
        nz = top.sub("noise", ("signal", "variance", "sample_rate"), ("variance", "sample_rate"))
        noise = NoiseScenario(nz.text("signal", "altitude", choices=("altitude",)),
                              nz.number("variance", lo=0.0, hi=1e4), nz.number("sample_rate", positive=True))
        if abs(noise.sample_rate - control_rate) > 1e-9:
            raise nz.error("sample_rate", f"must equal control_rate ({control_rate:g} Hz): the noise is "
                                          "one sample per control period")
    act = top.sub("actuators", ("elevator_limit", "elevator_tau", "elevator_rate")) if "actuators" in doc \
        else None
    actuators = ActuatorScenario() if act is None else ActuatorScenario(
        act.number("elevator_limit", 0.6, lo=0.05, hi=1.5),
        act.number("elevator_tau", positive=True, hi=5.0) if "elevator_tau" in act.obj else None,
        act.number("elevator_rate", positive=True, hi=1e3) if "elevator_rate" in act.obj else None)
    met = top.sub("metrics", ("recovery_band", "recovery_window", "saturation_margin")) if "metrics" in doc \
        else None
    metrics = MetricsScenario() if met is None else MetricsScenario(
        met.number("recovery_band", 2.0, positive=True), met.number("recovery_window", 15.0, positive=True),
        met.number("saturation_margin", 1e-3, lo=0.0, hi=0.1))
    mc = MonteCarloSpec()
    if "monte_carlo" in doc:
        m = top.sub("monte_carlo", ("runs", "seed", "gust_start", "gust_amplitude", "parameters"))
        params = m.obj.get("parameters", {})
        from sim.fixedwing import FixedWingParams

        names = [f.name for f in dataclasses.fields(FixedWingParams)]
        strict_fields(source, m.name("parameters"), params, names)
        for key, v in params.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v < 1.0:
                raise ScenarioError(source, f"{m.name('parameters')}.{key}",
                                    f"relative half-range must be a number in [0, 1), got {v!r}")
        mc = MonteCarloSpec(m.number("runs", 1000, lo=1, hi=1e6, integer=True),
                            m.number("seed", 2026, lo=0, integer=True),
                            m.interval("gust_start", None, lo=0.0), m.interval("gust_amplitude", None),
                            {k: float(v) for k, v in params.items()})
        if gust is None and (mc.gust_start is not None or mc.gust_amplitude is not None):
            raise m.error("gust_start", "the scenario has no gust to vary")
    return Scenario(name, description, duration, airspeed, initial_altitude, control_rate, physics_rate,
                    reference, gust, noise, actuators, metrics, mc, str(source))


def scenario_names() -> list[str]:
    """Scenarios shipped with the package (``gcs/verify/scenarios/*.json``)."""
    root = resources.files(_PACKAGE).joinpath("scenarios")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".json"))


def load_scenario(name_or_path) -> Scenario:
    """A shipped scenario by name (e.g. ``"paper_staircase"``) or a JSON file by path."""
    text = None
    p = Path(str(name_or_path))
    if p.suffix == ".json" or p.exists():
        source = str(p)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ScenarioError(source, "(file)", f"cannot read: {exc.strerror or exc}") from None
    else:
        if str(name_or_path) not in scenario_names():
            raise ScenarioError(str(name_or_path), "(file)", "no such scenario file or shipped scenario "
                                f"(shipped: {', '.join(scenario_names())})")
        source = f"gcs/verify/scenarios/{name_or_path}.json"
        text = resources.files(_PACKAGE).joinpath("scenarios").joinpath(f"{name_or_path}.json").read_text()
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(source, "(file)", f"not JSON: {exc.msg} at line {exc.lineno}") from None
    return parse_scenario(doc, source)


def route_from(scenario: Scenario):
    """Plan and smooth the scenario's terrain route; returns (terrain, trajectory, RouteSpec).

    Raises ScenarioError for a route the planner refuses (e.g. terrain above the ceiling).
    """
    from sim.errors import SimConfigError
    from sim.terrain import Terrain, TerrainConfig

    from gcs.errors import RouteError
    from gcs.route import RouteSpec, plan_route, smooth_route

    ref = scenario.reference
    src = scenario.source
    cfg = dict(ref.terrain_config)
    for key in ("hill_height", "hill_radius", "ridge_height", "ridge_length", "ridge_width"):
        if isinstance(cfg.get(key), list):
            cfg[key] = tuple(cfg[key])
    try:
        terrain = Terrain(TerrainConfig(**cfg), seed=ref.terrain_seed)
    except (SimConfigError, TypeError) as exc:
        raise ScenarioError(src, "reference.terrain.config", str(exc)) from None
    try:
        spec = RouteSpec(**ref.route)
    except (RouteError, TypeError) as exc:
        raise ScenarioError(src, "reference.route", str(exc)) from None
    if abs(spec.speed_m_s - scenario.airspeed) > 1e-9:
        raise ScenarioError(src, "reference.route.speed_m_s",
                            f"{spec.speed_m_s:g} m/s differs from the scenario airspeed {scenario.airspeed:g} m/s")
    try:
        route = plan_route(terrain, [tuple(p) for p in ref.points], spec)
        trajectory = smooth_route(route, kernel=ref.kernel)
    except RouteError as exc:
        raise ScenarioError(src, "reference", f"impossible route: {exc}") from None
    if scenario.duration > trajectory.duration + 1e-6:
        raise ScenarioError(src, "duration", f"{scenario.duration:g} s is beyond the route's end "
                                             f"({trajectory.duration:.1f} s at {spec.speed_m_s:g} m/s)")
    return terrain, trajectory, spec
