"""Sensor realism options: coloured noise, bias drift, rotor vibration, GPS steps and outages,
compass disturbances; and that the defaults are exactly the previous models."""

import math

import numpy as np
import pytest

from sim.errors import SimConfigError
from sim.sensors import Baro, BaroConfig, Gps, GpsConfig, Imu, ImuConfig, Mag, MagConfig
from sim.sensors._common import GaussMarkov, NormalStream, gauss_markov_coefficients
from sim.sensors.gps import NO_FIX
from sim.rotations import euler_to_quat

pytestmark = pytest.mark.timeout(60)

QUIET = dict(gyro_noise_density=0.0, gyro_bias_sigma=0.0, gyro_bias_random_walk=0.0,
             accel_noise_density=0.0, accel_bias_sigma=0.0, accel_bias_random_walk=0.0)


def level_state():
    x = np.zeros(13)
    x[6:10] = euler_to_quat(0.0, 0.0, 0.0)
    return x


def test_gauss_markov_is_stationary_and_correlated():
    a, k = gauss_markov_coefficients(2.0, 1.0, 0.01)
    assert a == pytest.approx(math.exp(-0.01)) and a * a * 4.0 + k * k == pytest.approx(4.0)
    assert gauss_markov_coefficients(2.0, 0.0, 0.01) == (0.0, 2.0)  # white
    gm = GaussMarkov(0.5, 0.2, NormalStream(3), n=1)
    x = np.array([gm.step(0.01)[0] for _ in range(100_000)])
    assert x.std() == pytest.approx(0.5, rel=0.1)
    lag = 20  # 0.2 s = one correlation time: autocorrelation e^-1
    rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.08)


def test_defaults_reproduce_the_previous_samples_exactly():
    """The options draw from a separate stream: a seed gives the same default samples."""
    x, xd = level_state(), np.zeros(13)
    plain = Imu(ImuConfig(rate=100.0), seed=5)
    with_options_off = Imu(ImuConfig(rate=100.0, vibration_frequency=30.0, gyro_colored_tau=3.0), seed=5)
    for k in range(50):
        assert plain.read(k / 100, x, xd) == with_options_off.read(k / 100, x, xd)
    coloured = Imu(ImuConfig(rate=100.0, gyro_colored_sigma=0.01), seed=5)
    base = Imu(ImuConfig(rate=100.0), seed=5)
    assert coloured.gyro_bias == base.gyro_bias  # turn-on biases unchanged by the option


def test_rotor_vibration_at_25_hz():
    cfg = ImuConfig(rate=400.0, vibration_frequency=25.0, vibration_accel=(2.0, 2.0, 4.0),
                    vibration_gyro=(0.05, 0.05, 0.0), **QUIET)
    imu = Imu(cfg, seed=1)
    x, xd = level_state(), np.zeros(13)
    samples = [imu.read(k / 400, x, xd) for k in range(4000)]
    az = np.array([s.accel[2] for s in samples]) + 9.81
    gx = np.array([s.gyro[0] for s in samples])
    spectrum = np.abs(np.fft.rfft(az))
    freqs = np.fft.rfftfreq(len(az), 1 / 400)
    assert freqs[np.argmax(spectrum[1:]) + 1] == pytest.approx(25.0, abs=0.2)
    assert az.max() == pytest.approx(4.0, abs=0.05) and abs(az.mean()) < 0.01
    assert gx.std() == pytest.approx(0.05 / math.sqrt(2), rel=0.02)
    assert all(s.gyro[2] == 0.0 for s in samples)


def test_bias_drift_and_coloured_noise():
    cfg = ImuConfig(rate=100.0, gyro_bias_drift=(1e-4, 0.0, 0.0), accel_colored_sigma=0.2,
                    accel_colored_tau=2.0, **QUIET)
    imu = Imu(cfg, seed=2)
    x, xd = level_state(), np.zeros(13)
    samples = [imu.read(k / 100, x, xd) for k in range(6000)]
    assert samples[-1].gyro[0] == pytest.approx(1e-4 * 59.99, rel=1e-6)
    ax = np.array([s.accel[0] for s in samples])
    assert 0.1 < ax.std() < 0.3
    # Coloured: neighbouring samples nearly equal.
    assert np.std(np.diff(ax)) < 0.25 * ax.std()  # white: √2 σ


