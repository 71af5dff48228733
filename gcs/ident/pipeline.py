"""From a log table to an identified model: segments → preprocessing → method → figures.

`identify` is what ``gcs ident`` runs; it is pure (a `LogTable` in, an `IdentResult` out).
Methods:

* ``freq``: composite (conditioned with several inputs) frequency responses and a
  transfer-function fit per input/output pair (CIFER cost; orders ``num/den`` and delay).
* ``bj``: Box–Jenkins per input/output pair on the segment's first 70 %, validated on the
  remaining 30 % (fit %, Theil U).
* ``greybox``: the helicopter attitude/flapping model; needs the lateral and longitudinal
  inputs and the roll and pitch rates, in that order.

Closed loop: with ``instrument`` (one reference signal per input, e.g. the injected
excitation ``SIDD.Targ``) the frequency responses are the joint input–output ones
(:mod:`gcs.ident.frequency`): input and output are both referred to the excitation, which
the turbulence and the sensor noise the loop feeds back do not reach, so the estimate is
not pulled towards the inverse of the controller; and where the loop damps a lightly
damped open-loop mode (a phugoid), the two closed-loop responses are smooth and leak
little. A segment's SIDS band is the excited band of its spectra (windows keep their
main lobe inside it).

Model family and uncertainty (``freq`` with one input and one output, ``bj`` likewise,
and two or more segments, e.g. one chirp per band as the seed paper): every segment
gives its own model, fitted where its measured response is coherent inside its band
(its SIDS band or, without one, the request's band) — that range is the member's band,
and a member whose data are not coherent there on the whole (mean γ² < 0.6) is refused
by name; the family's grid is the request's band, which the members must cover, or
without one what they cover;
the nominal P0 is fitted to the average of the members (each inside its band, no
delay: the delay is folded into the weight) and W2hat bounds both ``|P_i/P0 − 1|`` and
the measured relative error with its error bar (the members' measured responses,
combined by inverse variance, ``|Ĥ/P0 − 1| + 2·√2 ε |Ĥ/P0|``;
:mod:`gcs.ident.uncertainty`). The result goes into the model file's ``uncertainty``
entry, which ``gcs synth`` reads.

Spectral windows: ``windows=None`` is CIFER's default set (`default_windows`);
``"band"`` uses five windows from half the shortest record down to two periods of the
band's lowest frequency, so that every window estimates the whole band. Short windows
smear lightly damped modes (leakage bias of several per cent next to a rotor–body or
phugoid mode on clean data); the band rule trades random error for that bias.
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
from gcs.ident.uncertainty import uncertainty_from_family
from gcs.ident.preprocess import PreprocessOptions, preprocess
from gcs.ident.segments import find_segments
from gcs.ident.tffit import fit_transfer_function

__all__ = ["IdentRequest", "IdentResult", "identify", "band_windows", "METHODS"]

METHODS = ("freq", "bj", "greybox")
_MIN_MEAN_COHERENCE = 0.6
_N_SIGMA = 2.0  # error bar of the measured bound in W2hat (standard deviations of the complex error)


@dataclass(frozen=True)
class IdentRequest:
    """What to identify.

    Attributes
    ----------
    inputs, outputs : tuple of str
        Signal names in the table.
    segment : tuple or None
        User time range ``(t0, t1)`` (s), or a tuple of such ranges (one record each).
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
    windows : tuple of float, str or None
        Spectral window lengths (s); ``"band"`` for the band rule (module docstring);
        None for the default set.
    uncertainty : bool
        With one input, one output and two or more segments, fit one model per segment
        and derive the nominal model and W2hat from the family.
    nominal_orders : tuple of int or None
        (num, den) of the continuous nominal fit; default the member orders (freq) or
        (1, 2) (bj).
    weight_order : int
        Pole/zero pairs of W2hat.
    instrument : tuple of str or None
        Reference signal per input (closed loop: the injected excitation, e.g.
        ``SIDD.Targ``) for the joint input–output estimate; None for the direct one.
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
    windows: tuple | str | None = None
    uncertainty: bool = True
    nominal_orders: tuple | None = None
    weight_order: int = 2
    instrument: tuple | None = None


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
    members: list = field(default_factory=list)
    uncertainty: object = None


