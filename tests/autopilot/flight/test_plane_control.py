"""Fixed-wing control laws closed around the Aerosonde model (true state, no estimator).

Physics at 400 Hz (:class:`sim.vehicle.Vehicle`), control at 100 Hz: attitude
(:mod:`~autopilot.flight.control.plane_attitude`), total energy
(:mod:`~autopilot.flight.control.tecs`) and L1 guidance
(:mod:`~autopilot.flight.control.l1`) with their default parameters. The true
state is converted to the :class:`NavState` the controllers take, with the
kinematic acceleration differenced over the control step as an estimator would
supply it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.flight.control.l1 import (
    L1_PARAMS, L1Control, passed_point, turn_distance, waypoint_reached,
)
from autopilot.flight.control.plane_attitude import (
    PLANE_ATTITUDE_PARAMS, PlaneAttitudeControl, SurfaceDemand, speed_scaler,
)
from autopilot.flight.control.tecs import TECS_PARAMS, Tecs
from autopilot.flight.estimator.base import Health, NavState
from autopilot.flight.vecmath import dcm_from_quat, euler_from_quat, rotate, rotate_inverse, wrap_pi
from autopilot.params import ParamStore
from sim.fixedwing import AIRFRAME, FixedWingParams, trim_level
from sim.fixedwing.model import DELTA_E, DELTA_T
from sim.vehicle import Vehicle

pytestmark = pytest.mark.timeout(120)

PHYSICS_DT = 0.0025
CONTROL_DT = 0.01
SUBSTEPS = round(CONTROL_DT / PHYSICS_DT)
ELEVATOR_LIMIT = 0.6


def make_store() -> ParamStore:
    return ParamStore([*PLANE_ATTITUDE_PARAMS, TECS_PARAMS, L1_PARAMS])


def nav_from_state(x: np.ndarray, time: float, prev_vel, dt: float,
                   wind: np.ndarray | None = None) -> NavState:
    """The controllers' view of the true state ``x`` (what a perfect estimator reports)."""
    q = (float(x[6]), float(x[7]), float(x[8]), float(x[9]))
    dcm = dcm_from_quat(q)
    vb = (float(x[3]), float(x[4]), float(x[5]))
    vel = rotate(dcm, vb)
    roll, pitch, yaw = euler_from_quat(q)
    if prev_vel is None or dt <= 0.0:
        acc = (0.0, 0.0, 0.0)
    else:
        acc = tuple((vel[i] - prev_vel[i]) / dt for i in range(3))
    air = vb
    if wind is not None:
        wn = rotate_inverse(dcm, (wind[0], wind[1], wind[2]))
        air = tuple(vb[i] - wn[i] - wind[3 + i] for i in range(3))
    return NavState(
        time=time, position_ned=(float(x[0]), float(x[1]), float(x[2])), velocity_ned=vel,
        quaternion=q, roll=roll, pitch=pitch, yaw=yaw,
        rates=(float(x[10]), float(x[11]), float(x[12])), accel_ned=acc, dcm=dcm,
        airspeed=math.sqrt(sum(a * a for a in air)), origin=None, health=Health(True, True),
    )


