"""The EKF and H∞ navigation filters: accuracy in flight, GPS outage, rotor airspeed, bad input.

Errors are taken against the simulator's truth. Positions are compared in the
simulator's frame twice: as they are (``abs``, including the GPS receiver's own
slowly wandering error, 0.5 m horizontal and 1 m vertical 1σ with an 1100 s
correlation time, which no GPS-aided filter can see) and with that receiver
error removed (``est``: what the filter itself gets wrong).
"""

import math

import numpy as np
import pytest

from autopilot.flight import FlightController, flight_param_groups
from autopilot.flight.estimator import (
    EKF_FLAGS, ErrorStateEkf, HInfinityFilter, make_estimator,
)
from autopilot.flight.estimator.rotor_airspeed import FlapParams, RotorAirspeed, cyclic_of
from autopilot.flight.geo import GeoReference
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import dcm_from_quat, euler_from_quat, wrap_pi
from autopilot.hal import HELI_CHANNELS, PLANE_CHANNELS, ActuatorCommand, GpsReading, SensorFrame
from autopilot.params import ParamStore
from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.flight.helpers import static_frame

pytestmark = pytest.mark.timeout(120)

FILTERS = {"ekf": ErrorStateEkf, "hinf": HInfinityFilter}


def track(runner, seconds, every=10):
    """Attitude error (deg, roll/pitch/yaw) and position errors (m, abs and est) over ``seconds``."""
    fc = runner.flight
    sim_origin = GeoReference(*runner.config.home)
    att, pos, est = [], [], []
    for _ in range(int(round(seconds / (every * runner.dt_control)))):
        runner.step(every)
        true = euler_from_quat(runner.true_quaternion)
        nav = fc.nav
        att.append([wrap_pi(a - b) for a, b in zip((nav.roll, nav.pitch, nav.yaw), true)])
        e = np.subtract(sim_origin.to_ned(*nav.origin.to_geodetic(*nav.position_ned)),
                        runner.true_position_ned)
        pos.append(e)
        est.append(e - runner.gps.drift)
    return np.degrees(np.array(att)), np.array(pos), np.array(est)


def rms(x):
    return np.sqrt(np.mean(x ** 2, axis=0))


def heli_ready(kind, **kwargs) -> Runner:
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, estimator=kind, **kwargs))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0), fc.nav.health
    return runner


def turn_on_the_spot(fc, yaw) -> bool:
    """GUIDED: hold here, pointing ``yaw``."""
    p = fc.status().position_ned  # about home
    return fc.set_position_target(p[0], p[1], p[2], None, None, None, yaw).ok


@pytest.mark.timeout(30)
def test_default_estimator_is_the_ekf_and_selectable_by_parameter():
    params = ParamStore(flight_param_groups("heli"))
    assert int(params.get("AHRS_EKF_TYPE")) == 2
    assert isinstance(make_estimator(params), ErrorStateEkf)
    assert isinstance(make_estimator(params, kind=10), HInfinityFilter)
    with pytest.raises(ValueError, match="AHRS_EKF_TYPE"):
        make_estimator(params, kind=7)
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True))
    assert type(runner.flight.estimator) is ErrorStateEkf
    params.set("AHRS_EKF_TYPE", 10, persist=False)
    assert isinstance(FlightController("heli", params).estimator, HInfinityFilter)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("kind", ["ekf", "hinf"])
def test_heli_hover_attitude_and_position_against_truth(kind):
    runner = heli_ready(kind, seed=3, wind="dryden:light")
    fc = runner.flight
    assert fc.set_mode(4).ok and fc.arm().ok and fc.takeoff(10.0).ok
    assert runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    # A quarter turn on the spot, as any flight has: without a heading change the
    # accelerometer bias cannot be told from tilt (see docs/ESTIMATION.md).
    assert turn_on_the_spot(fc, math.radians(90.0))
    runner.run_for(10.0)
    assert fc.set_mode(5).ok  # LOITER: the hover
    runner.run_for(5.0)
    att, pos, est = track(runner, 30.0)
    print(f"\n{kind} heli hover: attitude RMS {rms(att).round(2)} deg (max {np.abs(att).max(0).round(2)}), "
          f"position RMS abs {rms(pos).round(2)} m, est {rms(est).round(2)} m, "
          f"{fc.estimator.update_us:.0f} µs/update")
    assert np.all(rms(att) < 1.0)
    assert np.all(rms(est) < 1.0)
    assert np.all(rms(pos)[:2] < 1.5)  # horizontally the receiver's drift is 0.5 m 1σ per axis