def _records(table, request, segments):
    """Per segment: inputs, outputs and (with ``instrument``) references, preprocessed alike."""
    refs = list(request.instrument or ())
    if refs and len(refs) != len(request.inputs):
        raise IdentError(f"{len(refs)} instrument signal(s) for {len(request.inputs)} input(s); give one per input")
    names = list(request.inputs) + list(request.outputs) + refs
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
    n_in, n_out = len(request.inputs), len(request.outputs)
    for i, name in list(enumerate(request.inputs)) + [(n_in + n_out + k, n) for k, n in enumerate(refs)]:
        if max(float(np.std(x[:, i])) for x in recs) <= 1e-9 * max(1.0, max(float(np.abs(x[:, i]).max()) for x in recs)):
            raise NoExcitationError(f"{'input' if i < n_in else 'instrument'} {name!r} does not move in the "
                                    "selected data: no excitation")
    r = [x[:, n_in + n_out:] for x in recs] if refs else None
    return [x[:, :n_in] for x in recs], [x[:, n_in:n_in + n_out] for x in recs], r, dt


def band_windows(record_length: float, band, n: int = 5) -> tuple:
    """Window lengths (s) from half the record down to two periods of ``band[0]`` (rad/s).

    Raises
    ------
    RecordTooShortError
        if half the record does not hold two periods of the band's lowest frequency.
    """
    t_max = 0.5 * float(record_length)
    t_min = 4.0 * np.pi / float(band[0])
    if t_min > t_max * (1 + 1e-9):
        raise RecordTooShortError(f"half the record ({t_max:.3g} s) is shorter than two periods of "
                                  f"{band[0]:.3g} rad/s ({t_min:.3g} s)")
    return tuple(float(v) for v in np.geomspace(t_max, min(t_min, t_max), n))


def _spectral_options(request, band, u, dt, excited=None):
    windows = request.windows
    if isinstance(windows, str):
        if windows != "band":
            raise IdentError(f"unknown window rule {windows!r}; give lengths in s or 'band'")
        if band is None:
            raise IdentError("the 'band' window rule needs a band (from SIDS or --band)")
        windows = band_windows(max(len(x) for x in u) * dt, band)
    return SpectralOptions(band=band, windows=tuple(windows) if windows else None, excited=excited)


def _interp_log(omega_from, values, omega_to):
    ok = np.isfinite(values)
    if not ok.any():
        return np.full(np.shape(omega_to), np.inf)
    return np.interp(np.log(omega_to), np.log(omega_from[ok]), values[ok], left=np.inf, right=np.inf)


def _interp_log_complex(omega_from, values, omega_to):
    """Real and imaginary parts interpolated in log ω; NaN outside the finite points."""
    ok = np.isfinite(values)
    if not ok.any():
        return np.full(np.shape(omega_to), np.nan + 0j)
    x, xo = np.log(omega_to), np.log(omega_from[ok])
    return (np.interp(x, xo, values[ok].real, left=np.nan, right=np.nan)
            + 1j * np.interp(x, xo, values[ok].imag, left=np.nan, right=np.nan))


def _tf_entry(num, den, delay=0.0, dt=None) -> dict:
    return {"num": [float(v) for v in np.ravel(num)], "den": [float(v) for v in np.ravel(den)],
            "delay": float(delay), "dt": dt}


