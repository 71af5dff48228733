"""Frequency responses, conditioning, random error and transfer-function fits."""

import numpy as np
import pytest
import scipy.signal

from gcs.ident.cifer import coherence_weight, select_fit_points
from gcs.ident.errors import LowCoherenceError, NoExcitationError, RecordTooShortError
from gcs.ident.frequency import SpectralOptions, frequency_responses, random_error
from gcs.ident.tffit import fit_transfer_function, tf_response

pytestmark = pytest.mark.timeout(120)

DT = 0.01


def _second_order(u, wn=8.0, zeta=0.3, k=2.0):
    sys = scipy.signal.cont2discrete(([k * wn ** 2], [1, 2 * zeta * wn, wn ** 2]), DT, method="bilinear")
    return scipy.signal.lfilter(np.ravel(sys[0]), sys[1], u)


def test_random_error_formula():
    assert random_error(0.8, 50) == pytest.approx(np.sqrt(0.2) / (np.sqrt(0.8) * np.sqrt(100)))
    assert np.isinf(random_error(0.0, 10))
    assert coherence_weight(1.0) == pytest.approx((1.58 * (1 - np.exp(-1.0))) ** 2)


def test_siso_response_and_tf_fit_recover_a_known_system():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(12000)
    y = _second_order(u) + 0.05 * rng.standard_normal(u.size)
    fr = frequency_responses(u, y, DT, options=SpectralOptions(band=(1.0, 40.0)))[("u0", "y0")]
    good = fr.good() & (fr.omega < 20.0)  # above, the noise floor and Tustin warping dominate
    truth = tf_response([2.0 * 64], [1, 4.8, 64], 0.0, fr.omega[good])
    assert np.max(np.abs(fr.response[good] / truth - 1)) < 0.1
    fit = fit_transfer_function(fr, 0, 2, band=(1.0, 40.0))
    assert fit.cost < 20
    assert np.sqrt(fit.den[2]) == pytest.approx(8.0, rel=0.03)
    assert fit.num[0] / fit.den[2] == pytest.approx(2.0, rel=0.03)


def test_delay_is_fitted():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(12000)
    y = np.roll(_second_order(u), 5)  # 50 ms
    fr = frequency_responses(u, y, DT, options=SpectralOptions(band=(1.0, 30.0)))[("u0", "y0")]
    fit = fit_transfer_function(fr, 0, 2, delay=True, band=(1.0, 30.0))
    assert fit.delay == pytest.approx(0.05, abs=0.006)


def test_conditioned_responses_separate_correlated_inputs():
    rng = np.random.default_rng(3)
    n = 20000
    a = rng.standard_normal(n)
    b = 0.7 * a + 0.7 * rng.standard_normal(n)  # correlated with a, as feedback makes them
    y = _second_order(a) + scipy.signal.lfilter([0.5], [1, -0.9], b) + 0.02 * rng.standard_normal(n)
    out = frequency_responses(np.column_stack([a, b]), y, DT, input_names=("a", "b"),
                              options=SpectralOptions(band=(1.0, 30.0)))
    fa, fb = out[("a", "y0")], out[("b", "y0")]
    assert fa.kind == "composite-conditioned"
    ga, gb = fa.good(), fb.good()
    ta = tf_response([128.0], [1, 4.8, 64], 0.0, fa.omega)
    z = np.exp(1j * fb.omega * DT)
    tb = 0.5 / (1 - 0.9 / z)
    assert np.median(np.abs(fa.response[ga] / ta[ga] - 1)) < 0.05
    assert np.median(np.abs(fb.response[gb] / tb[gb] - 1)) < 0.05
    # A SISO estimate on input a alone is biased by the correlated input b.
    siso = frequency_responses(a, y, DT, options=SpectralOptions(band=(1.0, 30.0)))[("u0", "y0")]
    assert np.median(np.abs(siso.response / ta - 1)) > 3 * np.median(np.abs(fa.response[ga] / ta[ga] - 1))


def test_low_coherence_is_reported_not_hidden():
    rng = np.random.default_rng(4)
    u = rng.standard_normal(6000)
    y = 0.01 * _second_order(u) + rng.standard_normal(u.size)
    fr = frequency_responses(u, y, DT)[("u0", "y0")]
    assert fr.mean_coherence() < 0.3
    with pytest.raises(LowCoherenceError, match="γ²"):
        select_fit_points(fr, band=(1.0, 30.0))


def test_constant_input_and_short_records_are_diagnosed():
    with pytest.raises(NoExcitationError):
        frequency_responses(np.ones(2000), np.random.default_rng(0).standard_normal(2000), DT)
    rng = np.random.default_rng(5)
    with pytest.raises(RecordTooShortError, match="band bottom"):
        frequency_responses(rng.standard_normal(500), rng.standard_normal(500), DT,
                            options=SpectralOptions(band=(0.2, 10.0)))


def test_heli_on_axis_responses_are_coherent(heli_responses):
    for key in (("lat", "p"), ("lon", "q")):
        assert heli_responses[key].mean_coherence((2.0, 30.0)) > 0.9