@pytest.mark.timeout(120)
@pytest.mark.parametrize("kind", ["ekf", "hinf"])
def test_plane_circuit_attitude_and_position_against_truth(kind):
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=12, airborne=True,
                                 estimator=kind))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    assert fc.arm().ok and fc.set_mode(12).ok  # LOITER: circles at 38° bank
    runner.run_for(15.0)
    att, pos, est = track(runner, 40.0)
    print(f"\n{kind} plane circuit: attitude RMS {rms(att).round(2)} deg (max {np.abs(att).max(0).round(2)}), "
          f"position RMS abs {rms(pos).round(2)} m, est {rms(est).round(2)} m, "
          f"{fc.estimator.update_us:.0f} µs/update")
    assert np.all(rms(att) < 1.0)
    assert np.all(rms(est) < 1.0)


def gps_outage_in_loiter(runner, seconds=30.0):
    """Hover in LOITER, cut the GPS for ``seconds``, restore it and hold 20 s more.

    Returns the hold point (true NED) and, every 0.1 s of the outage, the true
    horizontal distance from it and the true tilt (deg); then the distance 20 s
    after the GPS came back.
    """
    fc = runner.flight
    assert fc.set_mode(4).ok and fc.arm().ok and fc.takeoff(10.0).ok
    assert runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    assert turn_on_the_spot(fc, math.radians(90.0))
    runner.run_for(10.0)
    assert fc.set_mode(5).ok
    runner.run_for(10.0)
    hold = np.array(runner.true_position_ned)
    runner.set_gps_enabled(False)
    assert runner.params.get("SIM_GPS_DISABLE") == 1
    drift, tilt = [], []
    for _ in range(int(round(seconds / (10 * runner.dt_control)))):
        runner.step(10)
        drift.append(math.dist(runner.true_position_ned[:2], hold[:2]))
        r, p, _ = euler_from_quat(runner.true_quaternion)
        tilt.append(math.degrees(max(abs(r), abs(p))))
    assert fc.mode.name == "LOITER", fc.messages  # dead reckoning kept the position usable
    assert fc.estimator.report.dead_reckoning
    # The filter knows how far off it may be: the drift is within its 3σ.
    assert drift[-1] < 3.0 * fc.estimator.report.position_sd
    runner.set_gps_enabled(True)
    assert runner.run_until(lambda r: any("GPS recovered" in t for _, _, t in fc.messages), timeout=5.0)
    runner.run_for(20.0)
    back = math.dist(runner.true_position_ned[:2], hold[:2])
    assert fc.armed and fc.mode.name == "LOITER"
    return drift, tilt, back


@pytest.mark.timeout(120)
def test_gps_outage_in_loiter_holds_within_10_m_on_rotor_airspeed():
    runner = heli_ready("param", seed=21)
    drift, tilt, back = gps_outage_in_loiter(runner)
    texts = [text for _, _, text in runner.flight.messages]
    print(f"\nGPS outage 30 s in LOITER: drift max {max(drift):.2f} m (at the end {drift[-1]:.2f} m), "
          f"max tilt {max(tilt):.1f} deg; 20 s after recovery {back:.2f} m from the hold point")
    # Pure inertial dead reckoning on this IMU drifts 3-23 m in 30 s (seed 21: 11.5 m); the
    # rotor-flapping airspeed holds the velocity (docs/ESTIMATION.md).
    assert any("GPS lost: dead reckoning on rotor airspeed" in t for t in texts), texts
    assert max(drift) < 10.0
    assert max(tilt) < 15.0  # upright throughout
    assert back < 1.5


@pytest.mark.timeout(120)
def test_gps_outage_in_gusts_falls_back_to_inertial_dead_reckoning():
    # In light Dryden turbulence the wind wanders faster than an INS drifts: the learned
    # wander exceeds EK_FLAP_W_MAX, so the airspeed is not used (it would mislead).
    runner = heli_ready("param", seed=21, wind="dryden:light")
    drift, tilt, back = gps_outage_in_loiter(runner)
    texts = [text for _, _, text in runner.flight.messages]
    rotor = runner.flight.estimator.rotor_airspeed
    print(f"\nGPS outage 30 s in LOITER, light turbulence: wind wander {rotor.wind_noise:.2f} m/s/√s, "
          f"drift max {max(drift):.2f} m, max tilt {max(tilt):.1f} deg; after recovery {back:.2f} m")
    assert rotor.wind_noise > runner.params.get("EK_FLAP_W_MAX")
    assert any(t == "GPS lost: dead reckoning (EKF)" for t in texts), texts
    assert max(tilt) < 15.0
    assert back < 1.5


