"""Estimator: accuracy against truth with the default sensors, and rejection of bad readings."""

import math

import numpy as np
import pytest

from autopilot.flight import FlightController, flight_param_groups
from autopilot.flight.estimator import ComplementaryEstimator, ErrorStateEkf, TruthEstimator
from autopilot.flight.geo import GeoReference
from autopilot.flight.vecmath import euler_from_quat, wrap_pi
from autopilot.params import ParamStore
from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.flight.helpers import static_frame

pytestmark = pytest.mark.timeout(120)


def errors(runner, seconds, every=10):
    """Attitude (deg), position and velocity errors; positions compared in the sim's frame."""
    fc = runner.flight
    sim_origin = GeoReference(*runner.config.home)
    att, pos, vel = [], [], []
    for _ in range(int(seconds / (every * runner.dt_control))):
        runner.step(every)
        true = euler_from_quat(runner.true_quaternion)
        nav = fc.nav
        att.append([wrap_pi(a - b) for a, b in zip((nav.roll, nav.pitch, nav.yaw), true)])
        est = sim_origin.to_ned(*nav.origin.to_geodetic(*nav.position_ned))
        pos.append(np.subtract(est, runner.true_position_ned))
        vel.append(np.subtract(nav.velocity_ned, runner.true_velocity_ned))
    return np.degrees(np.array(att)), np.array(pos), np.array(vel)


def test_default_is_the_ekf_and_complementary_is_selectable():
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True))
    assert isinstance(runner.flight.estimator, ErrorStateEkf)  # AHRS_EKF_TYPE 2
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, estimator="complementary"))
    assert isinstance(runner.flight.estimator, ComplementaryEstimator)
    assert runner.sense().truth is None  # truth is never passed to the default


def test_heli_estimate_against_truth_while_flying():
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=11, wind="dryden:light"))
    fc = runner.flight
    runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    fc.arm()
    fc.takeoff(10.0)
    runner.run_for(15.0)
    fc.set_position_target(30.0, 20.0, -12.0, None, None, None, None)
    att, pos, vel = errors(runner, 30.0)
    att_rms = np.sqrt(np.mean(att ** 2, axis=0))
    # The position error includes the GPS drift (0.5 m horizontal, 1 m vertical, 1σ):
    # the estimate can only be as good as the GPS on average.
    pos_rms = np.sqrt(np.mean(pos ** 2, axis=0))
    vel_rms = np.sqrt(np.mean(vel ** 2, axis=0))
    print(f"\nheli estimator: attitude RMS roll/pitch/yaw {att_rms.round(2)} deg, position RMS "
          f"{pos_rms.round(2)} m, velocity RMS {vel_rms.round(3)} m/s")
    assert np.all(att_rms[:2] < 1.5) and att_rms[2] < 2.0
    assert np.all(pos_rms < 2.0)
    assert np.all(vel_rms < 0.3)


def test_plane_estimate_against_truth_through_turns():
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=12, airborne=True))
    fc = runner.flight
    runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    fc.arm()
    assert fc.set_mode(12).ok  # LOITER: a steady 38° banked turn
    runner.run_for(20.0)
    att, pos, vel = errors(runner, 40.0)
    att_rms = np.sqrt(np.mean(att ** 2, axis=0))
    pos_rms = np.sqrt(np.mean(pos ** 2, axis=0))
    print(f"\nplane estimator (loitering): attitude RMS {att_rms.round(2)} deg, position RMS "
          f"{pos_rms.round(2)} m")
    assert np.all(att_rms[:2] < 2.0) and att_rms[2] < 3.0
    assert np.all(pos_rms < 4.0)


def test_truth_estimator_is_an_explicit_option():
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, estimator="truth"))
    assert isinstance(runner.flight.estimator, TruthEstimator)
    runner.run_for(1.0)
    assert runner.flight.nav.health.ok
    # The frame was sampled one control period before the state now.
    assert np.allclose(runner.flight.nav.position_ned, runner.true_position_ned, atol=0.05)