def _family(table, request, segments, band, result, units_in, units_out):
    """One model per segment → nominal + W2hat (SISO ``freq`` or ``bj``)."""
    iname, oname = request.inputs[0], request.outputs[0]
    members, bands, errors, entries = [], [], [], []
    for seg in segments:
        u, y, r, dt = _records(table, request, [seg])
        seg_band = seg.band or band
        if seg_band is None:
            raise IdentError("a model family needs each segment's band (SIDS) or --band")
        opts = _spectral_options(request, seg_band, u, dt, excited=seg.band)
        fr = frequency_responses(u, y, dt, input_names=request.inputs, output_names=request.outputs,
                                 input_units=units_in, output_units=units_out, options=opts,
                                 instruments=r)[(iname, oname)]
        inside = fr.good() & (fr.omega >= seg_band[0] * (1 - 1e-9)) & (fr.omega <= seg_band[1] * (1 + 1e-9))
        own = (float(fr.omega[inside][0]), float(fr.omega[inside][-1])) if inside.any() else seg_band
        # a member is a model only where its data are coherent on the whole, not at a few
        # scattered frequencies
        if np.count_nonzero(inside) < 5 or fr.mean_coherence(own) < _MIN_MEAN_COHERENCE:
            raise LowCoherenceError(f"segment {seg.t0:.2f}-{seg.t1:.2f} s: {oname}/{iname} is coherent (γ² ≥ 0.6) "
                                    f"at {np.count_nonzero(inside)} frequencies of its band, mean γ² "
                                    f"{fr.mean_coherence(own):.2f} there; excite harder or longer")
        seg_band = own
        if request.method == "freq":
            num, den = request.orders or (0, 2)
            m = fit_transfer_function(fr, num, den, delay=request.delay, band=seg_band)
            entries.append(dict(_tf_entry(m.num, m.den, m.delay), band_rad_s=list(seg_band), J=m.cost,
                                segment=[seg.t0, seg.t1]))
        else:
            orders = request.orders or (2, 1, 1, 2, 1)
            m = bj(u[0][:, 0], y[0][:, 0], *orders, dt=dt).to_control()
            entries.append(dict(_tf_entry(np.ravel(m.num[0][0]), np.ravel(m.den[0][0]), 0.0, dt),
                                band_rad_s=list(seg_band), segment=[seg.t0, seg.t1]))
        members.append(m)
        bands.append(tuple(seg_band))
        errors.append(fr)
    # the user's band must be covered; without one, what the members cover (a SIDS band's
    # own edges are not estimated: windows keep their main lobe inside it)
    lo = request.band[0] if request.band else min(b[0] for b in bands)
    hi = request.band[1] if request.band else max(b[1] for b in bands)
    omega = np.geomspace(lo, hi, 60)
    measured = np.array([_interp_log_complex(fr.omega, np.where(fr.good(), fr.response, np.nan), omega)
                         for fr in errors])
    eps = np.array([_interp_log(fr.omega, np.where(fr.good(), fr.random_error, np.nan), omega) for fr in errors])
    if request.nominal_orders:
        n_num, n_den = request.nominal_orders
    elif request.method == "freq":
        n_num, n_den = request.orders or (0, 2)
    else:
        n_num, n_den = 1, 2
    try:
        unc = uncertainty_from_family(members, omega, num_order=n_num, den_order=n_den, bands=bands,
                                      measured=measured, measured_errors=eps, weight_order=request.weight_order,
                                      n_sigma=_N_SIGMA)
    except ValueError as exc:  # a frequency no member covers
        raise IdentError(f"model family: {exc}") from None
    result.members = members
    result.uncertainty = unc
    return {"nominal": _tf_entry(np.ravel(unc.nominal.num[0][0]), np.ravel(unc.nominal.den[0][0]), unc.nominal_delay),
            "weight": _tf_entry(np.ravel(unc.weight.num[0][0]), np.ravel(unc.weight.den[0][0])),
            "input": iname, "output": oname, "nominal_method": unc.nominal_method,
            "omega": unc.omega, "envelope": unc.envelope, "weight_magnitude": unc.weight_magnitude,
            "margin": unc.margin, "stable": unc.stable, "minimum_phase": unc.minimum_phase,
            "measured_bound": unc.measured_bound, "members": entries, "n_sigma": _N_SIGMA,
            "estimate": "joint input-output" if request.instrument else "direct"}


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
    u, y, r, dt = _records(table, request, segments)
    # Each segment must hold two windows of two periods of its own band's lowest frequency
    # (segments of a multi-band family have their own SIDS bands); the pooled band needs
    # that of the longest.
    for seg, x in zip(segments, u):
        own = seg.band if (seg.band and len(segments) > 1) else band
        if own is not None and len(x) * dt < 4 * 2 * np.pi / own[0]:
            raise RecordTooShortError(f"segment {seg.t0:.2f}-{seg.t1:.2f} s of {len(x) * dt:.3g} s is too short for "
                                      f"{own[0]:.3g} rad/s; it needs at least {4 * 2 * np.pi / own[0]:.3g} s "
                                      "(two windows of two periods)")
    longest = max(len(x) for x in u) * dt
    if band is not None and longest < 4 * 2 * np.pi / band[0]:
        raise RecordTooShortError(f"the longest segment ({longest:.3g} s) is too short for {band[0]:.3g} rad/s; "
                                  f"it needs at least {4 * 2 * np.pi / band[0]:.3g} s (two windows of two periods)")
    result = IdentResult(request, table.source, segments, dt, records=list(zip(u, y)))
    units_in = tuple(table.unit(n) for n in request.inputs)
    units_out = tuple(table.unit(n) for n in request.outputs)
    if request.method in ("freq", "greybox"):
        excited = None
        if all(s.band for s in segments):
            excited = (min(s.band[0] for s in segments), max(s.band[1] for s in segments))
        result.responses = frequency_responses(u, y, dt, input_names=request.inputs, output_names=request.outputs,
                                               input_units=units_in, output_units=units_out,
                                               options=_spectral_options(request, band, u, dt, excited),
                                               instruments=r)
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
    if (request.uncertainty and request.method in ("freq", "bj") and len(segments) >= 2
            and len(request.inputs) == 1 and len(request.outputs) == 1):
        model.uncertainty = _family(table, request, segments, band, result, units_in, units_out)
        model.figures["W2hat_margin"] = model.uncertainty["margin"]
    model.figures["warnings"] = list(result.warnings)
    model.provenance = {"log": table.source, "format": table.format, "method": request.method,
                        "segments": [[s.t0, s.t1, s.source] for s in segments],
                        "band_rad_s": list(band) if band else None, "sample_time": dt}
    result.model = model
    return result