@pytest.mark.timeout(30)
@pytest.mark.parametrize("velocity", [(1.0, 0.0), (0.0, -1.0), (2.0, 1.5), (-3.0, 0.5)])
def test_rotor_airspeed_reproduces_the_simulated_rotor_in_trim(velocity):
    """The default EK_FLAP_* rotor read at the simulator's trim points gives back their airspeed.

    And why the accelerometers cannot: the trimmed specific force hardly moves with speed.
    """
    from sim.helicopter.trim import trim_flight

    params = ParamStore(flight_param_groups("heli"))
    rotor = RotorAirspeed(BoundParams(params, FlapParams, "EK_FLAP_"))
    hover, trim = trim_flight(velocity_body=(0.0, 0.0, 0.0)), trim_flight(velocity_body=(*velocity, 0.0))
    lat, lon = float(trim.command[0]), float(trim.command[1])
    rotor.set_cyclic(cyclic_of(ActuatorCommand((lat, lon, 0.3, 0.0), HELI_CHANNELS, True)))
    assert rotor.airspeed() is None  # not settled yet
    for _ in range(600):
        rotor.update(0.01, (0.0, 0.0, 0.0), (*velocity, 0.0))
    u, v = rotor.airspeed()
    assert u == pytest.approx(velocity[0], abs=0.02 + 0.02 * abs(velocity[0]))
    assert v == pytest.approx(velocity[1], abs=0.02 + 0.02 * abs(velocity[1]))
    speed = math.hypot(*velocity)
    tilt_change = abs(trim.pitch - hover.pitch) + abs(trim.roll - hover.roll)
    # The trimmed specific force moves by a few hundredths of m/s² per m/s: less than an
    # accelerometer's turn-on bias (0.05 m/s²), so drag fusion has nothing to go on.
    assert 9.81 * tilt_change < 0.01 * speed ** 2 + 0.03 * speed
    # Not a helicopter's command, landed, disarmed: no airspeed.
    assert cyclic_of(ActuatorCommand((0.0, 0.0, 0.5, 0.0), PLANE_CHANNELS, True)) is None
    rotor.set_cyclic(None)
    assert rotor.airspeed() is None


@pytest.mark.timeout(30)
def test_wind_wander_is_learned_calm_and_gusty():
    """Steady wind reads as calm; a random-walk wind of 0.3 m/s/√s reads as that, within ×2."""
    params = ParamStore(flight_param_groups("heli"))
    gate = params.get("EK_FLAP_W_MAX")
    rng = np.random.default_rng(4)
    level = dcm_from_quat((1.0, 0.0, 0.0, 0.0))
    for q, expect in ((0.0, (0.0, 0.2 * gate)), (0.3, (0.15, 0.6))):
        rotor = RotorAirspeed(BoundParams(params, FlapParams, "EK_FLAP_"))
        rotor.set_cyclic((0.0, 0.0))  # zero airspeed: the ground velocity is the wind
        wind = np.array([2.0, -1.0])
        for _ in range(6000):  # 60 s, all of it with GPS
            wind += q * math.sqrt(0.01) * rng.standard_normal(2)
            rotor.update(0.01, (0.0, 0.0, 0.0), (wind[0], wind[1], 0.0))
            rotor.learn_wind(0.01, level)
        assert rotor.wind_ready
        assert expect[0] <= rotor.wind_noise <= expect[1], (q, rotor.wind_noise)
        assert rotor.wind == pytest.approx(list(wind), abs=0.1 + 2.0 * q)


def make(kind="ekf"):
    return FILTERS[kind](ParamStore(flight_param_groups("heli")))


def feed(est, t0, n, **kwargs):
    state = None
    for i in range(1, n + 1):
        state = est.update(static_frame(t0 + i * 0.01, **kwargs), 0.01)
    return state