class PlaneLoop:
    """The Aerosonde under the three control laws, stepped one control period at a time.

    ``guidance(loop, nav)`` returns ``(bank, height, airspeed)`` demands; the
    loop records every output so the tests can check the limits.
    """

    def __init__(self, store: ParamStore | None = None, heading: float = 0.0,
                 wind_field=None):
        self.store = make_store() if store is None else store
        self.params = FixedWingParams()
        trim = trim_level(self.params, airspeed=25.0, altitude=100.0, heading=heading)
        self.vehicle = Vehicle(AIRFRAME, self.params, trim.state, dt=PHYSICS_DT)
        self.attitude = PlaneAttitudeControl(self.store)
        self.tecs = Tecs(self.store)
        self.l1 = L1Control(self.store)
        self.wind_field = wind_field
        self.wind = None if wind_field is None else wind_field.value
        self.time = 0.0
        self._prev_vel = None
        self.nav = self._nav()
        # Engage from the trimmed flight: the trim deflections and throttle were flown until now.
        de, da, dr, thr = (float(v) for v in trim.command)
        self.attitude.reset(SurfaceDemand(da, de, dr), airspeed=self.nav.airspeed)
        self.tecs.reset(self.nav, throttle=thr)
        self.log: dict[str, list[float]] = {k: [] for k in (
            "t", "n", "e", "h", "airspeed", "roll", "pitch", "yaw", "elevator", "aileron", "rudder",
            "throttle", "bank_dem", "pitch_dem", "elev_state", "thr_state")}

    def _nav(self) -> NavState:
        nav = nav_from_state(self.vehicle.state, self.time, self._prev_vel, CONTROL_DT, self.wind)
        self._prev_vel = nav.velocity_ned
        return nav

    def step(self, bank: float, height: float, airspeed: float) -> None:
        nav = self.nav
        energy = self.tecs.update(nav, height, airspeed, CONTROL_DT)
        surf = self.attitude.update(nav, bank, energy.pitch, CONTROL_DT)
        self.advance(surf, energy.throttle)
        x = self.vehicle.state
        log = self.log
        for key, value in (("t", self.time), ("n", x[0]), ("e", x[1]), ("h", -x[2]),
                           ("airspeed", self.nav.airspeed), ("roll", self.nav.roll),
                           ("pitch", self.nav.pitch), ("yaw", self.nav.yaw),
                           ("elevator", surf.elevator), ("aileron", surf.aileron),
                           ("rudder", surf.rudder), ("throttle", energy.throttle),
                           ("bank_dem", self.attitude.demands[0]),
                           ("pitch_dem", self.attitude.demands[1]),
                           ("elev_state", x[DELTA_E]), ("thr_state", x[DELTA_T])):
            log[key].append(float(value))

    def advance(self, surf: SurfaceDemand, throttle: float) -> None:
        """Hold the command over one control period of physics steps."""
        cmd = np.array([surf.elevator, surf.aileron, surf.rudder, throttle])
        for _ in range(SUBSTEPS):
            if self.wind_field is not None:
                self.wind = self.wind_field.update(PHYSICS_DT, self.vehicle.state)
            self.vehicle.step(cmd, self.wind)
        self.time += CONTROL_DT
        self.nav = self._nav()

    def run(self, duration: float, guidance) -> None:
        for _ in range(round(duration / CONTROL_DT)):
            bank, height, airspeed = guidance(self, self.nav)
            self.step(bank, height, airspeed)

    def array(self, key: str) -> np.ndarray:
        return np.asarray(self.log[key])

    def check_limits(self) -> None:
        """Every output within its range; the flown bank within its limit plus 5°."""
        assert np.max(np.abs(self.array("elevator"))) <= ELEVATOR_LIMIT + 1e-12
        assert np.max(np.abs(self.array("elev_state"))) <= ELEVATOR_LIMIT + 1e-12
        assert np.max(np.abs(self.array("aileron"))) <= self.attitude.surfaces.ail_max + 1e-12
        assert np.max(np.abs(self.array("rudder"))) <= self.attitude.surfaces.rud_max + 1e-12
        thr = self.array("throttle")
        assert thr.min() >= 0.0 and thr.max() <= 1.0
        roll_lim = math.radians(self.store.get("ROLL_LIMIT_DEG"))
        assert np.max(np.abs(self.array("bank_dem"))) <= roll_lim + 1e-12
        assert np.max(np.abs(self.array("roll"))) <= roll_lim + math.radians(5.0)


def level(height: float = 100.0, airspeed: float = 25.0):
    return lambda loop, nav: (0.0, height, airspeed)


