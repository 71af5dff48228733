"""Nominal model and multiplicative weight from a perturbed family."""

import control
import numpy as np

from gcs.ident.uncertainty import family_responses, relative_errors, uncertainty_from_family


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