def test_gps_coloured_noise_multipath_steps_and_outage():
    x = level_state()
    base = dict(horizontal_drift=0.0, vertical_drift=0.0, velocity_noise=0.0, vertical_velocity_noise=0.0)
    gps = Gps(GpsConfig(rate=10.0, latency=0.0, horizontal_noise=1.0, noise_tau=5.0, **base), seed=3)
    from sim.geodesy import lla_to_ned

    home = gps.config.home
    north = []
    for k in range(3000):
        fix = gps.read(k * 0.1, x)
        north.append(lla_to_ned(fix.lat, fix.lon, fix.alt, home)[0])
    north = np.array(north)
    assert north.std() == pytest.approx(1.0, rel=0.35)
    assert np.corrcoef(north[:-1], north[1:])[0, 1] > 0.9  # correlated fix to fix
    steps = Gps(GpsConfig(rate=5.0, latency=0.0, horizontal_noise=0.0, step_rate=0.2, step_sigma=3.0,
                          step_duration=4.0, **base), seed=4)
    offsets = [steps.read(k * 0.2, x) and steps.drift[0] for k in range(2500)]
    jumps = np.count_nonzero(np.abs(np.diff(offsets)) > 1e-9)
    assert 50 < jumps < 250  # ~0.2/s starts (and ends) over 500 s
    out = Gps(GpsConfig(rate=5.0, latency=0.1, outage_start=2.0, outage_duration=3.0), seed=5)
    fixes = {round(k * 0.01, 2): out.read(k * 0.01, x) for k in range(800)}
    assert fixes[1.5].fix_type == 3
    assert fixes[3.0].fix_type == NO_FIX and math.isnan(fixes[3.0].lat) and fixes[3.0].satellites == 0
    assert fixes[7.0].fix_type == 3
    out.enabled = False
    assert out.read(9.0, x).fix_type == NO_FIX or out.read(9.2, x).fix_type == NO_FIX


def test_magnetometer_hard_iron_ramp_and_anomaly():
    x = level_state()
    cfg = MagConfig(noise=0.0, hard_iron_rate=(1e-7, 0.0, 0.0), hard_iron_ramp_start=10.0)
    mag = Mag(cfg, seed=1)
    clean = Mag(MagConfig(noise=0.0), seed=1)
    assert mag.read(5.0, x).field == clean.read(5.0, x).field
    assert mag.read(20.0, x).field[0] - clean.read(20.0, x).field[0] == pytest.approx(1e-6)
    anomaly = MagConfig(noise=0.0, anomaly_position=(0.0, 0.0, 0.0), anomaly_field=(0.0, 1e-5, 0.0),
                        anomaly_radius=5.0)
    near = Mag(anomaly, seed=1).read(0.0, x).field
    far_state = level_state()
    far_state[0] = 50.0
    far = Mag(anomaly, seed=1).read(0.0, far_state).field
    base = Mag(MagConfig(noise=0.0), seed=1).read(0.0, x).field
    assert near[1] - base[1] == pytest.approx(1e-5)
    assert far[1] - base[1] == pytest.approx(0.0, abs=1e-12)


def test_baro_coloured_noise_and_config_checks():
    b = Baro(BaroConfig(pressure_noise=0.0, drift_random_walk=0.0, colored_sigma=0.5, colored_tau=3.0), seed=2)
    x = level_state()
    alts = np.array([b.read(k / 50, x).altitude for k in range(20000)])
    assert (alts - alts.mean()).std() == pytest.approx(0.5, rel=0.35)
    with pytest.raises(SimConfigError, match="vibration_accel"):
        ImuConfig(vibration_accel=(1.0, 2.0))
    with pytest.raises(SimConfigError, match="anomaly_radius"):
        MagConfig(anomaly_radius=0.0)
    with pytest.raises(SimConfigError, match="step_duration"):
        GpsConfig(step_duration=0.0)


def test_runner_cuts_the_gps_by_parameter_and_method():
    from autopilot.runner import Runner, RunnerConfig

    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True,
                                 imu_config=ImuConfig(vibration_accel=(1.0, 1.0, 2.0))))
    assert runner.imu.config.rate == runner.config.control_rate  # the runner keeps its rate
    runner.run_for(1.0)
    assert runner.sense().gps.usable
    runner.set_gps_enabled(False)
    assert not runner.gps_enabled and runner.params.get("SIM_GPS_DISABLE") == 1
    runner.run_for(0.5)
    assert not runner.sense().gps.usable
    runner.params.set("SIM_GPS_DISABLE", 0, persist=False)
    runner.run_for(0.5)
    assert runner.gps_enabled and runner.sense().gps.usable