def fly_waypoints(loop: PlaneLoop, waypoints, duration: float, wp_radius: float,
                  height: float = 100.0, airspeed: float = 25.0):
    """Fly ``waypoints`` (a list of (north, east)) with L1 + TECS, then loiter at the last.

    Returns the list of ``(index, time, reason)`` for each waypoint reached.
    """
    reached: list[tuple[int, float, str]] = []
    leg = {"i": 1}

    def guidance(lp: PlaneLoop, nav: NavState):
        i = leg["i"]
        while i < len(waypoints):
            prev, nxt = waypoints[i - 1], waypoints[i]
            after = waypoints[i + 1] if i + 1 < len(waypoints) else None
            turn = None
            if after is not None:
                turn = wrap_pi(math.atan2(after[1] - nxt[1], after[0] - nxt[0])
                               - math.atan2(nxt[1] - prev[1], nxt[0] - prev[0]))
            acceptance = lp.l1.turn_distance(nav, wp_radius, turn)
            done, why = waypoint_reached(nav.position_ned, prev, nxt, acceptance)
            if not done:
                return lp.l1.update_waypoint(nav, prev, nxt, CONTROL_DT).bank, height, airspeed
            reached.append((i, lp.time, why))
            i = leg["i"] = i + 1
        return lp.l1.update_loiter(nav, waypoints[-1], 80.0, 1).bank, height, airspeed

    loop.run(duration, guidance)
    return reached


# -- closed loop ---------------------------------------------------------------

def test_trim_hold_60s_calm():
    loop = PlaneLoop()
    loop.run(60.0, level())
    h, v = loop.array("h"), loop.array("airspeed")
    assert np.max(np.abs(h - 100.0)) < 1.0
    assert np.max(np.abs(v - 25.0)) < 1.0
    loop.check_limits()


@pytest.mark.parametrize("seed", [1, 2])
def test_hold_in_light_turbulence(seed):
    from sim.wind import DrydenConfig, WindConfig, WindField

    wind = WindField(WindConfig(turbulence=DrydenConfig.from_preset("beard_mclain_light")),
                     dt=PHYSICS_DT, seed=seed)
    loop = PlaneLoop(wind_field=wind)
    loop.run(60.0, level())
    h, v = loop.array("h"), loop.array("airspeed")
    # σ_u = 1.06 m/s, σ_w = 0.7 m/s gusts: the sensed airspeed itself moves by more than 1 m/s.
    assert np.max(np.abs(h - 100.0)) < 5.0
    assert np.std(h - 100.0) < 2.5
    assert np.max(np.abs(v - 25.0)) < 3.0
    loop.check_limits()


def test_altitude_step_100_to_130():
    loop = PlaneLoop()
    loop.run(5.0, level(100.0))
    loop.run(55.0, level(130.0))
    t, h = loop.array("t"), loop.array("h")
    overshoot = (h.max() - 130.0) / 30.0
    assert overshoot < 0.10
    assert np.max(np.abs(h[t > 30.0] - 130.0)) < 1.0  # settled
    assert abs(h[-1] - 130.0) < 0.3
    # The shaped climb respects TECS_CLMB_MAX (plus the transient of the first seconds).
    climb = np.diff(h) / CONTROL_DT
    assert climb.max() < loop.store.get("TECS_CLMB_MAX") + 2.0
    v = loop.array("airspeed")
    assert np.max(np.abs(v - 25.0)) < 2.0
    loop.check_limits()
    assert np.max(np.abs(loop.array("elevator"))) < ELEVATOR_LIMIT


def test_track_change_90_degrees():
    loop = PlaneLoop(heading=0.0)
    start, end = (0.0, 0.0), (0.0, 3000.0)  # flying north, new track due east
    xtrack = []

    def guidance(lp, nav):
        out = lp.l1.update_waypoint(nav, start, end, CONTROL_DT)
        xtrack.append(out.crosstrack_error)
        return out.bank, 100.0, 25.0

    loop.run(50.0, guidance)
    t, yaw, h = loop.array("t"), loop.array("yaw"), loop.array("h")
    xtrack = np.asarray(xtrack)
    assert np.max(np.abs(xtrack[t > 30.0])) < 1.0
    assert abs(math.degrees(wrap_pi(yaw[-1] - 0.5 * math.pi))) < 1.0
    assert np.max(np.abs(h - 100.0)) < 2.0
    loop.check_limits()