@pytest.mark.timeout(30)
@pytest.mark.parametrize("kind", ["ekf", "hinf"])
def test_bad_input_is_rejected_flagged_and_survived(kind):
    est = make(kind)
    state = feed(est, 0.0, 400)
    assert state.health.ok and est.report.flags & EKF_FLAGS["pos_horiz_abs"]
    nan3 = (math.nan,) * 3
    # IMU dropout: a short one coasts, a long one is unhealthy with the reason.
    state = feed(est, 4.0, 20, gyro=nan3)
    assert state.health.attitude
    state = feed(est, 4.2, 60, accel=nan3)
    assert not state.health.attitude and "IMU" in state.health.reason
    state = feed(est, 4.8, 20)
    assert state.health.attitude
    # Time going backwards and repeated frames: rejected, flagged, estimate kept.
    before = est.state.position_ned
    state = est.update(static_frame(3.0), 0.01)
    assert "does not advance" in state.health.reason and not state.health.position
    state = est.update(static_frame(3.0), -0.01)
    assert state.position_ned == before
    state = feed(est, 5.0, 10)
    assert state.health.ok
    # NaN baro, compass and GPS; a NaN time and a NaN dt.
    state = feed(est, 5.1, 100, baro=math.nan, mag=nan3)
    assert abs(state.position_ned[2]) < 0.5 and abs(state.yaw) < math.radians(3.0)
    bad_gps = GpsReading(time=7.0, lat_deg=math.nan, lon_deg=math.nan, alt_amsl=math.nan,
                         vel_ned=nan3, fix_type=3, satellites=12, hdop=0.8, valid=True)
    f = static_frame(6.2)
    state = est.update(SensorFrame(time=f.time, gyro=f.gyro, accel=f.accel, gps=bad_gps,
                                   baro_alt=f.baro_alt, mag=f.mag), 0.01)
    state = est.update(static_frame(6.25, gps_time=6.2).__class__(time=math.nan), math.nan)
    assert "does not advance" in state.health.reason
    state = feed(est, 6.3, 50)
    assert state.health.ok
    values = state.quaternion + state.position_ned + state.velocity_ned
    assert all(math.isfinite(v) for v in values) and np.all(np.isfinite(est.covariance))
    # A GPS glitch of 111 m is gated, and flagged as glitching.
    lat, lon = 47.397742 + 0.001, 8.545594
    for i in range(1, 4):
        t = 6.8 + i * 0.2
        f = static_frame(t)
        jump = GpsReading(time=t, lat_deg=lat, lon_deg=lon, alt_amsl=488.0, vel_ned=(0.0, 0.0, 0.0),
                          fix_type=3, satellites=12, hdop=0.8, valid=True)
        state = est.update(SensorFrame(time=t, gyro=f.gyro, accel=f.accel, gps=jump,
                                       baro_alt=f.baro_alt, mag=f.mag), 0.2)
    assert abs(state.position_ned[0]) < 1.0
    assert not state.health.position and "gate" in state.health.reason
    assert est.report.flags & EKF_FLAGS["gps_glitching"] and est.report.pos_horiz_ratio > 1.0


@pytest.mark.timeout(30)
def test_flight_controller_reports_estimator_status():
    from autopilot.mavlink.messages import build_ekf_status_report, build_sys_status

    fc = FlightController("heli", ParamStore(flight_param_groups("heli")))
    for i in range(1, 401):
        fc.update(static_frame(i * 0.01), 0.01)
    status = fc.status()
    msg = build_ekf_status_report(status)
    assert msg.flags & EKF_FLAGS["attitude"] and msg.flags & EKF_FLAGS["pos_horiz_abs"]
    assert 0.0 <= msg.velocity_variance < 1.0 and 0.0 <= msg.compass_variance < 1.0
    ahrs = 2097152  # MAV_SYS_STATUS_AHRS
    assert build_sys_status(status).onboard_control_sensors_health & ahrs
    nan3 = (math.nan,) * 3
    for i in range(1, 101):
        fc.update(static_frame(4.0 + i * 0.01, gyro=nan3, accel=nan3), 0.01)
    status = fc.status()
    assert not build_sys_status(status).onboard_control_sensors_health & ahrs
    assert not build_ekf_status_report(status).flags & EKF_FLAGS["attitude"]


@pytest.mark.timeout(60)
def test_update_cost_is_fit_for_100_hz():
    for cls in (ErrorStateEkf, HInfinityFilter):
        est = cls(ParamStore(flight_param_groups("heli")))
        feed(est, 0.0, 1000)
        print(f"\n{cls.__name__}: {est.update_us:.0f} µs per update (static frames)")
        assert est.update_us < 2000.0  # 20 % of a 10 ms period even on a loaded machine
