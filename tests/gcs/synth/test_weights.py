import numpy as np
import control as ct
import pytest

from gcs.synth import SynthesisError, check_weight, fit_weight, franchek_weights, minimum_phase
from gcs.synth._lti import freqresp_mag

from .conftest import DELTA, HBAR, KAPPA


def test_w2_bounds_the_franchek_envelope(paper, weights):
    assert weights.bound_ratio >= 1.0
    w = weights.omega
    env = freqresp_mag(paper["W2hat"], w) + HBAR * freqresp_mag(paper["G_R"], w) / (
        KAPPA * freqresp_mag(paper["P0"], w))
    assert np.all(freqresp_mag(weights.W2, w) >= env)
    assert np.all(ct.poles(weights.W2).real < 0) and np.all(ct.zeros(weights.W2).real < 0)
    # W1 = hbar G_R / delta, times a boost >= 1 everywhere
    ratio = freqresp_mag(weights.W1, w) / (HBAR / DELTA * freqresp_mag(paper["G_R"], w))
    assert np.all(ratio >= 1.0 - 1e-9)
    assert ct.dcgain(weights.W1) == pytest.approx(30.0 * HBAR / DELTA, rel=1e-9)


def test_kappa_infinite_corollary_is_w2hat_magnitude(paper):
    fw = franchek_weights(paper["P0"], paper["W2hat"], paper["G_R"], np.inf, DELTA, HBAR)
    w = fw.omega
    np.testing.assert_allclose(freqresp_mag(fw.W2, w), freqresp_mag(paper["W2hat"], w), rtol=1e-9)
    assert np.all(ct.zeros(fw.W2).real < 0)
    # the printed (s − 20) is all-pass: the W2hat magnitudes quoted in the notes
    assert freqresp_mag(paper["W2hat"], [1e-4])[0] == pytest.approx(0.4688, rel=1e-3)
    assert freqresp_mag(paper["W2hat"], [10.0])[0] == pytest.approx(21.2, rel=1e-2)


@pytest.mark.parametrize("kw, word", [
    (dict(kappa=0.0), "kappa"), (dict(kappa=-1.0), "kappa"), (dict(delta=0.0), "delta"),
    (dict(delta=-0.1), "delta"), (dict(hbar=0.0), "hbar")])
def test_impossible_specs_are_named(paper, kw, word):
    args = dict(kappa=KAPPA, delta=DELTA, hbar=HBAR)
    args.update(kw)
    with pytest.raises(SynthesisError, match=word):
        franchek_weights(paper["P0"], paper["W2hat"], paper["G_R"], **args)


def test_bad_weights_are_refused(paper):
    s = ct.tf("s")
    with pytest.raises(SynthesisError, match="unstable"):
        check_weight(1 / (s - 1), "W1")
    with pytest.raises(SynthesisError, match="improper"):
        check_weight(s + 1, "W2")
    with pytest.raises(SynthesisError, match="non-minimum phase"):
        check_weight((s - 1) / (s + 2), "W2")
    with pytest.raises(SynthesisError, match="W2hat"):
        franchek_weights(paper["P0"], 1 / (s - 2), paper["G_R"], KAPPA, DELTA, HBAR)
    with pytest.raises(SynthesisError, match="G_R"):
        franchek_weights(paper["P0"], paper["W2hat"], ct.tf([1.0], [1.0]), KAPPA, DELTA, HBAR)


def test_fit_weight_recovers_a_rational_magnitude():
    w = np.logspace(-2, 3, 200)
    target = ct.tf([10, 10], [1, 100])
    W = fit_weight(w, freqresp_mag(target, w), order=1, margin=1.0)
    np.testing.assert_allclose(freqresp_mag(W, w), freqresp_mag(target, w), rtol=1e-3)
    assert np.allclose(minimum_phase(ct.tf([1, -3], [1, 3])).num[0][0], [1, 3])
