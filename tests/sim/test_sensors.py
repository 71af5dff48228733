"""IMU, GPS, barometer and magnetometer models."""

import math

import numpy as np
import pytest

from sim.errors import SimConfigError
from sim.geodesy import GeodeticPoint, lla_to_ned
from sim.rigid_body import GRAVITY, rigid_body_derivative
from sim.rotations import euler_to_quat
from sim.sensors.baro import Baro, BaroConfig, isa_density, isa_pressure, isa_temperature, pressure_altitude
from sim.sensors.gps import Gps, GpsConfig
from sim.sensors.imu import Imu, ImuConfig
from sim.sensors.mag import Mag, MagConfig, earth_field_ned, heading_from_field

pytestmark = pytest.mark.timeout(60)

QUIET_IMU = ImuConfig(gyro_noise_density=0.0, gyro_bias_sigma=0.0, gyro_bias_random_walk=0.0,
                      accel_noise_density=0.0, accel_bias_sigma=0.0, accel_bias_random_walk=0.0)
QUIET_GPS = dict(horizontal_noise=0.0, vertical_noise=0.0, horizontal_drift=0.0, vertical_drift=0.0,
                 velocity_noise=0.0, vertical_velocity_noise=0.0)


def _state(roll=0.0, pitch=0.0, yaw=0.0, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0)):
    x = np.zeros(13)
    x[0:3], x[3:6], x[10:13] = pos, vel, rates
    x[6:10] = euler_to_quat(roll, pitch, yaw)
    return x


def _derivative(x, force=(0.0, 0.0, 0.0), mass=2.0):
    out = np.zeros(13)
    rigid_body_derivative(x, np.array(force, dtype=float), np.zeros(3), mass, 0.1, 0.1, 0.2, 0.0, out)
    return out


# --- IMU ----------------------------------------------------------------------

def test_imu_at_rest_level_reads_minus_g_and_zero_rates():
    x = _state()
    xd = np.zeros(13)  # held still (on the ground): no state changes
    exact = Imu(QUIET_IMU).read(0.0, x, xd)
    assert exact.accel == pytest.approx((0.0, 0.0, -GRAVITY), abs=1e-12)
    assert exact.gyro == (0.0, 0.0, 0.0)
    cfg = ImuConfig()
    imu = Imu(cfg, seed=4)
    samples = [imu.read(k / cfg.rate, x, xd) for k in range(4000)]
    acc = np.array([s.accel for s in samples])
    gyr = np.array([s.gyro for s in samples])
    noise_a = cfg.accel_noise_density * math.sqrt(cfg.rate)
    noise_g = cfg.gyro_noise_density * math.sqrt(cfg.rate)
    assert np.all(np.abs(acc.mean(axis=0) - [0.0, 0.0, -GRAVITY]) < 5 * cfg.accel_bias_sigma)
    assert np.all(np.abs(gyr.mean(axis=0)) < 5 * cfg.gyro_bias_sigma)
    assert np.std(acc, axis=0) == pytest.approx([noise_a] * 3, rel=0.15)
    assert np.std(gyr, axis=0) == pytest.approx([noise_g] * 3, rel=0.15)


def test_imu_specific_force_follows_attitude_and_applied_force():
    x = _state(roll=math.pi / 2)  # at rest, right wing down: body y points down
    assert Imu(QUIET_IMU).read(0.0, x, np.zeros(13)).accel == pytest.approx((0.0, -GRAVITY, 0.0), abs=1e-12)
    # In free flight, moving and rotating, the IMU sees only the non-gravity force over mass.
    x = _state(pitch=0.2, vel=(20.0, 1.0, -2.0), rates=(0.1, -0.3, 0.4))
    reading = Imu(QUIET_IMU).read(0.0, x, _derivative(x, force=(3.0, 0.0, -4.0)))
    assert reading.accel == pytest.approx((1.5, 0.0, -2.0), abs=1e-12)
    assert reading.gyro == pytest.approx((0.1, -0.3, 0.4), abs=1e-15)


