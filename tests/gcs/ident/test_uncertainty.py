"""Nominal model and multiplicative weight from a perturbed family."""

import control
import numpy as np
import pytest

from gcs.ident.uncertainty import combine_measurements, family_responses, relative_errors, uncertainty_from_family

pytestmark = pytest.mark.timeout(120)


def _family():
    rng = np.random.default_rng(7)
    out = []
    for _ in range(6):
        k = 4 * (1 + 0.15 * rng.uniform(-1, 1))
        z = 2.77 * (1 + 0.2 * rng.uniform(-1, 1))
        wn = 1.5 * (1 + 0.1 * rng.uniform(-1, 1))
        p = 25 * (1 + 0.3 * rng.uniform(-1, 1))
        delay = 0.05 * rng.uniform()
        num = np.polymul([k], [1, z])
        den = np.polymul([1, p], [1, 0.4 * wn, wn ** 2])
        out.append((num, den, delay))
    return out


def test_weight_bounds_family_and_is_stable_minimum_phase():
    omega = np.geomspace(0.05, 50, 120)
    fam = _family()
    for nominal in ("average", "min-bound"):
        unc = uncertainty_from_family(fam, omega, nominal=nominal, num_order=1, den_order=3)
        assert unc.stable and unc.minimum_phase and unc.bounds
        env = relative_errors(family_responses(fam, omega), control.frequency_response(
            unc.nominal, omega).complex.ravel() * np.exp(-1j * omega * unc.nominal_delay)).max(axis=0)
        w = np.abs(control.frequency_response(unc.weight, omega).complex.ravel())
        assert np.all(w >= env)
        assert np.all(np.real(unc.weight.poles()) < 0) and np.all(np.real(unc.weight.zeros()) < 0)
        assert unc.margin >= 1.0


@pytest.mark.timeout(30)
def test_measurements_combine_by_inverse_variance():
    h = np.array([[1.0 + 0j, 2.0], [1.2 + 0j, np.nan]])
    e = np.array([[0.1, 0.2], [0.2, np.inf]])
    comb, err = combine_measurements(h, e)
    w = np.array([1 / (2 * 0.1 ** 2), 1 / (2 * (0.2 * 1.2) ** 2)])  # 1 / var of the complex estimates
    assert comb[0] == pytest.approx((w[0] * 1.0 + w[1] * 1.2) / w.sum())
    assert err[0] == pytest.approx(np.sqrt(0.5 / w.sum()) / abs(comb[0]))
    assert comb[1] == 2.0 and err[1] == pytest.approx(0.2)  # the only member measured there


@pytest.mark.timeout(30)
def test_weight_bounds_the_measured_error_with_its_error_bar():
    # two members fitted the same; their measurements scatter about them: the weight must
    # cover the measured relative error plus 2√2 ε, not only the (zero) spread of the fits
    omega = np.geomspace(0.1, 10, 80)
    member = ([1.0], [1.0, 1.0], 0.0)
    s = 1j * omega
    h = 1 / (s + 1)
    rng = np.random.default_rng(2)
    eps = np.full((2, omega.size), 0.05)
    measured = h * (1 + 0.05 * (rng.standard_normal((2, omega.size)) + 1j * rng.standard_normal((2, omega.size))))
    plain = uncertainty_from_family([member, member], omega, num_order=0, den_order=1)
    unc = uncertainty_from_family([member, member], omega, num_order=0, den_order=1, measured=measured,
                                  measured_errors=eps)
    assert plain.envelope.max() < 1e-3  # identical fits: no spread
    comb, err = combine_measurements(measured, eps)
    ratio = comb / control.frequency_response(unc.nominal, omega).complex.ravel()
    need = np.abs(ratio - 1) + 2 * np.sqrt(2) * err * np.abs(ratio)
    assert np.all(unc.measured_bound >= need * (1 - 1e-9)) and np.all(unc.weight_magnitude >= need)
    with pytest.raises(ValueError, match="shape"):
        uncertainty_from_family([member, member], omega, measured=measured[:, :5], measured_errors=eps)
