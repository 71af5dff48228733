"""Benchmark: 10 minutes of 100 Hz data through the identification pipeline.

Frequency responses (5 windows, composite) + a transfer-function fit + a Box–Jenkins fit,
timed, next to SIPPY's BJ on the same data (speed ratio and coefficient errors). The data
come from a known BJ system driven by a repeated exponential sweep plus white noise, so
the errors are against the truth. The last line printed is one JSON object.

Run: ``.venv/bin/python bench/ident_pipeline.py [--no-sippy]``
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import scipy.signal

from gcs.ident.frequency import SpectralOptions, frequency_responses
from gcs.ident.polynomial import bj
from gcs.ident.tffit import fit_transfer_function

__all__ = ["main", "make_data"]

RATE = 100.0
DURATION = 600.0
B, C, D, F = [0.05, 0.03], [1.0, 0.5], [1.0, -0.8], [1.0, -1.6, 0.7]  # stable, ζ≈0.2 resonance


def make_data(seed=0):
    """u, y of the known BJ system (10 min at 100 Hz)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(DURATION * RATE)) / RATE
    period = 60.0
    tau = t % period
    w0, w1 = 2 * np.pi * 0.05, 2 * np.pi * 10.0
    k = np.log(w1 / w0)
    sweep = np.sin(w0 * period / k * (np.exp(k * tau / period) - 1))
    u = sweep + 0.3 * rng.standard_normal(t.size)
    y = scipy.signal.lfilter([0.0] + B, F, u) + scipy.signal.lfilter(C, D, 0.02 * rng.standard_normal(t.size))
    return u, y


def _err(b, c, d, f):
    truth = np.concatenate([B, C[1:], D[1:], F[1:]])
    est = np.concatenate([b, c[1:], d[1:], f[1:]])
    return float(np.max(np.abs(est - truth) / np.abs(truth)))


def main(argv=None):
    """Run the benchmark; prints a JSON line last and returns the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-sippy", action="store_true", help="skip the SIPPY comparison")
    ap.add_argument("--sippy-samples", type=int, default=12000,
                    help="samples given to both BJ fits for the comparison (SIPPY needs ~3 min for all 60000)")
    args = ap.parse_args(argv)
    u, y = make_data()
    dt = 1.0 / RATE
    t0 = time.perf_counter()
    fr = frequency_responses(u, y, dt, options=SpectralOptions(band=(0.5, 60.0)))[("u0", "y0")]
    t1 = time.perf_counter()
    fit = fit_transfer_function(fr, 1, 2, delay=True, band=(0.5, 60.0))
    t2 = time.perf_counter()
    model = bj(u, y, 2, 1, 1, 2, 1, dt=dt)
    t3 = time.perf_counter()
    out = {"samples": int(u.size), "freq_s": t1 - t0, "tffit_s": t2 - t1, "bj_s": t3 - t2, "total_s": t3 - t0,
           "tf_J": fit.cost, "bj_max_rel_err": _err(model.b, model.c, model.d, model.f)}
    if not args.no_sippy:
        from sippy_unipi import system_identification

        n = min(args.sippy_samples, u.size)
        o0 = time.perf_counter()
        ours = bj(u[:n], y[:n], 2, 1, 1, 2, 1, dt=dt)
        o1 = time.perf_counter()
        s0 = time.perf_counter()
        ref = system_identification(y[:n].copy(), u[:n].copy(), "BJ", BJ_orders=[2, 1, 1, 2, 1])
        s1 = time.perf_counter()
        num = np.array(ref.NUMERATOR[0][0], float)
        den = np.trim_zeros(np.array(ref.DENOMINATOR[0][0], float), "b")
        nk = int(np.argmax(np.abs(num) > 0))
        b = np.trim_zeros(num[nk:], "b")
        c = np.array(ref.NUMERATOR_H[0][0], float)
        d = np.array(ref.DENOMINATOR_H[0][0], float)
        out.update(compare_samples=n, ours_bj_compare_s=o1 - o0, sippy_bj_s=s1 - s0,
                   sippy_over_ours_bj=(s1 - s0) / (o1 - o0),
                   ours_bj_compare_max_rel_err=_err(ours.b, ours.c, ours.d, ours.f),
                   sippy_bj_max_rel_err=_err(b, c, d, den) if b.size == 2 and den.size == 3 else None)
    for k, v in out.items():
        print(f"{k:22s} {v}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