def test_imu_lever_arm_adds_centripetal_acceleration():
    x = _state(rates=(0.0, 0.0, 2.0))
    cfg = ImuConfig(**{**QUIET_IMU.__dict__, "position_body": (0.1, 0.0, 0.0)})
    reading = Imu(cfg).read(0.0, x, np.zeros(13))  # spinning in place at constant rate
    assert reading.accel == pytest.approx((-0.1 * 4.0, 0.0, -GRAVITY), abs=1e-12)


def test_imu_samples_at_its_rate_and_holds():
    imu = Imu(ImuConfig(rate=100.0), seed=1)
    x = _state()
    xd = _derivative(x)
    times = [k * 0.0025 for k in range(40)]
    readings = [imu.read(t, x, xd) for t in times]
    stamps = sorted({r.time for r in readings})
    assert stamps == pytest.approx([k * 0.01 for k in range(10)])
    assert readings[1] is readings[0] and readings[4] is not readings[3]


def test_imu_saturates_at_its_range():
    x = _state(rates=(50.0, 0.0, 0.0))
    assert Imu(QUIET_IMU).read(0.0, x, _derivative(x)).gyro[0] == pytest.approx(QUIET_IMU.gyro_range)


# --- GPS ----------------------------------------------------------------------

def test_gps_latency_delays_the_reading_as_configured():
    home = GeodeticPoint(lat=math.radians(-35.36), lon=math.radians(149.17), alt=584.0)
    gps = Gps(GpsConfig(rate=5.0, latency=0.2, home=home, **QUIET_GPS))
    dt, speed = 0.0025, 10.0
    first_seen = None
    for k in range(int(3.0 / dt) + 1):
        t = k * dt
        reading = gps.read(t, _state(pos=(speed * t, 0.0, -50.0), vel=(speed, 0.0, 0.0)))
        if reading is None:
            assert t < 0.2 - 1e-9
            continue
        first_seen = t if first_seen is None else first_seen
        # The newest fix delivered is the newest epoch at least `latency` old.
        expected_epoch = math.floor((t - 0.2) / 0.2 + 1e-9) * 0.2
        assert reading.time == pytest.approx(expected_epoch, abs=1e-9)
        n, e, d = lla_to_ned(reading.lat, reading.lon, reading.alt, home)
        assert (float(n), float(e), float(d)) == pytest.approx((speed * reading.time, 0.0, -50.0), abs=1e-6)
        assert reading.alt == pytest.approx(634.0, abs=1e-9)
        assert reading.vel_ned == pytest.approx((speed, 0.0, 0.0), abs=1e-12)
    assert first_seen == pytest.approx(0.2)


def test_gps_reports_ned_velocity_fix_and_noise():
    x = _state(yaw=math.pi / 2, vel=(12.0, 0.0, 1.0))
    quiet = Gps(GpsConfig(latency=0.0, **QUIET_GPS)).read(0.0, x)
    assert quiet.vel_ned == pytest.approx((0.0, 12.0, 1.0), abs=1e-12)
    assert (quiet.fix_type, quiet.satellites, quiet.hdop) == (3, 12, 0.8)
    gps = Gps(GpsConfig(latency=0.0, rate=10.0), seed=2)
    cfg = gps.config
    fixes = [gps.read(k * 0.1, x) for k in range(3000)]
    norths = np.array([float(lla_to_ned(f.lat, f.lon, f.alt, cfg.home)[0]) for f in fixes])
    vn = np.array([f.vel_ned[0] for f in fixes])
    assert np.std(np.diff(norths)) == pytest.approx(math.sqrt(2) * cfg.horizontal_noise, rel=0.15)
    assert np.std(vn) == pytest.approx(cfg.velocity_noise, rel=0.15)


# --- baro ---------------------------------------------------------------------

def test_isa_reference_values():
    assert isa_pressure(0.0) == pytest.approx(101325.0)
    assert isa_temperature(0.0) == pytest.approx(288.15)
    assert isa_density(0.0) == pytest.approx(1.2250, abs=1e-4)
    assert isa_pressure(11000.0) == pytest.approx(22632.0, rel=1e-3)
    hs = np.linspace(-500.0, 11000.0, 50)
    assert np.allclose(pressure_altitude(isa_pressure(hs)), hs, atol=1e-8)