def test_heading_hold_90_degrees():
    loop = PlaneLoop(heading=0.0)
    east = 0.5 * math.pi
    loop.run(40.0, lambda lp, nav: (lp.l1.update_heading_hold(nav, east).bank, 100.0, 25.0))
    t, yaw = loop.array("t"), loop.array("yaw")
    err = np.degrees([wrap_pi(y - 0.5 * math.pi) for y in yaw])
    assert np.max(np.abs(err[t > 25.0])) < 1.0
    assert np.max(err) < 5.0  # no real overshoot past east
    loop.check_limits()


def test_rectangle_mission_l1_tecs():
    corners = [(600.0, 0.0), (600.0, 400.0), (0.0, 400.0), (0.0, 0.0)]
    waypoints = [(0.0, 0.0)] + corners
    loop = PlaneLoop(heading=0.0)
    reached = fly_waypoints(loop, waypoints, 100.0, wp_radius=50.0)
    assert [r[0] for r in reached] == [1, 2, 3, 4]
    t, n, e, h = loop.array("t"), loop.array("n"), loop.array("e"), loop.array("h")
    times = [0.0] + [r[1] for r in reached]
    for k, (cn, ce) in enumerate(corners):
        window = (t >= times[k]) & (t <= times[k + 1] + 10.0)
        assert np.min(np.hypot(n[window] - cn, e[window] - ce)) < 50.0
    assert np.max(np.abs(h[t > 10.0] - 100.0)) < 5.0
    loop.check_limits()


def test_rectangle_mission_in_wind_and_turbulence():
    from sim.wind import DrydenConfig, SteadyWindConfig, WindConfig, WindField

    steady = SteadyWindConfig(speed=4.0, direction_from=math.radians(250.0))
    turbulence = DrydenConfig.from_preset("beard_mclain_light")
    wind = WindField(WindConfig(steady=steady, turbulence=turbulence), dt=PHYSICS_DT, seed=3)
    corners = [(600.0, 0.0), (600.0, 400.0), (0.0, 400.0), (0.0, 0.0)]
    loop = PlaneLoop(heading=0.0, wind_field=wind)
    reached = fly_waypoints(loop, [(0.0, 0.0)] + corners, 100.0, wp_radius=50.0)
    assert [r[0] for r in reached] == [1, 2, 3, 4]
    t, h = loop.array("t"), loop.array("h")
    assert np.max(np.abs(h[t > 10.0] - 100.0)) < 6.0
    loop.check_limits()


def test_loiter_holds_radius():
    center, radius = (0.0, 300.0), 150.0
    loop = PlaneLoop(heading=0.0)
    outs = []

    def guidance(lp, nav):
        out = lp.l1.update_loiter(nav, center, radius, 1)
        outs.append(out)
        return out.bank, 100.0, 25.0

    loop.run(90.0, guidance)
    t, n, e, h = loop.array("t"), loop.array("n"), loop.array("e"), loop.array("h")
    dist = np.hypot(n - center[0], e - center[1])
    steady = t > 40.0
    assert np.max(np.abs(dist[steady] - radius)) < 3.0
    assert all(o.on_circle for o, s in zip(outs, steady) if s)
    # Clockwise seen from above: bearing from the centre increases.
    bearing = np.unwrap(np.arctan2(e - center[1], n - center[0]))
    assert bearing[-1] - bearing[np.argmax(steady)] > 0.0
    assert np.max(np.abs(h - 100.0)) < 2.0
    loop.check_limits()


def test_loiter_counter_clockwise_from_outside():
    center, radius = (800.0, -200.0), 120.0
    loop = PlaneLoop(heading=0.0)
    loop.run(120.0, lambda lp, nav: (lp.l1.update_loiter(nav, center, radius, -1).bank,
                                     100.0, 25.0))
    t, n, e = loop.array("t"), loop.array("n"), loop.array("e")
    dist = np.hypot(n - center[0], e - center[1])
    assert np.max(np.abs(dist[t > 80.0] - radius)) < 3.0
    bearing = np.unwrap(np.arctan2(e - center[1], n - center[0]))
    assert bearing[-1] < bearing[np.searchsorted(t, 80.0)]
    loop.check_limits()


