"""Steady wind, 1 − cosine gusts, Dryden turbulence and the composed wind field."""

import math

import numpy as np
import pytest
from scipy.signal import welch

from sim.errors import SimConfigError
from sim.rotations import euler_to_quat, quat_to_dcm
from sim.wind.dryden import (
    FOOT, KNOT, DrydenConfig, DrydenTurbulence, discretize_white_noise, dryden_psd,
    dryden_state_space, low_altitude_turbulence,
)
from sim.wind.field import WindConfig, WindField, ned_to_body
from sim.wind.gust import DiscreteGust, GustConfig, gust_profile, one_minus_cosine, one_minus_cosine_pulse
from sim.wind.steady import SteadyWindConfig, steady_wind_ned

pytestmark = pytest.mark.timeout(60)


def _formula(x, d_m, v_m):
    # The MIL-F-8785C shape written out independently of the implementation.
    if x < 0:
        return 0.0
    if x <= d_m:
        return v_m / 2 * (1 - math.cos(math.pi * x / d_m))
    return v_m


# --- steady -----------------------------------------------------------------

def test_steady_wind_blows_away_from_its_direction():
    assert np.allclose(steady_wind_ned(5.0, math.pi / 2), [0.0, -5.0, 0.0], atol=1e-12)
    assert np.allclose(steady_wind_ned(3.0, math.pi, down=-1.0), [3.0, 0.0, -1.0], atol=1e-12)


# --- gust -------------------------------------------------------------------

def test_gust_shape_matches_the_formula():
    d_m, v_m = 120.0, 10.0
    xs = np.concatenate([np.linspace(-50, 300, 3501), [0.0, d_m, 1e-9, d_m - 1e-9, d_m + 1e-9]])
    got = one_minus_cosine(xs, d_m, v_m)
    want = np.array([_formula(x, d_m, v_m) for x in xs])
    assert np.max(np.abs(got - want)) < 1e-12
    assert one_minus_cosine(-1e-9, d_m, v_m) == 0.0
    assert one_minus_cosine(1e6, d_m, v_m) == v_m


def test_rise_and_fall_variant_peaks_at_d_m_and_ends_at_2_d_m():
    d_m, v_m = 50.0, -4.0
    xs = np.linspace(-10, 150, 1601)
    want = np.where((xs >= 0) & (xs <= 2 * d_m), v_m / 2 * (1 - np.cos(np.pi * xs / d_m)), 0.0)
    assert np.max(np.abs(one_minus_cosine_pulse(xs, d_m, v_m) - want)) < 1e-12
    assert gust_profile(d_m, d_m, v_m, "rise_fall") == pytest.approx(v_m, abs=1e-12)
    assert gust_profile(2 * d_m + 1e-6, d_m, v_m, "rise_fall") == 0.0


def test_gust_timing_with_fixed_penetration_speed():
    # The seed paper's gust: body w, from 100 s, 120 m, 10 m/s (here entered at 25 m/s).
    cfg = GustConfig(start_time=100.0, length=120.0, amplitude=10.0, axis="w", speed=25.0)
    gust = DiscreteGust(cfg)
    dt, worst, seen = 0.01, 0.0, []
    for _ in range(11000):
        v = gust.update(dt)
        worst = max(worst, abs(v - _formula(25.0 * (gust.time - 100.0), 120.0, 10.0)))
        seen.append((gust.time, v))
    assert worst < 1e-12
    assert all(v == 0.0 for t, v in seen if t <= 100.0)
    assert all(v == 10.0 for t, v in seen if t > 100.0 + 120.0 / 25.0 + 1e-9)


def test_gust_integrating_airspeed_matches_fixed_speed_at_constant_airspeed():
    fixed = DiscreteGust(GustConfig(start_time=1.0, length=30.0, amplitude=3.0, speed=20.0))
    flown = DiscreteGust(GustConfig(start_time=1.0, length=30.0, amplitude=3.0), n=2)
    for _ in range(1000):
        a = fixed.update(0.004)
        b = flown.update(0.004, airspeed=np.array([20.0, 10.0]))
    assert b[0] == pytest.approx(a, abs=1e-9)
    assert flown.distance[1] == pytest.approx(10.0 * 3.0, rel=1e-9)