def test_baro_altitude_tracks_a_climb():
    cfg = BaroConfig(origin_altitude=100.0)
    baro = Baro(cfg, seed=3)
    errors = []
    for k in range(1000):
        t = k * 0.02
        true_alt = 100.0 + 5.0 * t
        reading = baro.read(t, _state(pos=(0.0, 0.0, -5.0 * t)))
        errors.append(reading.altitude - true_alt)
        assert reading.temperature == pytest.approx(isa_temperature(true_alt), abs=0.01)
    errors = np.array(errors)
    assert np.max(np.abs(errors)) < 0.6
    assert abs(errors.mean()) < 0.2
    quiet = Baro(BaroConfig(origin_altitude=100.0, pressure_noise=0.0, drift_random_walk=0.0))
    assert quiet.read(0.0, _state(pos=(0.0, 0.0, -20.0))).altitude == pytest.approx(120.0, abs=1e-9)


# --- mag ----------------------------------------------------------------------

@pytest.mark.parametrize("roll, pitch, yaw", [(0.0, 0.0, math.radians(30.0)), (0.3, -0.2, -2.5), (-0.5, 0.4, 3.0)])
def test_mag_heading_is_the_true_yaw(roll, pitch, yaw):
    cfg = MagConfig(noise=0.0)
    reading = Mag(cfg).read(0.0, _state(roll=roll, pitch=pitch, yaw=yaw))
    heading = heading_from_field(reading.field, roll, pitch, cfg.declination)
    assert math.remainder(heading - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    # Without declination the compass reads magnetic heading.
    magnetic = heading_from_field(reading.field, roll, pitch)
    assert math.remainder(magnetic - (yaw - cfg.declination), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_mag_field_magnitude_and_level_components():
    cfg = MagConfig(noise=0.0)
    assert math.hypot(*earth_field_ned(cfg.declination, cfg.inclination, cfg.intensity)) == pytest.approx(cfg.intensity)
    field = Mag(cfg).read(0.0, _state()).field
    assert field[2] == pytest.approx(cfg.intensity * math.sin(cfg.inclination))
    noisy = Mag(MagConfig(), seed=1)
    samples = np.array([noisy.read(k * 0.01, _state()).field for k in range(2000)])
    assert np.std(samples, axis=0) == pytest.approx([MagConfig().noise] * 3, rel=0.1)


# --- common ---------------------------------------------------------------------

def _record(seed):
    x = _state(vel=(15.0, 0.0, 0.0))
    xd = _derivative(x)
    imu, gps = Imu(seed=seed), Gps(GpsConfig(latency=0.0), seed=seed)
    baro, mag = Baro(seed=seed), Mag(seed=seed)
    return [(imu.read(t, x, xd), gps.read(t, x), baro.read(t, x), mag.read(t, x))
            for t in np.arange(0.0, 1.0, 0.0025)]


def test_same_seed_same_readings_different_seed_different():
    a, b, c = _record(11), _record(11), _record(12)
    assert a == b
    for i in range(4):
        assert [r[i] for r in a] != [r[i] for r in c]


@pytest.mark.parametrize("make, field_name", [
    (lambda: ImuConfig(rate=0.0), "rate"),
    (lambda: ImuConfig(gyro_noise_density=-1.0), "gyro_noise_density"),
    (lambda: ImuConfig(accel_bias_sigma=float("nan")), "accel_bias_sigma"),
    (lambda: ImuConfig(position_body=(0.0, 0.0)), "position_body"),
    (lambda: GpsConfig(latency=-0.1), "latency"),
    (lambda: GpsConfig(rate=100.0), "rate"),
    (lambda: GpsConfig(geodesy="flat"), "geodesy"),
    (lambda: GpsConfig(satellites=3.5), "satellites"),
    (lambda: GpsConfig(home=GeodeticPoint(lat=2.0)), "lat"),
    (lambda: BaroConfig(pressure_noise=-1.0), "pressure_noise"),
    (lambda: BaroConfig(rate=float("inf")), "rate"),
    (lambda: MagConfig(noise=float("nan")), "noise"),
    (lambda: MagConfig(intensity=0.0), "intensity"),
    (lambda: Imu().read(0.0, np.zeros(5), np.zeros(13)), "state"),
])
def test_bad_input_names_the_field(make, field_name):
    with pytest.raises(SimConfigError) as err:
        make()
    assert err.value.field == field_name