def test_limits_under_saturating_demands():
    """Bank demand beyond the limit, a large climb at low speed, a dive at high speed."""
    loop = PlaneLoop()
    loop.run(30.0, lambda lp, nav: (math.radians(80.0), 220.0, 20.0))
    loop.run(40.0, lambda lp, nav: (0.0, 60.0, 30.0))
    loop.check_limits()
    roll_lim = math.radians(loop.store.get("ROLL_LIMIT_DEG"))
    assert np.max(np.abs(loop.array("bank_dem"))) == pytest.approx(roll_lim)
    pitch_dem = loop.array("pitch_dem")
    assert pitch_dem.max() <= math.radians(loop.store.get("TECS_PITCH_MAX")) + 1e-12
    assert pitch_dem.min() >= math.radians(loop.store.get("TECS_PITCH_MIN")) - 1e-12
    thr = loop.array("throttle")
    assert thr.max() > 0.9 and thr.min() < 0.05  # both throttle ends were used
    assert loop.array("airspeed").min() > loop.store.get("TECS_SPD_MIN") - 1.0


def test_lower_elevator_limit_respected():
    store = make_store()
    store.set("SURF_ELEV_MAX", 0.15, persist=False)
    loop = PlaneLoop(store)
    loop.run(5.0, level(100.0))
    loop.run(15.0, level(140.0))
    assert np.max(np.abs(loop.array("elevator"))) <= 0.15 + 1e-12
    assert loop.array("h")[-1] > 115.0  # still climbing, on a smaller deflection


def test_turn_coordinator_removes_lateral_acceleration():
    from autopilot.flight.control.plane_attitude import specific_force_body

    results = {}
    for slip in (0.0, 1.0):
        store = make_store()
        store.set_many({"YAW2SRV_SLIP": slip, "YAW2SRV_INT": 0.5}, persist=False)
        loop = PlaneLoop(store)
        ay = []

        def guidance(lp, nav):
            ay.append(specific_force_body(nav)[1])
            return math.radians(40.0), 100.0, 25.0

        loop.run(25.0, guidance)
        results[slip] = abs(float(np.mean(ay[-500:])))
    assert results[1.0] < 0.1 * results[0.0]


# -- pure control-law checks -----------------------------------------------------

def _nav(**changes) -> NavState:
    base = nav_from_state(trim_level(FixedWingParams()).state, 0.0, None, 0.0)
    fields = {f: getattr(base, f) for f in base.__dataclass_fields__}
    fields.update(changes)
    return NavState(**fields)


def test_attitude_outputs_stay_in_limits_for_wild_inputs():
    store = make_store()
    att = PlaneAttitudeControl(store)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        nav = _nav(roll=float(rng.uniform(-3, 3)), pitch=float(rng.uniform(-1.5, 1.5)),
                   rates=tuple(float(r) for r in rng.uniform(-5, 5, 3)),
                   airspeed=float(rng.choice([rng.uniform(0, 60), math.nan])))
        out = att.update(nav, float(rng.uniform(-3, 3)), float(rng.uniform(-2, 2)), 0.01)
        assert abs(out.elevator) <= 0.6 and abs(out.aileron) <= 0.5 and abs(out.rudder) <= 0.5
        lo, hi = store.get("PTCH_LIM_MIN_DEG"), store.get("PTCH_LIM_MAX_DEG")
        assert math.radians(lo) - 1e-12 <= att.demands[1] <= math.radians(hi) + 1e-12
        assert abs(att.demands[0]) <= math.radians(store.get("ROLL_LIMIT_DEG")) + 1e-12
    assert abs(att.roll_rate.integrator) <= att.roll_rate.gains.imax
    assert abs(att.pitch_rate.integrator) <= att.pitch_rate.gains.imax


