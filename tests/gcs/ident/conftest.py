"""Simulated helicopter sweeps and doublets, generated once per session."""

import numpy as np
import pytest

from gcs.ident.preprocess import PreprocessOptions, preprocess
from tests.gcs.ident.heli_data import DT, doublet, fly, log_sweep

SWEEP_S = 40.0
SWEEP_HZ = (0.3, 6.0)
BAND = (2.0, 30.0)  # rad/s: inside the sweep, above the attitude-hold loop


def _prepare(rec, trim="mean", detrend=True):
    data = np.column_stack([rec.lat, rec.lon, rec.p, rec.q])
    t, x, dt, _ = preprocess(rec.time, data, PreprocessOptions(trim=trim, detrend=detrend, cutoff_hz=10.0,
                                                               decimate_to_hz=100.0))
    return t, x, dt


@pytest.fixture(scope="session")
def heli_flights():
    t = np.arange(int(SWEEP_S / DT)) * DT
    sweep = log_sweep(t, *SWEEP_HZ, SWEEP_S, 0.1)
    zero = np.zeros_like(t)
    roll = fly(sweep, zero, seed=11)
    pitch = fly(zero, sweep, seed=12)
    td = np.arange(int(10.0 / DT)) * DT
    dbl = fly(doublet(td, 1.0, 0.5, 0.1), doublet(td, 5.0, 0.5, 0.1), seed=13)
    return {"roll": roll, "pitch": pitch, "doublet": dbl}


@pytest.fixture(scope="session")
def heli_records(heli_flights):
    out = {}
    for k, rec in heli_flights.items():
        if k == "doublet":
            out[k] = _prepare(rec, trim="initial", detrend=False)
        else:
            out[k] = _prepare(rec)
    return out


@pytest.fixture(scope="session")
def heli_responses(heli_records):
    from gcs.ident.frequency import frequency_responses
    recs = [heli_records["roll"][1], heli_records["pitch"][1]]
    dt = heli_records["roll"][2]
    return frequency_responses([x[:, :2] for x in recs], [x[:, 2:] for x in recs], dt,
                               input_names=("lat", "lon"), output_names=("p", "q"),
                               input_units=("stick", "stick"), output_units=("rad/s", "rad/s"))
