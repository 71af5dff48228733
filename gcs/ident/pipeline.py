"""From a log table to an identified model: segments → preprocessing → method → figures.

`identify` is what ``gcs ident`` runs; it is pure (a `LogTable` in, an `IdentResult` out).
Methods:

* ``freq``: composite (conditioned with several inputs) frequency responses and a
  transfer-function fit per input/output pair (CIFER cost; orders ``num/den`` and delay).
* ``bj``: Box–Jenkins per input/output pair on the segment's first 70 %, validated on the
  remaining 30 % (fit %, Theil U).
* ``greybox``: the helicopter attitude/flapping model; needs the lateral and longitudinal
  inputs and the roll and pitch rates, in that order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gcs.ident.errors import IdentError, LowCoherenceError, NoExcitationError, RecordTooShortError
from gcs.ident.frequency import SpectralOptions, frequency_responses
from gcs.ident.greybox import (fit_frequency, helicopter_attitude_model, helicopter_start_values,
                               model_state_space)
from gcs.ident.model_file import ModelFile, TransferFunctionEntry
from gcs.ident.polynomial import bj, fit_percent, theil_u
from gcs.ident.preprocess import PreprocessOptions, preprocess
from gcs.ident.segments import find_segments
from gcs.ident.tffit import fit_transfer_function

__all__ = ["IdentRequest", "IdentResult", "identify", "METHODS"]

METHODS = ("freq", "bj", "greybox")
_MIN_MEAN_COHERENCE = 0.6


@dataclass(frozen=True)
class IdentRequest:
    """What to identify.

    Attributes
    ----------
    inputs, outputs : tuple of str
        Signal names in the table.
    segment : tuple of float or None
        User time range (s).
    band : tuple of float or None
        Band (rad/s); default from SIDS or the coherent range.
    method : str
        One of `METHODS`.
    orders : tuple
        ``freq``: (num, den); ``bj``: (nb, nc, nd, nf, nk).
    delay : bool
        Fit a time delay (freq, greybox).
    rate_hz : float or None
        Analysis rate after decimation (default 100 Hz or the log's rate if lower).
    cutoff_hz : float or None
        Zero-phase low-pass applied to inputs and outputs alike.
    actuator : tuple or None
        Known (ωn, ζ) servo model for greybox.
    """

    inputs: tuple
    outputs: tuple
    segment: tuple | None = None
    band: tuple | None = None
    method: str = "freq"
    orders: tuple = ()
    delay: bool = True
    rate_hz: float | None = 100.0
    cutoff_hz: float | None = None
    actuator: tuple | None = None


@dataclass
class IdentResult:
    """Everything `identify` found (the report and the model file are written from it)."""

    request: IdentRequest
    source: str
    segments: list
    dt: float
    responses: dict = field(default_factory=dict)
    tf_fits: dict = field(default_factory=dict)
    polynomial: dict = field(default_factory=dict)
    greybox: object = None
    validation: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    records: list = field(default_factory=list)
    model: ModelFile | None = None


def _records(table, request, segments):
    names = list(request.inputs) + list(request.outputs)
    for n in names:
        table[n]  # raises MissingFieldError naming it
    recs, dt = [], None
    for seg in segments:
        rec = table.resample(names, rate_hz=None, t0=seg.t0, t1=seg.t1)
        rate = 1.0 / rec.dt
        target = request.rate_hz if request.rate_hz and request.rate_hz < rate * 0.99 else None
        opts = PreprocessOptions(cutoff_hz=request.cutoff_hz, decimate_to_hz=target)
        t, x, dt_i, _ = preprocess(rec.time, rec.values, opts)
        if dt is not None and abs(dt_i - dt) > 1e-9 * dt:
            raise IdentError("segments have different sample rates; resample the log to one rate")
        dt = dt_i
        recs.append(x)
    n_in = len(request.inputs)
    for i, name in enumerate(request.inputs):
        if max(float(np.std(x[:, i])) for x in recs) <= 1e-9 * max(1.0, max(float(np.abs(x[:, i]).max()) for x in recs)):
            raise NoExcitationError(f"input {name!r} does not move in the selected data: no excitation")
    return [x[:, :n_in] for x in recs], [x[:, n_in:] for x in recs], dt


def identify(table, request: IdentRequest) -> IdentResult:
    """Run the identification the request describes on ``table``.

    Raises
    ------
    IdentError
        (a subclass naming the problem) for missing signals, no excitation, records too
        short for the band, NaNs or time jumps, too little coherence, failed fits.
    """
    if request.method not in METHODS:
        raise IdentError(f"unknown method {request.method!r}; choose one of {', '.join(METHODS)}")
    segments = find_segments(table, request.inputs[0], user_range=request.segment)
    band = request.band or next((s.band for s in segments if s.band), None)
    u, y, dt = _records(table, request, segments)
    shortest = min(len(x) for x in u) * dt
    if band is not None and shortest < 2.0 * 2 * np.pi / band[0] * 2:
        raise RecordTooShortError(f"segment of {shortest:.3g} s is too short for {band[0]:.3g} rad/s; "
                                  f"it needs at least {4 * 2 * np.pi / band[0]:.3g} s (two windows of two periods)")
    result = IdentResult(request, table.source, segments, dt, records=list(zip(u, y)))
    units_in = tuple(table.unit(n) for n in request.inputs)
    units_out = tuple(table.unit(n) for n in request.outputs)
    if request.method in ("freq", "greybox"):
        result.responses = frequency_responses(u, y, dt, input_names=request.inputs, output_names=request.outputs,
                                               input_units=units_in, output_units=units_out,
                                               options=SpectralOptions(band=band))
        for key, fr in result.responses.items():
            mc = fr.mean_coherence(band)
            if mc < _MIN_MEAN_COHERENCE:
                result.warnings.append(f"low coherence: {key[1]}/{key[0]} mean γ² = {mc:.2f} in the band")
    model = ModelFile(inputs=[{"name": n, "unit": un} for n, un in zip(request.inputs, units_in)],
                      outputs=[{"name": n, "unit": un} for n, un in zip(request.outputs, units_out)])
    if request.method == "freq":
        num, den = request.orders or (0, 2)
        for key, fr in result.responses.items():
            try:
                fit = fit_transfer_function(fr, num, den, delay=request.delay, band=band)
            except LowCoherenceError as exc:
                if len(request.inputs) == 1:
                    raise
                result.warnings.append(f"not fitted: {exc}")
                continue
            result.tf_fits[key] = fit
            model.transfer_functions.append(TransferFunctionEntry(key[0], key[1], fit.num.tolist(),
                                                                  fit.den.tolist(), fit.delay))
        if not result.tf_fits:
            raise LowCoherenceError("no input/output pair has enough coherence for a transfer-function fit")
        model.figures = {"J": {f"{k[1]}/{k[0]}": f.cost for k, f in result.tf_fits.items()},
                         "J_avg": float(np.mean([f.cost for f in result.tf_fits.values()]))}
    elif request.method == "bj":
        orders = request.orders or (2, 1, 1, 2, 1)
        figures = {}
        for i, iname in enumerate(request.inputs):
            for j, oname in enumerate(request.outputs):
                uu = np.concatenate([x[:, i] for x in u])
                yy = np.concatenate([x[:, j] for x in y])
                n_est = int(0.7 * uu.size)
                m = bj(uu[:n_est], yy[:n_est], *orders, dt=dt)
                y_hat = m.simulate(uu)[n_est:]
                fp, tu = fit_percent(yy[n_est:], y_hat), theil_u(yy[n_est:], y_hat)
                result.polynomial[(iname, oname)] = m
                result.validation[(iname, oname)] = {"fit_percent": fp, "theil_u": tu}
                g = m.to_control()
                model.transfer_functions.append(TransferFunctionEntry(iname, oname, np.ravel(g.num[0][0]).tolist(),
                                                                      np.ravel(g.den[0][0]).tolist(), 0.0, dt))
                figures[f"{oname}/{iname}"] = {"fit_percent": fp, "theil_u": tu, "orders": list(m.orders)}
        model.figures = {"validation": figures}
    else:
        if len(request.inputs) != 2 or len(request.outputs) != 2:
            raise IdentError("greybox needs --input LAT,LON and --output P,Q (two of each, in that order)")
        mapping = {(request.inputs[a], request.outputs[b]): (("lat", "lon")[a], ("p", "q")[b])
                   for a in range(2) for b in range(2)}
        resp = {mapping[k]: v for k, v in result.responses.items()}
        start = helicopter_start_values(resp, actuator=request.actuator, band=band)
        gm = helicopter_attitude_model(velocity_states=True, delay=request.delay, actuator=request.actuator,
                                       initial=start, fixed={"Las": 0.0, "Mbs": 0.0, "Xu": 0.0, "Yv": 0.0})
        fit = fit_frequency(gm, resp, band=band)
        result.greybox = fit
        a, b, c, d, states = model_state_space(fit.model, fit.values)
        model.state_space = {"A": a, "B": b, "C": c, "D": d, "states": list(states), "dt": None,
                             "delay": fit.values.get("delay", 0.0)}
        model.parameters = {n: {"value": fit.values[n], "unit": next(p.unit for p in gm.parameters if p.name == n),
                                "cramer_rao": fit.cramer_rao.get(n), "cramer_rao_percent": fit.cramer_rao_percent.get(n),
                                "insensitivity_percent": fit.insensitivity_percent.get(n)}
                            for n in fit.values}
        model.figures = {"J": {k: v for k, v in fit.cost.items() if k != "J_avg"}, "J_avg": fit.j_avg}
        result.warnings += [f"skipped: {s}" for s in fit.skipped]
    model.figures["warnings"] = list(result.warnings)
    model.provenance = {"log": table.source, "format": table.format, "method": request.method,
                        "segments": [[s.t0, s.t1, s.source] for s in segments],
                        "band_rad_s": list(band) if band else None, "sample_time": dt}
    result.model = model
    return result