def test_attitude_integrator_anti_windup_and_recovery():
    att = PlaneAttitudeControl(make_store())
    stuck = _nav(pitch=-0.3, rates=(0.0, 0.0, 0.0))
    for _ in range(3000):  # 30 s of an error the surface cannot remove
        out = att.update(stuck, 0.0, 0.3, 0.01)
    assert out.elevator == pytest.approx(-0.6)  # full nose-up (negative in the airframe's sign)
    assert abs(att.pitch_rate.integrator) <= att.pitch_rate.gains.imax
    # At saturation the integrator stops growing: it is not at its clamp from 30 s of error.
    assert abs(att.pitch_rate.integrator) < att.pitch_rate.gains.imax
    # Once at the demanded attitude the output leaves saturation at once.
    out = att.update(_nav(pitch=0.3, rates=(0.0, 0.0, 0.0)), 0.0, 0.3, 0.01)
    assert abs(out.elevator) < 0.6


def test_bumpless_engage_reproduces_previous_surfaces():
    att = PlaneAttitudeControl(make_store())
    nav = _nav(rates=(0.0, 0.0, 0.0))
    prev = SurfaceDemand(aileron=0.05, elevator=-0.12, rudder=0.0)
    att.reset(prev, airspeed=nav.airspeed)
    out = att.update(nav, nav.roll, nav.pitch, 0.01)
    assert out.aileron == pytest.approx(0.05, abs=1e-3)
    assert out.elevator == pytest.approx(-0.12, abs=1e-3)


def test_speed_scaler():
    assert speed_scaler(25.0, 25.0) == 1.0
    assert speed_scaler(50.0, 25.0) == 0.5
    assert speed_scaler(100.0, 25.0) == 0.5
    assert speed_scaler(math.nan, 25.0) == 2.0


def test_gains_follow_parameter_changes():
    store = make_store()
    att = PlaneAttitudeControl(store)
    nav = _nav(roll=0.0, rates=(0.0, 0.0, 0.0))
    a1 = att.update(nav, 0.2, nav.pitch, 0.0).aileron
    store.set("RLL2SRV_FF", 0.34, persist=False)
    a2 = att.update(nav, 0.2, nav.pitch, 0.0).aileron
    assert a2 > 1.5 * a1 > 0.0


def test_tecs_throttle_and_pitch_limits():
    store = make_store()
    tecs = Tecs(store)
    nav = _nav()
    tecs.reset(nav, throttle=0.6)
    for _ in range(500):
        out = tecs.update(nav, 1000.0, 35.0, 0.01)  # unreachable demands
        assert 0.0 <= out.throttle <= 1.0
        pmin, pmax = store.get("TECS_PITCH_MIN"), store.get("TECS_PITCH_MAX")
        assert math.radians(pmin) <= out.pitch <= math.radians(pmax)
        assert out.climb_rate_demand <= store.get("TECS_CLMB_MAX") + 1e-9
        assert out.airspeed_demand <= store.get("TECS_SPD_MAX") + 1e-9
    assert out.throttle == pytest.approx(1.0)
    for _ in range(1500):
        out = tecs.update(nav, -1000.0, 10.0, 0.01)
        assert out.climb_rate_demand >= -store.get("TECS_SINK_MAX") - 1e-9
        assert out.airspeed_demand >= store.get("TECS_SPD_MIN") - 1e-9
    assert out.throttle == pytest.approx(0.0)


def test_tecs_height_reference_is_rate_and_acceleration_limited():
    store = make_store()
    tecs = Tecs(store)
    nav = _nav()
    tecs.reset(nav)
    h0 = -nav.position_ned[2]
    refs, rates = [], []
    for _ in range(2000):
        out = tecs.update(nav, h0 + 30.0, 25.0, 0.01)
        refs.append(out.height_demand)
        rates.append(out.climb_rate_demand)
    acc = np.diff(rates) / 0.01
    assert max(rates) <= store.get("TECS_CLMB_MAX") + 1e-9
    assert np.max(np.abs(acc)) <= store.get("TECS_VERT_ACC") + 1e-6
    assert max(refs) <= h0 + 30.0 + 1e-6  # the reference itself never overshoots
    assert refs[-1] == pytest.approx(h0 + 30.0, abs=0.1)


