"""Frequency responses with coherence from windowed, overlapped segments (CIFER practice).

For each window length the records are cut into Hann-windowed segments (overlap 80 % by
default, each segment's mean removed); the discrete Fourier transform of every segment is
evaluated directly at the analysis frequencies (a chirp-z/zoom transform: any grid, here
log-spaced), and auto/cross spectra are averaged over all segments of all records. Records
of separate test points (a roll sweep and a pitch sweep) are pooled, as CIFER concatenates
runs.

With several inputs the response matrix solves ``G_xx H = G_xy`` at each frequency; the
conditioned (partial) spectra of input i with the other inputs removed,
``G_ii·r = G_ii − G_ir G_rr⁻¹ G_ri`` and likewise ``G_iy·r``, ``G_yy·r``, give the same
response ``G_iy·r / G_ii·r`` and its partial coherence ``|G_iy·r|² / (G_ii·r G_yy·r)``
(Bendat & Piersol ch. 7). Random error of the magnitude (1σ, relative)::

    ε_r ≈ √(1 − γ²) / (|γ| √(2 n_d))

with ``n_d`` the number of independent averages (less the number of conditioned-out
inputs). Overlapped Hann segments are not independent: ``n_d`` is Welch's equivalent
number (`effective_averages`; 80 % overlap counts about 0.44 per segment), so the error
is not understated by the overlap.

Closed loop, joint input–output (instrumental) estimate: with feedback the measured
input carries the loop's response to the noise and disturbances, and ``G_xx⁻¹ G_xy`` is
biased towards the inverse of the controller wherever they dominate. Given reference
signals ``r`` (one per input; the injected excitation, ``SIDD.Targ``), which the noise
does not reach, ``G_rx H = G_ry`` is solved instead: both the input and the output are
responses to the reference, and their ratio is the plant whatever the loop does.
With the residual ``v = y − Hᵀx`` (spectrum ``G_vv``) the estimate's covariance is
``G_rx⁻¹ G_rr G_rx⁻ᴴ G_vv / n_d``, so ε_r = √(var/2)/|H|, and the coherence reported is
the equivalent one, ``γ² = 1/(1 + 2 n_d ε_r²)`` (the ordinary coherence when ``r = x``):
it is low where the reference reaches the input weakly or the noise is strong.

The composite merges the window lengths frequency by frequency: only windows whose Hann
main lobe (half-width ``4π/T_win``, two bins) lies inside the excited band take part —
by default the band is everything above 0, so a window must hold at least two periods
(``ω ≥ 4π/T_win``); given the excitation's band (a chirp's start and stop frequencies),
also ``ω − ω_start ≥ 4π/T_win`` and ``ω_stop − ω ≥ 4π/T_win``, because next to an edge of
the input spectrum the lobe averages the response over one side only (a bias of 5–10 %
at a chirp's own start frequency, on noise-free data, whatever the window). Each window
is weighted by ``1/ε_r²``; the composite
coherence is the weighted mean and its random error the smallest of the windows' (the
windows reuse the same data, so their errors are not independent and cannot be pooled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from gcs.ident.errors import BadSamplesError, NoExcitationError, RecordTooShortError

__all__ = [
    "FrequencyResponse",
    "SpectralOptions",
    "random_error",
    "effective_averages",
    "default_windows",
    "log_frequency_grid",
    "spectral_matrices",
    "frequency_responses",
]

_MIN_CYCLES = 2.0  # a window must hold this many periods of a frequency to estimate it
_MIN_AVERAGES = 3  # fewer segments than this give no usable coherence


@dataclass(frozen=True)
class FrequencyResponse:
    """One input → output frequency response with its quality figures.

    Attributes
    ----------
    omega : ndarray
        Frequencies (rad/s), increasing.
    response : ndarray of complex
        Output/input at each frequency (NaN where no window could estimate it).
    coherence : ndarray
        γ² (ordinary for one input, partial for conditioned responses), 0…1.
    random_error : ndarray
        ε_r, 1σ relative magnitude error (inf where the coherence is zero).
    averages : ndarray of int
        Segments averaged at each frequency (the best window's count for a composite).
    input_name, output_name : str
    input_unit, output_unit : str
    kind : str
        ``"siso"``, ``"conditioned"`` (multi-input) or ``"composite"``/``"composite-conditioned"``/
        ``"composite-instrumental"`` (joint input–output, referred to the excitation).
    windows : tuple of float
        Window lengths (s) the estimate is made of.
    """

    omega: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    random_error: np.ndarray
    averages: np.ndarray
    input_name: str = "u"
    output_name: str = "y"
    input_unit: str = ""
    output_unit: str = ""
    kind: str = "siso"
    windows: tuple = ()

    @property
    def magnitude_db(self) -> np.ndarray:
        """20 log10 |H| (dB)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase (deg), unwrapped along frequency over the valid points."""
        ph = np.full(self.omega.shape, np.nan)
        ok = np.isfinite(self.response)
        if ok.any():
            ph[ok] = np.degrees(np.unwrap(np.angle(self.response[ok])))
        return ph

    def good(self, min_coherence: float = 0.6) -> np.ndarray:
        """Mask of the points with a finite response and γ² ≥ ``min_coherence``."""
        return np.isfinite(self.response) & (self.coherence >= min_coherence)

    def mean_coherence(self, band=None) -> float:
        """Mean γ² over ``band`` (rad/s pair) or the whole grid, valid points only."""
        ok = np.isfinite(self.response)
        if band is not None:
            ok &= (self.omega >= band[0]) & (self.omega <= band[1])
        return float(np.mean(self.coherence[ok])) if ok.any() else 0.0


@dataclass(frozen=True)
class SpectralOptions:
    """How the spectra are estimated.

    Attributes
    ----------
    windows : tuple of float or None
        Window lengths (s); None picks five from the record length and band
        (:func:`default_windows`).
    overlap : float
        Fraction of a window shared by consecutive segments (0…0.95).
    n_freq : int
        Points of the log-spaced analysis grid.
    band : tuple of float or None
        Analysis band (rad/s); None spans what the windows and the sample rate allow.
    excited : tuple of float or None
        Band the input was excited in (rad/s, e.g. a chirp's SIDS band): each window
        estimates only the frequencies its main lobe keeps inside it (module docstring).
    """

    windows: tuple | None = None
    overlap: float = 0.8
    n_freq: int = 120
    band: tuple | None = None
    excited: tuple | None = None


def random_error(coherence, averages) -> np.ndarray:
    """Normalised random error ε_r = √(1−γ²)/(|γ|√(2 n_d)) of a frequency response.

    Parameters
    ----------
    coherence : array_like
        γ² (0…1).
    averages : array_like
        Number of averaged segments n_d.

    Returns
    -------
    ndarray
        ε_r (inf where γ² = 0).
    """
    g2 = np.clip(np.asarray(coherence, dtype=float), 0.0, 1.0)
    nd = np.maximum(np.asarray(averages, dtype=float), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(g2 > 0, np.sqrt(1.0 - g2) / (np.sqrt(g2) * np.sqrt(2.0 * nd)), np.inf)


def effective_averages(record_samples, window_samples: int, step: int) -> float:
    """Welch's equivalent number of independent averages of overlapped Hann segments.

    For K segments of m samples every ``step`` samples, the variance of the averaged
    spectrum is that of ``K / (1 + 2 Σ_l (1 − l/K) ρ_l²)`` independent ones, with
    ``ρ_l = Σ w_n w_(n+l·step) / Σ w_n²`` the window's overlap correlation (Welch 1967).

    Parameters
    ----------
    record_samples : sequence of int
        Length of each record (records shorter than a window give nothing).
    window_samples, step : int

    Returns
    -------
    float
        The equivalent number, summed over the records.
    """
    m = int(window_samples)
    w = np.hanning(m)
    e = float(w @ w)
    total = 0.0
    for n in record_samples:
        starts = _segment_starts(int(n), m, int(step))
        k = starts.size
        if k == 0:
            continue
        lags = np.arange(1, k)
        shifts = starts[lags] - starts[0]  # evenly spread: the l-th neighbour is this far away
        rho = np.array([w[:m - d] @ w[d:] / e if d < m else 0.0 for d in shifts[shifts < m]])
        rho = np.concatenate([rho, np.zeros(lags.size - rho.size)])
        total += k / (1.0 + 2.0 * np.sum((1.0 - lags / k) * rho ** 2))
    return float(total)


def _segment_starts(n: int, m: int, step: int) -> np.ndarray:
    """First samples of the segments of a record: from its first sample to its last, spread
    evenly at no more than ``step`` apart (a plain stride can leave up to a step unused at
    the end, where a sweep passes its top frequencies)."""
    if n < m:
        return np.zeros(0, int)
    k = -(-(n - m) // step) + 1
    return np.round(np.linspace(0, n - m, k)).astype(int)


def log_frequency_grid(lo: float, hi: float, n: int = 120) -> np.ndarray:
    """``n`` log-spaced frequencies from ``lo`` to ``hi`` (rad/s)."""
    if not (0 < lo < hi):
        raise RecordTooShortError(f"empty frequency band {lo:.3g}…{hi:.3g} rad/s")
    return np.geomspace(lo, hi, int(n))


def default_windows(record_length: float, dt: float, band=None, n: int = 5) -> tuple:
    """CIFER-style window set: ``n`` lengths, log-spaced, longest half the shortest record.

    Parameters
    ----------
    record_length : float
        Shortest record (s).
    dt : float
        Sample interval (s).
    band : tuple of float, optional
        Band of interest (rad/s): the shortest window still holds two periods of its top.
    n : int
        Number of windows.

    Returns
    -------
    tuple of float
        Window lengths (s), longest first.
    """
    t_max = 0.5 * record_length
    t_min = max(t_max / 8.0, 64 * dt)
    if band is not None:
        t_min = max(t_min, min(t_max / 2.0, _MIN_CYCLES * 2 * np.pi / band[1]))
    if t_min >= t_max:
        return (float(t_max),)
    return tuple(float(v) for v in np.geomspace(t_max, t_min, n))


def _as_records(data, n_cols, what):
    """A list of 2-D float arrays (samples × channels) from one array or a list of them."""
    if isinstance(data, np.ndarray) or not isinstance(data, (list, tuple)):
        data = [data]
    out = []
    for rec in data:
        arr = np.asarray(rec, dtype=float)
        if arr.ndim == 1:
            arr = arr[:, None]
        if n_cols is not None and arr.shape[1] != n_cols:
            raise ValueError(f"{what}: expected {n_cols} channels, got {arr.shape[1]}")
        if not np.all(np.isfinite(arr)):
            raise BadSamplesError(f"{what} holds NaN or infinite samples; clean or trim the record first")
        out.append(arr)
    return out


def spectral_matrices(inputs, outputs, dt: float, omega, window: float, overlap: float = 0.8):
    """Averaged auto/cross spectra of one window length, pooled over records.

    Parameters
    ----------
    inputs, outputs : array (n, n_in) / (n, n_out), or lists of them (one per record)
    dt : float
        Sample interval (s).
    omega : array
        Analysis frequencies (rad/s).
    window : float
        Window length (s).
    overlap : float
        Overlap fraction.

    Returns
    -------
    gxx : ndarray (n_w, n_in, n_in)
    gxy : ndarray (n_w, n_in, n_out)
    gyy : ndarray (n_w, n_out) real
    n_segments : int
        Segments averaged.

    Raises
    ------
    RecordTooShortError
        if no record is as long as the window.
    """
    xs = _as_records(inputs, None, "inputs")
    ys = _as_records(outputs, None, "outputs")
    if len(xs) != len(ys):
        raise ValueError("inputs and outputs must have the same number of records")
    m = int(round(window / dt))
    step = max(1, int(round(m * (1.0 - overlap))))
    omega = np.asarray(omega, dtype=float)
    hann = np.hanning(m)
    # DFT at arbitrary frequencies (zoom transform); scaling gives one-sided PSD units.
    kernel = hann[:, None] * np.exp(-1j * np.outer(np.arange(m) * dt, omega))
    scale = 2.0 * dt / np.sum(hann ** 2)
    n_in, n_out = xs[0].shape[1], ys[0].shape[1]
    gxx = np.zeros((omega.size, n_in, n_in), complex)
    gxy = np.zeros((omega.size, n_in, n_out), complex)
    gyy = np.zeros((omega.size, n_out))
    count = 0
    for x, y in zip(xs, ys):
        if x.shape[0] != y.shape[0]:
            raise ValueError("inputs and outputs of a record must have the same length")
        if x.shape[0] < m:
            continue
        both = np.concatenate([x, y], axis=1)
        seg = sliding_window_view(both, m, axis=0)[_segment_starts(x.shape[0], m, step)]  # (n_seg, channels, m)
        seg = seg - seg.mean(axis=2, keepdims=True)
        f = seg @ kernel  # (n_seg, channels, n_w)
        fx, fy = f[:, :n_in, :], f[:, n_in:, :]
        gxx += np.einsum("siw,sjw->wij", fx.conj(), fx)
        gxy += np.einsum("siw,sjw->wij", fx.conj(), fy)
        gyy += np.einsum("sjw,sjw->wj", fy.conj(), fy).real
        count += seg.shape[0]
    if count == 0:
        raise RecordTooShortError(f"no record is as long as the {window:.3g} s window")
    return gxx * scale / count, gxy * scale / count, gyy * scale / count, count


def _responses_one_window(gxx, gxy, gyy, n_avg):
    """Response, (partial) coherence and random error for every input/output pair."""
    n_w, n_in, n_out = gxy.shape
    h = np.full((n_w, n_in, n_out), np.nan + 0j)
    coh = np.zeros((n_w, n_in, n_out))
    for i in range(n_in):
        rest = [k for k in range(n_in) if k != i]
        gii = gxx[:, i, i].real.copy()
        giy = gxy[:, i, :].copy()
        gyy_c = gyy.astype(complex)
        if rest:
            grr = gxx[:, rest][:, :, rest]
            gri = gxx[:, rest, i]
            gry = gxy[:, rest, :]
            # Solve rather than invert: the other inputs may be nearly collinear.
            with np.errstate(all="ignore"):
                try:
                    sol_i = np.linalg.solve(grr, gri[..., None])[..., 0]
                    sol_y = np.linalg.solve(grr, gry)
                except np.linalg.LinAlgError:
                    sol_i = np.einsum("wab,wb->wa", np.linalg.pinv(grr), gri)
                    sol_y = np.linalg.pinv(grr) @ gry
            gir = gri.conj()
            gii = gii - np.einsum("wa,wa->w", gir, sol_i).real
            giy = giy - np.einsum("wa,wab->wb", gir, sol_y)
            gyy_c = gyy_c - np.einsum("wab,wab->wb", gry.conj(), sol_y)
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = giy / gii[:, None]
            ci = np.abs(giy) ** 2 / (gii[:, None] * gyy_c.real)
        ok = gii > 1e-12 * np.max(np.abs(gii), initial=0.0)
        h[ok, i, :] = hi[ok]
        coh[ok, i, :] = np.clip(np.nan_to_num(ci[ok]), 0.0, 1.0)
    eps = random_error(coh, max(n_avg - (n_in - 1), 1.0))
    return h, coh, eps


def _responses_instrumental(g, n_ref, n_in, gxy_full, gyy, n_avg):
    """Joint input–output response ``G_rx⁻¹ G_ry``, equivalent coherence and random error.

    ``g`` is the auto-spectral matrix of the stacked channels ``[r, x]`` and ``gxy_full``
    their cross-spectra with the outputs (``G[a, b] = E[a* b]``).
    """
    n_w = g.shape[0]
    n_out = gyy.shape[1]
    grr = g[:, :n_ref, :n_ref]
    grx = g[:, :n_ref, n_ref:]
    gxx = g[:, n_ref:, n_ref:]
    gry = gxy_full[:, :n_ref, :]
    gxy = gxy_full[:, n_ref:, :]
    h = np.full((n_w, n_in, n_out), np.nan + 0j)
    coh = np.zeros((n_w, n_in, n_out))
    eps = np.full((n_w, n_in, n_out), np.inf)
    rr = np.einsum("waa->wa", grr).real
    ok = np.all(rr > 1e-12 * np.max(rr, axis=0, initial=0.0), axis=1)
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(grx)
    ok &= np.isfinite(cond) & (cond < 1e12)  # the reference must reach every input
    if not ok.any():
        return h, coh, eps
    hh = np.linalg.solve(grx[ok], gry[ok])                       # (w, n_in, n_out)
    inv = np.linalg.inv(grx[ok])
    shape = np.einsum("wia,wab,wjb->wij", inv, grr[ok], inv.conj()).real  # G_rx⁻¹ G_rr G_rx⁻ᴴ
    # residual spectrum of v = y − Hᵀx for every output
    cross = np.einsum("wij,wij->wj", hh, gxy[ok].conj()).real
    quad = np.einsum("wij,wik,wkj->wj", hh.conj(), gxx[ok], hh).real
    gvv = np.maximum(gyy[ok] - 2.0 * cross + quad, 0.0)
    nd = max(n_avg - (n_in - 1), 1.0)
    var = np.einsum("wi,wj->wij", np.einsum("wii->wi", shape), gvv) / nd
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.sqrt(0.5 * var) / np.abs(hh)
    e = np.where(np.isfinite(e), e, np.inf)
    h[ok], eps[ok] = hh, e
    coh[ok] = np.where(np.isfinite(e), 1.0 / (1.0 + 2.0 * nd * e ** 2), 0.0)
    return h, coh, eps


def frequency_responses(inputs, outputs, dt: float, *, input_names=None, output_names=None,
                        input_units=None, output_units=None, options: SpectralOptions | None = None,
                        instruments=None):
    """Composite (and, with several inputs, conditioned) frequency responses.

    Parameters
    ----------
    inputs : array (n, n_in) or list of them
        Input records (one array per test point; all with the same channels).
    outputs : array (n, n_out) or list of them
        Output records matching ``inputs``.
    dt : float
        Sample interval (s), the same for every record.
    input_names, output_names : sequence of str, optional
    input_units, output_units : sequence of str, optional
    options : SpectralOptions, optional
    instruments : array (n, n_in) or list of them, optional
        Reference signals matching ``inputs`` record by record, one per input (closed
        loop: the injected excitation): the joint input–output estimate of the module
        docstring instead of the direct one.

    Returns
    -------
    dict
        ``{(input_name, output_name): FrequencyResponse}`` (composite over windows).

    Raises
    ------
    RecordTooShortError
        if the records cannot hold the band or enough averages.
    NoExcitationError
        if an input carries no power.
    BadSamplesError
        if a record holds NaNs.
    """
    options = options or SpectralOptions()
    xs = _as_records(inputs, None, "inputs")
    ys = _as_records(outputs, None, "outputs")
    n_in, n_out = xs[0].shape[1], ys[0].shape[1]
    input_names = list(input_names or [f"u{i}" for i in range(n_in)])
    output_names = list(output_names or [f"y{i}" for i in range(n_out)])
    input_units = list(input_units or [""] * n_in)
    output_units = list(output_units or [""] * n_out)
    for i, name in enumerate(input_names):
        if max(float(np.std(x[:, i])) for x in xs) <= 1e-12:
            raise NoExcitationError(f"input {name!r} is constant over the selected data: no excitation")
    rs = None
    if instruments is not None:
        rs = _as_records(instruments, n_in, "instruments")
        if len(rs) != len(xs) or any(r.shape[0] != x.shape[0] for r, x in zip(rs, xs)):
            raise ValueError("instruments must match the input records one for one, sample for sample")
        for i in range(n_in):
            if max(float(np.std(r[:, i])) for r in rs) <= 1e-12:
                raise NoExcitationError(f"the reference of input {input_names[i]!r} is constant over the "
                                        "selected data: no excitation")
    lengths = [x.shape[0] * dt for x in xs]
    longest = max(lengths)
    windows = options.windows or default_windows(longest, dt, options.band)
    windows = tuple(sorted((float(w) for w in windows), reverse=True))
    nyquist = np.pi / dt
    if options.band is not None:
        lo, hi = options.band
        if hi > nyquist:
            raise RecordTooShortError(f"band top {hi:.3g} rad/s is above the Nyquist frequency {nyquist:.3g} rad/s")
        if _MIN_CYCLES * 2 * np.pi / lo > max(windows) + 1e-9:
            raise RecordTooShortError(
                f"band bottom {lo:.3g} rad/s needs windows of {_MIN_CYCLES * 2 * np.pi / lo:.3g} s; "
                f"the longest record ({longest:.3g} s) allows {max(windows):.3g} s")
    else:
        lo, hi = _MIN_CYCLES * 2 * np.pi / max(windows), 0.5 * nyquist
    omega = log_frequency_grid(lo, hi, options.n_freq)
    n_w = omega.size
    per_h, per_c, per_e, per_n = [], [], [], []
    exc_lo, exc_hi = options.excited if options.excited is not None else (0.0, np.inf)
    stacked = xs if rs is None else [np.concatenate([r, x], axis=1) for r, x in zip(rs, xs)]
    for win in windows:
        lobe = _MIN_CYCLES * 2 * np.pi / win  # Hann main-lobe half-width, rad/s
        valid = (omega >= exc_lo + lobe - 1e-12) & (omega <= exc_hi - lobe + 1e-12)
        if not valid.any():
            continue
        h = np.full((n_w, n_in, n_out), np.nan + 0j)
        c = np.zeros((n_w, n_in, n_out))
        e = np.full((n_w, n_in, n_out), np.inf)
        try:
            gxx, gxy, gyy, count = spectral_matrices(stacked, ys, dt, omega[valid], win, options.overlap)
        except RecordTooShortError:
            continue
        if count < _MIN_AVERAGES:
            continue
        m = int(round(win / dt))
        n_avg = effective_averages([x.shape[0] for x in xs], m, max(1, int(round(m * (1.0 - options.overlap)))))
        if rs is None:
            hv, cv, ev = _responses_one_window(gxx, gxy, gyy, n_avg)
        else:
            hv, cv, ev = _responses_instrumental(gxx, n_in, n_in, gxy, gyy, n_avg)
        h[valid], c[valid], e[valid] = hv, cv, ev
        per_h.append(h), per_c.append(c), per_e.append(e), per_n.append(count)
    if not per_h:
        raise RecordTooShortError(
            f"records of {longest:.3g} s give fewer than {_MIN_AVERAGES} segments for every window")
    hs, cs, es = np.stack(per_h), np.stack(per_c), np.stack(per_e)
    counts = np.array(per_n)
    w = np.where(np.isfinite(es) & np.isfinite(hs), 1.0 / np.where(es > 0, es, 1e-12) ** 2, 0.0)
    wsum = w.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        h_c = np.where(wsum > 0, np.nansum(np.where(w > 0, hs, 0) * w, axis=0) / wsum, np.nan + 0j)
        c_c = np.where(wsum > 0, np.sum(cs * w, axis=0) / wsum, 0.0)
    best = np.argmin(np.where(np.isfinite(es), es, np.inf), axis=0)
    e_c = np.take_along_axis(es, best[None], axis=0)[0]
    n_c = counts[best]
    kind = "composite-instrumental" if rs is not None else "composite-conditioned" if n_in > 1 else "composite"
    out = {}
    for i in range(n_in):
        for j in range(n_out):
            out[(input_names[i], output_names[j])] = FrequencyResponse(
                omega=omega, response=h_c[:, i, j], coherence=c_c[:, i, j], random_error=e_c[:, i, j],
                averages=n_c[:, i, j], input_name=input_names[i], output_name=output_names[j],
                input_unit=input_units[i], output_unit=output_units[j], kind=kind, windows=windows)
    return out