def make_estimator():
    return ComplementaryEstimator(ParamStore(flight_param_groups("heli")))


def run(est, frames):
    for f in frames:
        state = est.update(f, 0.01)
    return state


def test_nan_imu_samples_are_rejected_and_reported():
    est = make_estimator()
    run(est, [static_frame(i * 0.01) for i in range(1, 301)])
    assert est.state.health.ok
    nan3 = (math.nan,) * 3
    state = run(est, [static_frame(3.0 + i * 0.01, gyro=nan3) for i in range(1, 21)])
    # A short dropout coasts on the last good sample...
    assert state.health.attitude
    assert all(math.isfinite(v) for v in state.quaternion + state.position_ned + state.velocity_ned)
    state = run(est, [static_frame(3.2 + i * 0.01, accel=nan3) for i in range(1, 61)])
    # ...a long one is unhealthy, with the reason.
    assert not state.health.attitude and "IMU" in state.health.reason
    state = run(est, [static_frame(3.8 + i * 0.01) for i in range(1, 11)])
    assert state.health.attitude


def test_nan_gps_baro_and_mag_do_not_corrupt_the_estimate():
    est = make_estimator()
    run(est, [static_frame(i * 0.01) for i in range(1, 301)])
    nan = math.nan
    frames = [static_frame(3.0 + i * 0.01, baro=nan, mag=(nan, nan, nan)) for i in range(1, 101)]
    state = run(est, frames)
    assert all(math.isfinite(v) for v in state.position_ned + state.quaternion)
    assert abs(state.position_ned[2]) < 0.5 and abs(state.yaw) < 0.05
    from autopilot.hal import GpsReading, SensorFrame

    bad_gps = GpsReading(time=10.0, lat_deg=nan, lon_deg=nan, alt_amsl=nan, vel_ned=(nan, nan, nan),
                         fix_type=3, satellites=12, hdop=0.8, valid=True)
    for i in range(1, 151):
        f = static_frame(4.0 + i * 0.01)
        state = est.update(SensorFrame(time=f.time, gyro=f.gyro, accel=f.accel,
                                       gps=bad_gps if i < 5 else GpsReading(time=10.0),
                                       baro_alt=f.baro_alt, mag=f.mag), 0.01)
    assert all(math.isfinite(v) for v in state.position_ned)
    assert not state.health.position and state.health.reason


def test_gps_glitch_is_gated():
    est = make_estimator()
    run(est, [static_frame(i * 0.01) for i in range(1, 301)])
    from autopilot.hal import GpsReading, SensorFrame

    lat, lon = 47.397742 + 0.001, 8.545594  # 111 m north
    for i in range(1, 4):
        t = 3.0 + i * 0.2
        f = static_frame(t)
        jump = GpsReading(time=t, lat_deg=lat, lon_deg=lon, alt_amsl=488.0, vel_ned=(0.0, 0.0, 0.0),
                          fix_type=3, satellites=12, hdop=0.8, valid=True)
        state = est.update(SensorFrame(time=t, gyro=f.gyro, accel=f.accel, gps=jump,
                                       baro_alt=f.baro_alt, mag=f.mag), 0.01)
    assert abs(state.position_ned[0]) < 1.0
    assert not state.health.position and "gate" in state.health.reason


def test_flight_controller_outputs_stay_finite_on_nan_frames():
    fc = FlightController("heli", ParamStore(flight_param_groups("heli")))
    for i in range(1, 301):
        fc.update(static_frame(i * 0.01), 0.01)
    fc.arm()
    nan3 = (math.nan,) * 3
    for i in range(1, 101):
        out = fc.update(static_frame(3.0 + i * 0.01, gyro=nan3, accel=nan3, baro=math.nan), 0.01)
        assert all(math.isfinite(c) for c in out.channels)
        assert all(-1.0 <= c <= 1.0 for c in out.channels)