@pytest.mark.timeout(30)
def test_effective_averages_of_overlapped_hann_segments():
    from gcs.ident.frequency import effective_averages
    # no overlap: every segment counts; Welch's figure for 50 % overlap, ρ = 1/6 (per segment 1/(1 + 2ρ²))
    assert effective_averages([10 * 500], 500, 500) == pytest.approx(10.0)
    assert effective_averages([101 * 250], 500, 250) / 100 == pytest.approx(1 / (1 + 2 / 36), rel=0.01)
    # 80 % overlap (the default) gives about 0.44 independent averages per segment
    assert 0.40 < effective_averages([500 * 100], 500, 100) / 496 < 0.48
    assert effective_averages([400], 500, 100) == 0.0  # a record shorter than the window gives nothing


def _first_order(u, a=0.9):
    return scipy.signal.lfilter([1 - a], [1, -a], u)  # 0.1 / (1 − 0.9 z⁻¹)


@pytest.mark.timeout(60)
def test_random_error_matches_the_scatter_of_the_estimate():
    # 40 records of the same noisy system: the scatter of the complex estimate about the truth
    # is √2 ε_r |H| (ε_r of one component), with the 80 % overlap counted honestly.
    rng = np.random.default_rng(6)
    omega = np.geomspace(3.0, 30.0, 12)
    truth = 0.1 / (1 - 0.9 * np.exp(-1j * omega * DT))
    ratios = []
    for _ in range(40):
        u = rng.standard_normal(6000)
        y = _first_order(u) + 0.1 * rng.standard_normal(u.size)
        fr = frequency_responses(u, y, DT, options=SpectralOptions(band=(3.0, 30.0), windows=(5.0,), n_freq=12))[
            ("u0", "y0")]
        ratios.append(np.abs(fr.response / truth - 1) / (np.sqrt(2) * fr.random_error))
    rms = float(np.sqrt(np.mean(np.square(ratios))))
    assert 0.8 < rms < 1.25, rms


@pytest.mark.timeout(60)
def test_joint_input_output_estimate_is_not_pulled_by_the_loop():
    # Closed loop u = r − k·y_measured with output noise: the direct estimate tends to −1/k where
    # the noise dominates; referred to r it is the plant, inside its own error bars.
    rng = np.random.default_rng(8)
    n, k, a = 20000, 2.0, 0.95
    r = scipy.signal.lfilter([1.0], [1, -0.5], rng.standard_normal(n)) * 1.5
    noise = rng.standard_normal(n)
    y = np.zeros(n)
    u = np.zeros(n)
    for i in range(1, n):
        y[i] = a * y[i - 1] + (1 - a) * 4.0 * u[i - 1]  # G(z) = 4 (1 − a) z⁻¹ / (1 − a z⁻¹)
        u[i] = r[i] - k * (y[i] + noise[i])
    ym = y + noise
    opts = SpectralOptions(band=(1.0, 60.0), windows=(40.0, 20.0, 12.6), n_freq=60)
    direct = frequency_responses(u, ym, DT, options=opts)[("u0", "y0")]
    joint = frequency_responses(u, ym, DT, options=opts, instruments=r)[("u0", "y0")]
    assert joint.kind == "composite-instrumental"
    z = np.exp(1j * joint.omega * DT)
    g = 4 * (1 - a) / z / (1 - a / z)
    err_direct = np.abs(direct.response / g - 1)
    err_joint = np.abs(joint.response / g - 1)
    print(f"\nmedian error: direct {np.median(err_direct):.3f}, joint {np.median(err_joint):.3f}; joint within "
          f"3√2 ε: {np.mean(err_joint <= 3 * np.sqrt(2) * joint.random_error):.2f}, direct: "
          f"{np.mean(err_direct <= 3 * np.sqrt(2) * direct.random_error):.2f}")
    assert np.median(err_direct) > 0.3  # pulled towards −1/k
    assert np.median(err_joint) < 0.5 * np.median(err_direct)
    assert np.mean(err_joint <= 3 * np.sqrt(2) * joint.random_error) > 0.95
    assert np.median(err_direct) > 3 * np.median(direct.random_error)  # a bias, not scatter


@pytest.mark.timeout(60)
def test_windows_keep_their_main_lobe_inside_the_excited_band():
    # a chirp's own start frequency is not estimated (one-sided lobe); inside the band it is
    rng = np.random.default_rng(9)
    u = rng.standard_normal(12000)
    y = _second_order(u)
    opts = SpectralOptions(band=(1.0, 40.0), windows=(20.0, 10.0), excited=(2.0, 30.0), n_freq=60)
    fr = frequency_responses(u, y, DT, options=opts)[("u0", "y0")]
    assert not np.isfinite(fr.response[fr.omega < 2.0 + 4 * np.pi / 20.0]).any()
    assert not np.isfinite(fr.response[fr.omega > 30.0 - 4 * np.pi / 20.0]).any()
    inside = (fr.omega > 3.0) & (fr.omega < 29.0)
    assert np.isfinite(fr.response[inside]).all()
    with pytest.raises(NoExcitationError, match="reference"):
        frequency_responses(u, y, DT, options=opts, instruments=np.zeros(u.size))