def test_gust_needs_airspeed_when_speed_is_not_fixed():
    gust = DiscreteGust(GustConfig(start_time=0.0, length=10.0))
    with pytest.raises(SimConfigError, match="airspeed"):
        gust.update(0.01)


# --- Dryden -----------------------------------------------------------------

def test_low_altitude_scale_lengths_and_intensities_at_100_ft():
    w20 = 15.0 * KNOT
    su, sv, sw, lu, lv, lw = low_altitude_turbulence(100.0 * FOOT, w20)
    # h / (0.177 + 0.000823 h)^1.2 and 1 / (0.177 + 0.000823 h)^0.4 with h = 100 ft.
    assert lu / FOOT == pytest.approx(505.169, abs=1e-3)
    assert lv == lu
    assert lw / FOOT == pytest.approx(100.0, abs=1e-9)
    assert sw == pytest.approx(0.1 * w20, rel=1e-12)
    assert su / sw == pytest.approx(1.715849, abs=1e-6)
    assert sv == su
    # The common mistakes give visibly different lengths (100 ft and 131 ft).
    assert abs(lu / FOOT - 100.0) > 300 and abs(lu / FOOT - 131.0) > 300


def test_presets():
    moderate = DrydenConfig.from_preset("moderate", airspeed=25.0, altitude=100.0 * FOOT)
    assert moderate.sigma_w == pytest.approx(0.1 * 30.0 * KNOT)
    assert moderate.length_u == pytest.approx(505.169 * FOOT, rel=1e-5)
    bm = DrydenConfig.from_preset("beard_mclain_moderate")
    assert (bm.sigma_u, bm.sigma_v, bm.sigma_w, bm.length_u, bm.length_v, bm.length_w) == (
        2.12, 2.12, 1.4, 200.0, 200.0, 50.0)
    severe_low = DrydenConfig.from_preset("severe", altitude=1.0)  # below 10 ft: clamped
    assert severe_low.length_w == pytest.approx(10.0 * FOOT)


@pytest.mark.parametrize("axis", ["u", "v", "w"])
def test_state_space_and_psd_agree_with_the_transfer_function(axis):
    sigma, length, v = 1.3, 40.0, 20.0
    a, b, c = dryden_state_space(sigma, length, v, axis)
    tau = length / v
    for omega in (0.01, 0.3, 2.0, 30.0):
        s = 1j * omega
        h_ss = (c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b))[0, 0]
        if axis == "u":
            h = sigma * math.sqrt(2 * length / (math.pi * v)) / (1 + tau * s)
        else:
            h = sigma * math.sqrt(length / (math.pi * v)) * (1 + math.sqrt(3) * tau * s) / (1 + tau * s) ** 2
        assert h_ss == pytest.approx(h, rel=1e-12)
        assert dryden_psd(omega, sigma, length, v, axis) == pytest.approx(abs(h) ** 2, rel=1e-12)


def test_van_loan_discretisation_is_exact_for_a_first_order_filter():
    a, b = np.array([[-0.5]]), np.array([[1.0]])
    ad, qd = discretize_white_noise(a, b, math.pi, 0.1)
    assert ad[0, 0] == pytest.approx(math.exp(-0.05), rel=1e-14)
    assert qd[0, 0] == pytest.approx(math.pi * (1 - math.exp(-0.1)) / 1.0, rel=1e-12)


def _band_ratios(record, fs, cfg, edges, nperseg):
    f, p = welch(record, fs=fs, nperseg=nperseg, axis=0)
    out = {}
    for j, (axis, sigma, length) in enumerate((("u", cfg.sigma_u, cfg.length_u),
                                               ("v", cfg.sigma_v, cfg.length_v),
                                               ("w", cfg.sigma_w, cfg.length_w))):
        # One-sided per rad/s → per Hz.
        theory = 2 * np.pi * dryden_psd(2 * np.pi * f, sigma, length, cfg.airspeed, axis)
        out[axis] = np.array([p[(f >= lo) & (f < hi), j].mean() / theory[(f >= lo) & (f < hi)].mean()
                              for lo, hi in zip(edges[:-1], edges[1:])])
    return out