def test_autothrottle_holds_airspeed_while_pitch_is_flown():
    """FBWA-style: a fixed 5° climb attitude with the speed held by throttle alone."""
    loop = PlaneLoop()
    pitch_cmd = math.radians(5.0) + loop.nav.pitch
    for _ in range(round(40.0 / CONTROL_DT)):
        nav = loop.nav
        energy = loop.tecs.update_autothrottle(nav, 25.0, CONTROL_DT)
        surf = loop.attitude.update(nav, 0.0, pitch_cmd, CONTROL_DT)
        loop.advance(surf, energy.throttle)
    assert abs(loop.nav.airspeed - 25.0) < 1.0
    assert -loop.vehicle.state[2] > 130.0  # it did climb on the throttle


def test_l1_geometry_helpers():
    assert passed_point((101.0, 5.0), (0.0, 0.0), (100.0, 0.0))
    assert not passed_point((99.0, 5.0), (0.0, 0.0), (100.0, 0.0))
    assert waypoint_reached((80.0, 0.0), (0.0, 0.0), (100.0, 0.0), 30.0) == (True, "distance")
    assert waypoint_reached((150.0, 60.0), (0.0, 0.0), (100.0, 0.0), 30.0) == (True, "passed")
    assert waypoint_reached((10.0, 0.0), (0.0, 0.0), (100.0, 0.0), 30.0) == (False, "")
    assert turn_distance(90.0, 50.0, math.pi / 2) == 50.0
    assert turn_distance(30.0, 50.0) == 30.0
    assert turn_distance(90.0, 50.0, math.pi / 4) == pytest.approx(25.0)


def test_l1_sign_conventions():
    store = make_store()
    l1 = L1Control(store)
    # Flying north 40 m east of a northbound track: steer left; crosstrack < 0 (right of it).
    nav = _nav(position_ned=(0.0, 40.0, -100.0), velocity_ned=(25.0, 0.0, 0.0), yaw=0.0, pitch=0.0)
    out = l1.update_waypoint(nav, (-500.0, 0.0), (500.0, 0.0), 0.01)
    assert out.crosstrack_error == pytest.approx(-40.0)
    assert out.bank < 0.0 and out.lateral_accel < 0.0
    expected_l1 = store.get("NAVL1_DAMPING") * store.get("NAVL1_PERIOD") * 25.0 / math.pi
    assert out.l1_distance == pytest.approx(expected_l1)
    # Heading hold to the east from north: turn right.
    assert l1.update_heading_hold(nav, 0.5 * math.pi).bank > 0.0
    # On a clockwise circle the demand is a right bank of about atan(V²/(gR)).
    nav = _nav(position_ned=(150.0, 0.0, -100.0), velocity_ned=(0.0, 25.0, 0.0), yaw=0.5 * math.pi,
               pitch=0.0)
    out = l1.update_loiter(nav, (0.0, 0.0), 150.0, 1)
    assert out.on_circle
    assert out.bank == pytest.approx(math.atan(25.0 ** 2 / (9.81 * 150.0)), rel=0.02)
    out = l1.update_loiter(nav, (0.0, 0.0), 150.0, -1)  # wrong way round: turn left to reverse
    assert out.bank < 0.0


def test_param_names_and_units_register():
    store = make_store()  # the registry checks names ≤ 16 chars, units, defaults in range
    for name in ("RLL2SRV_P", "RLL2SRV_TCONST", "PTCH2SRV_RMAX_UP", "YAW2SRV_DAMP",
                 "ROLL_LIMIT_DEG", "PTCH_LIM_MAX_DEG", "SURF_ELEV_MAX", "TECS_TIME_CONST",
                 "TECS_SPDWEIGHT", "TECS_THR_CRUISE", "NAVL1_PERIOD", "NAVL1_DAMPING",
                 "KFF_RDDRMIX", "SCALING_SPEED"):
        assert name in store
