"""Frequency responses, conditioning, random error and transfer-function fits."""

import numpy as np
import pytest
import scipy.signal

from gcs.ident.cifer import coherence_weight, select_fit_points
from gcs.ident.errors import LowCoherenceError, NoExcitationError, RecordTooShortError
from gcs.ident.frequency import SpectralOptions, frequency_responses, random_error
from gcs.ident.tffit import fit_transfer_function, tf_response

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
