"""Grey-box helicopter identification against the simulator's truth."""

import numpy as np
import pytest

from gcs.ident.greybox import (fit_frequency, fit_time, helicopter_attitude_model, helicopter_start_values,
                               simulate)
from gcs.ident.polynomial import theil_u
from tests.gcs.ident.conftest import BAND
from tests.gcs.ident.heli_data import TRUTH

pytestmark = pytest.mark.timeout(120)

ACTUATOR = (TRUTH.servo_wn, TRUTH.servo_zeta)  # a servo bench test gives these
KEY = ("Lbs", "Mas", "tau", "Alon", "Blat")
FIXED = {"Las": 0.0, "Mbs": 0.0, "Xu": 0.0, "Yv": 0.0}


@pytest.fixture(scope="module")
def freq_fit(heli_responses):
    start = helicopter_start_values(heli_responses, actuator=ACTUATOR, band=BAND)
    model = helicopter_attitude_model(velocity_states=True, actuator=ACTUATOR, initial=start, fixed=FIXED)
    return fit_frequency(model, heli_responses, band=BAND)


def test_frequency_fit_recovers_the_flapping_parameters(freq_fit):
    for name in KEY:
        truth = getattr(TRUTH, name)
        err = freq_fit.values[name] - truth
        assert abs(err) < 0.10 * abs(truth), name
        # CR bounds are 1σ; CIFER practice takes twice that as the covering bound.
        assert abs(err) <= 2.0 * freq_fit.cramer_rao[name], (name, err, freq_fit.cramer_rao[name])
        assert freq_fit.insensitivity_percent[name] <= freq_fit.cramer_rao_percent[name] + 1e-9


def test_frequency_fit_cost_is_acceptable(freq_fit):
    assert freq_fit.j_avg < 50
    assert freq_fit.cost["p/lat"] < 50 and freq_fit.cost["q/lon"] < 50


def test_doublet_validation_theil_u(freq_fit, heli_records):
    _, x, dt = heli_records["doublet"]
    y_hat = simulate(freq_fit.model, freq_fit.values, x[:, :2], dt)
    for k in range(2):
        assert theil_u(x[:, 2 + k], y_hat[:, k]) < 0.25


def test_time_domain_output_error_refines_within_bounds(freq_fit, heli_records):
    _, xr, dt = heli_records["roll"]
    _, xp, _ = heli_records["pitch"]
    model = helicopter_attitude_model(velocity_states=False, actuator=ACTUATOR, delay=False).with_values(freq_fit.values)
    fit = fit_time(model, [xr[:, :2], xp[:, :2]], [xr[:, 2:], xp[:, 2:]], dt)
    for name in ("Lbs", "Mas", "Blat", "Alon"):
        truth = getattr(TRUTH, name)
        assert abs(fit.values[name] - truth) < 0.15 * abs(truth), name
    assert set(fit.cramer_rao) == set(model.free_names)


def test_start_values_from_decoupled_fits_are_close(heli_responses):
    start = helicopter_start_values(heli_responses, actuator=ACTUATOR, band=BAND)
    assert abs(start["Lbs"] / TRUTH.Lbs - 1) < 0.2
    assert abs(start["Mas"] / TRUTH.Mas - 1) < 0.2
    assert np.isfinite(start["tau"])