@pytest.mark.parametrize("case", ["explicit", "mil_moderate_100ft"])
def test_dryden_psd_matches_theory_over_more_than_a_decade(case):
    if case == "explicit":
        cfg = DrydenConfig(sigma_u=1.5, sigma_v=1.2, sigma_w=0.8, length_u=20.0, length_v=15.0,
                           length_w=8.0, airspeed=25.0)
        fs, edges, nperseg = 50.0, np.logspace(np.log10(0.1), np.log10(2.5), 7), 2**11
    else:
        cfg = DrydenConfig.from_preset("moderate", airspeed=25.0, altitude=100.0 * FOOT)
        fs, edges, nperseg = 5.0, np.logspace(np.log10(0.012), np.log10(0.3), 7), 2**13
    turbulence = DrydenTurbulence(cfg, dt=1.0 / fs, seed=20240)
    record = turbulence.record(2**20)
    for axis, ratios in _band_ratios(record, fs, cfg, edges, nperseg).items():
        assert np.all(np.abs(ratios - 1.0) < 0.10), (axis, ratios)
    assert np.std(record, axis=0) == pytest.approx([cfg.sigma_u, cfg.sigma_v, cfg.sigma_w], rel=0.05)


def test_dryden_same_seed_same_record_different_seed_different():
    cfg = DrydenConfig()
    a = DrydenTurbulence(cfg, dt=0.01, seed=5).record(500)
    assert np.array_equal(a, DrydenTurbulence(cfg, dt=0.01, seed=5).record(500))
    stepper = DrydenTurbulence(cfg, dt=0.01, seed=5)
    stepped = np.array([stepper.update() for _ in range(500)])
    assert np.allclose(a, stepped, rtol=0, atol=1e-12)  # compiled and stepped paths agree
    assert not np.allclose(a, DrydenTurbulence(cfg, dt=0.01, seed=6).record(500))


def test_dryden_batch_vehicles_are_independent_and_vehicle_0_matches_a_single_run():
    cfg = DrydenConfig()
    batch = DrydenTurbulence(cfg, n=3, dt=0.01, seed=9).record(400)
    single = DrydenTurbulence(cfg, dt=0.01, seed=9).record(400)
    assert batch.shape == (400, 3, 3)
    assert np.allclose(batch[:, 0, :], single, atol=1e-12)
    assert not np.allclose(batch[:, 1, :], batch[:, 2, :])
    # Per-vehicle airspeeds re-sample each vehicle's filters.
    t = DrydenTurbulence(cfg, n=2, dt=0.01, seed=9)
    t.set_airspeed([15.0, 30.0])
    assert t.update().shape == (2, 3)
    assert np.array_equal(t.airspeed, [15.0, 30.0])


def test_dryden_changing_step_resamples_exactly():
    cfg = DrydenConfig(length_u=20.0, length_v=20.0, length_w=10.0)
    t = DrydenTurbulence(cfg, dt=0.01, seed=1)
    t.update(0.05)
    assert t.dt == 0.05
    rec = t.record(20000)
    assert np.std(rec, axis=0) == pytest.approx([cfg.sigma_u, cfg.sigma_v, cfg.sigma_w], rel=0.08)


# --- composed field -----------------------------------------------------------

def test_ned_to_body_matches_the_rotation_matrix():
    q = euler_to_quat(0.3, -0.2, 2.0)
    vec = np.array([1.0, -2.0, 0.5])
    assert np.allclose(ned_to_body(q, vec), quat_to_dcm(q).T @ vec, atol=1e-14)


def test_wind_field_layout_and_sum():
    cfg = WindConfig(
        steady=SteadyWindConfig(speed=4.0, direction_from=0.0),
        gusts=(GustConfig(start_time=0.0, length=10.0, amplitude=2.0, axis="w", speed=10.0),
               GustConfig(start_time=0.0, length=10.0, amplitude=-1.0, axis="east", speed=10.0)),
    )
    field = WindField(cfg, dt=0.01)
    for _ in range(200):
        wind = field.update()
    assert wind.shape == (6,)
    assert np.allclose(wind, [-4.0, -1.0, 0.0, 0.0, 0.0, 2.0], atol=1e-12)


def test_wind_field_with_turbulence_batched_and_seeded():
    cfg = WindConfig(turbulence=DrydenConfig.from_preset("beard_mclain_light"))
    a = WindField(cfg, n=4, dt=0.01, seed=3)
    b = WindField(cfg, n=4, dt=0.01, seed=3)
    for _ in range(50):
        wa, wb = a.update(), b.update()
    assert wa.shape == (4, 6)
    assert np.array_equal(wa, wb)
    assert np.all(wa[:, :3] == 0.0) and np.all(np.abs(wa[:, 3:]) > 0.0)


def test_wind_field_gust_flies_in_at_airspeed_relative_to_the_steady_wind():
    # Headwind of 5 m/s from the north, vehicle flying north at 20 m/s ground speed: airspeed 25.
    cfg = WindConfig(steady=SteadyWindConfig(speed=5.0, direction_from=0.0),
                     gusts=(GustConfig(start_time=0.0, length=50.0, amplitude=1.0),))
    state = np.zeros(13)
    state[3], state[6] = 20.0, 1.0
    batch = np.tile(state, (2, 1))
    field = WindField(cfg, n=2, dt=0.01)
    for _ in range(100):
        field.update(state=batch)
    assert field._gusts[0].distance == pytest.approx([25.0, 25.0], rel=1e-9)
    with pytest.raises(SimConfigError, match="state"):
        field.update()
    # The single-vehicle fast path agrees, for a yawed, pitched vehicle too.
    state[6:10] = euler_to_quat(0.2, 0.3, 1.1)
    single, batch = WindField(cfg, dt=0.01), WindField(cfg, n=1, dt=0.01)
    for _ in range(300):
        a, b = single.update(state=state), batch.update(state=state[None, :])
    assert a == pytest.approx(b[0], abs=1e-12)
    with pytest.raises(SimConfigError, match="state"):
        single.update(state=np.zeros(5))


@pytest.mark.parametrize("make, field_name", [
    (lambda: GustConfig(length=-1.0), "length"),
    (lambda: GustConfig(length=0.0), "length"),
    (lambda: GustConfig(amplitude=float("nan")), "amplitude"),
    (lambda: GustConfig(start_time=-1.0), "start_time"),
    (lambda: GustConfig(axis="x"), "axis"),
    (lambda: GustConfig(shape="sine"), "shape"),
    (lambda: GustConfig(speed=-3.0), "speed"),
    (lambda: DrydenConfig(length_u=-5.0), "length_u"),
    (lambda: DrydenConfig(sigma_w=float("inf")), "sigma_w"),
    (lambda: DrydenConfig(airspeed=0.0), "airspeed"),
    (lambda: DrydenConfig.from_preset("stormy"), "preset"),
    (lambda: DrydenConfig.from_preset("light"), "altitude"),
    (lambda: low_altitude_turbulence(500.0, 7.0), "altitude"),
    (lambda: low_altitude_turbulence(100.0, -1.0), "w20"),
    (lambda: SteadyWindConfig(speed=-1.0), "speed"),
    (lambda: SteadyWindConfig(direction_from=float("nan")), "direction_from"),
    (lambda: WindConfig(gusts=(1.0,)), "gusts[0]"),
    (lambda: DrydenTurbulence(DrydenConfig(), dt=-0.01), "dt"),
    (lambda: WindField(n=0), "n"),
])
def test_bad_input_names_the_field(make, field_name):
    with pytest.raises(SimConfigError) as err:
        make()
    assert err.value.field == field_name
