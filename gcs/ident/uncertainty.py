"""A family of identified models → nominal plant and multiplicative uncertainty weight.

Seed paper, eq. 3–5: ``P = P0 (1 + W2hat Δ)``, ``‖Δ‖∞ ≤ 1``, which holds on a grid when
``|W2hat(jω)| ≥ max_i |P_i(jω)/P0(jω) − 1|``. Delays seen in the responses stay in the
members' responses and are folded into W2hat (no Padé term in P0).

Nominal choices: the average of the members' frequency responses, fitted by a transfer
function of given orders (CIFER cost, coherence 1), or the member that gives the smallest
peak relative error to the others. Given the members' measured random errors, the
average weights each member by the inverse variance of its data at each frequency (a
member near the edge of its coherent range counts little where a better one is
measured).

Members identified from band-limited excitations (one chirp band each, as the seed
paper's family) are only supported by data inside their band; outside it a fitted model
is an extrapolation. Given ``bands``, a member takes part in the average and in the
envelope only at the grid frequencies inside its band (every grid frequency must be
inside at least one band).

Measured responses. The fitted members alone do not bound what the data allow: a fit
smooths over its own residual, and the spectral estimates carry a random error. Given
each member's measured response and its 1σ random error (ε_r, of the magnitude), the
members' measurements are combined at each frequency by inverse variance (separate
records, independent errors) into ``Ĥ`` with ``ε``, and the envelope also takes the
measured relative error with its error bar,
``|Ĥ/P0 − 1| + n_σ·√2·ε·|Ĥ/P0|``: the complex relative error of an estimate has the
standard deviation √2·ε (ε is that of one component), and by the triangle inequality
``|P/P0 − 1| ≤ |Ĥ/P0 − 1| + |P − Ĥ|/|P0|`` for the true P. With n_σ = 2 that disc holds
the truth with 98 % probability at each frequency (Rayleigh).

The weight is ``W2hat(s) = k ∏ (s + z_i)/(s + p_i)`` with ``z_i, p_i > 0`` — stable and
minimum phase by construction. Its log-magnitude is fitted to the upper envelope with
under-estimation penalised ten times more than over-estimation, then ``k`` is raised until
the weight bounds the envelope at every grid point (times a safety factor), and the result
is checked: poles and zeros in the open left half plane, bound met everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import least_squares

from gcs.ident.errors import FitError
from gcs.ident.frequency import FrequencyResponse
from gcs.ident.tffit import TransferFunctionFit, fit_transfer_function

__all__ = [
    "UncertaintyModel",
    "family_responses",
    "relative_errors",
    "band_mask",
    "nominal_average",
    "nominal_min_bound",
    "fit_multiplicative_weight",
    "combine_measurements",
    "uncertainty_from_family",
]


@dataclass(frozen=True)
class UncertaintyModel:
    """Nominal plant and multiplicative weight.

    Attributes
    ----------
    nominal : control.TransferFunction
        P0 (continuous, no delay).
    nominal_delay : float
        Delay of P0 (s), usually 0 (folded into the weight).
    weight : control.TransferFunction
        W2hat.
    omega : ndarray
        Grid (rad/s).
    envelope : ndarray
        ``max_i |P_i/P0 − 1|`` on the grid, or the measured bound where it is larger.
    measured_bound : ndarray or None
        ``|Ĥ/P0 − 1| + n_σ √2 ε |Ĥ/P0|`` of the combined measurements (module docstring).
    weight_magnitude : ndarray
        ``|W2hat(jω)|`` on the grid.
    stable, minimum_phase, bounds : bool
        Checks on the weight.
    nominal_method : str
    """

    nominal: control.TransferFunction
    nominal_delay: float
    weight: control.TransferFunction
    omega: np.ndarray
    envelope: np.ndarray
    weight_magnitude: np.ndarray
    stable: bool
    minimum_phase: bool
    bounds: bool
    nominal_method: str
    measured_bound: np.ndarray | None = None

    @property
    def margin(self) -> float:
        """Smallest ratio |W2hat| / envelope on the grid (≥ 1 when the weight bounds)."""
        return float(np.min(self.weight_magnitude / np.maximum(self.envelope, 1e-300)))


def family_responses(models, omega) -> np.ndarray:
    """Frequency responses of the members on ``omega`` (rad/s), shape ``(n_models, n_w)``.

    Members may be ``control`` LTI systems (SISO, continuous or discrete),
    `TransferFunctionFit` (delay included), or ``(num, den, delay)`` tuples.
    """
    omega = np.asarray(omega, float)
    out = []
    for m in models:
        if isinstance(m, TransferFunctionFit):
            out.append(m.response(omega))
        elif isinstance(m, tuple):
            num, den, delay = m
            s = 1j * omega
            out.append(np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay))
        else:
            resp = control.frequency_response(m, omega)
            out.append(np.asarray(resp.complex).reshape(-1))
    return np.array(out)


def relative_errors(responses, nominal) -> np.ndarray:
    """``|P_i/P0 − 1|`` for each member (rows) on the grid."""
    return np.abs(np.asarray(responses) / np.asarray(nominal)[None, :] - 1.0)


def band_mask(bands, omega, n_models: int) -> np.ndarray:
    """``(n_models, n_w)`` mask: member i is valid at ω inside ``bands[i]`` (all, if None).

    Raises
    ------
    ValueError
        if the number of bands differs from the number of members, or a grid
        frequency lies in no band.
    """
    omega = np.asarray(omega, float)
    if bands is None:
        return np.ones((n_models, omega.size), bool)
    if len(bands) != n_models:
        raise ValueError(f"{len(bands)} bands for {n_models} members")
    mask = np.array([(omega >= lo * (1 - 1e-6)) & (omega <= hi * (1 + 1e-6)) for lo, hi in bands])
    if not mask.any(axis=0).all():
        w = omega[~mask.any(axis=0)][0]
        raise ValueError(f"{w:.3g} rad/s is inside no member's band; narrow the grid or add a member")
    return mask


def nominal_average(models, omega, num_order: int, den_order: int, *, delay: bool = False,
                    n_points: int = 30, bands=None, weights=None) -> TransferFunctionFit:
    """Fit ``num_order/den_order`` to the average of the members' responses.

    With ``bands`` (one ``(lo, hi)`` per member, rad/s) each frequency averages only
    the members whose band holds it; ``weights`` (n_models, n_w), e.g. the inverse
    variance of each member's data, weight the average (default equal).

    Returns
    -------
    TransferFunctionFit
    """
    omega = np.asarray(omega, float)
    r = family_responses(models, omega)
    mask = band_mask(bands, omega, r.shape[0])
    w = mask.astype(float) if weights is None else np.where(mask, np.asarray(weights, float), 0.0)
    if not np.all(w.sum(axis=0) > 0):
        raise ValueError("no member has a positive weight at some grid frequency")
    avg = np.sum(w * np.where(mask, r, 0.0), axis=0) / w.sum(axis=0)
    fr = FrequencyResponse(omega=omega, response=avg, coherence=np.ones(omega.size),
                           random_error=np.zeros(omega.size), averages=np.ones(omega.size, int),
                           input_name="u", output_name="average", kind="family-average")
    return fit_transfer_function(fr, num_order, den_order, delay=delay, n_points=n_points)


def nominal_min_bound(models, omega, bands=None) -> int:
    """Index of the member whose peak relative error to all others is smallest
    (each member compared inside its band only when ``bands`` is given)."""
    r = family_responses(models, omega)
    mask = band_mask(bands, omega, r.shape[0])
    peaks = [float(np.max(np.where(mask, relative_errors(r, r[i]), 0.0))) for i in range(r.shape[0])]
    return int(np.argmin(peaks))


def _weight_tf(k, zeros, poles):
    num = k * np.real(np.poly(-np.asarray(zeros)))
    den = np.real(np.poly(-np.asarray(poles)))
    return num, den


def fit_multiplicative_weight(omega, envelope, order: int = 2, safety: float = 1.05):
    """Stable, minimum-phase ``W2hat`` with ``|W2hat(jω)| ≥ envelope`` on ``omega``.

    Parameters
    ----------
    omega : array
        rad/s.
    envelope : array
        Upper envelope of the relative errors (> 0).
    order : int
        Number of pole/zero pairs.
    safety : float
        Factor on top of the exact bound.

    Returns
    -------
    weight : control.TransferFunction
    magnitude : ndarray
        |W2hat| on the grid.

    Raises
    ------
    FitError
        if the fitted weight fails its checks.
    """
    omega = np.asarray(omega, float)
    env = np.maximum(np.asarray(envelope, float), 1e-6 * np.max(envelope))
    target = np.log(env)
    s = 1j * omega
    w0 = np.geomspace(omega[0], omega[-1], 2 * order + 2)[1:-1]
    x0 = np.concatenate([[np.log(np.median(env))], np.log(w0[::2]), np.log(w0[1::2])])

    def mag(x):
        k = np.exp(x[0])
        z = np.exp(x[1:1 + order])
        p = np.exp(x[1 + order:])
        return np.log(k) + np.sum(np.log(np.abs(s[:, None] + z[None])) - np.log(np.abs(s[:, None] + p[None])), axis=1)

    def resid(x):
        e = mag(x) - target
        return np.where(e < 0, 10.0 * e, e)  # under-bounding costs ten times more

    lim = (np.log(omega[0]) - 3, np.log(omega[-1]) + 3)
    lo = np.concatenate([[-np.inf], np.full(2 * order, lim[0])])
    hi = np.concatenate([[np.inf], np.full(2 * order, lim[1])])
    sol = least_squares(resid, np.clip(x0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi))
    x = sol.x
    x[0] += np.max(target - mag(x)) + np.log(safety)  # raise the gain until it bounds
    k, z, p = np.exp(x[0]), np.exp(x[1:1 + order]), np.exp(x[1 + order:])
    num, den = _weight_tf(k, z, p)
    weight = control.tf(num, den)
    magnitude = np.abs(np.polyval(num, s) / np.polyval(den, s))
    if not np.all(magnitude >= env * (1 - 1e-9)):
        raise FitError("multiplicative weight does not bound the envelope")
    return weight, magnitude


def combine_measurements(responses, errors):
    """Inverse-variance combination of several measurements of one response.

    Parameters
    ----------
    responses : array (n_members, n_w) of complex
        NaN where a member has no estimate.
    errors : array (n_members, n_w)
        1σ relative magnitude errors ε_r (inf or NaN where there is none).

    Returns
    -------
    response, error : ndarray (n_w,)
        NaN / inf where no member has an estimate.
    """
    h = np.asarray(responses, complex)
    e = np.asarray(errors, float)
    ok = np.isfinite(h) & np.isfinite(e) & (e > 0)
    # variance of the complex estimate: 2 (ε |H|)²
    var = np.where(ok, 2.0 * (np.where(ok, e, 1.0) * np.abs(np.where(ok, h, 1.0))) ** 2, np.inf)
    w = np.where(ok, 1.0 / var, 0.0)
    wsum = w.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        comb = np.where(wsum > 0, np.sum(w * np.where(ok, h, 0.0), axis=0) / wsum, np.nan + 0j)
        err = np.where(wsum > 0, np.sqrt(0.5 / wsum) / np.abs(comb), np.inf)
    return comb, err


def uncertainty_from_family(models, omega, *, nominal="average", num_order: int = 0, den_order: int = 2,
                            weight_order: int = 2, safety: float = 1.05, bands=None, measured=None,
                            measured_errors=None, n_sigma: float = 2.0) -> UncertaintyModel:
    """Nominal plant and multiplicative weight from a family of models.

    Parameters
    ----------
    models : sequence
        Members (see `family_responses`), at least two.
    omega : array
        Grid (rad/s).
    nominal : str
        ``"average"`` (fit the average response) or ``"min-bound"`` (best member).
    num_order, den_order : int
        Orders of the averaged nominal fit.
    weight_order : int
    safety : float
    bands : sequence of (float, float), optional
        Band (rad/s) each member is valid in (see the module docstring); default all
        members everywhere.
    measured, measured_errors : array (n_models, n_w), optional
        Each member's measured response on the grid (NaN where it has none) and its 1σ
        relative random error ε_r: the envelope also holds the measured bound of the
        module docstring, so the weight covers what the data cannot tell apart, not
        only the spread of the fitted members.
    n_sigma : float
        Multiple of the complex error's standard deviation in the measured bound.

    Returns
    -------
    UncertaintyModel
    """
    models = list(models)
    if len(models) < 2:
        raise ValueError("an uncertainty model needs at least two members")
    omega = np.asarray(omega, float)
    r = family_responses(models, omega)
    mask = band_mask(bands, omega, len(models))
    weights = None
    if measured is not None and measured_errors is not None:
        # where several members are measured, the better measured counts more (inverse variance)
        e = np.asarray(measured_errors, float)
        weights = np.where(np.isfinite(e) & (e > 0), 1.0 / np.where(e > 0, e, 1.0) ** 2, 0.0)
        weights = np.where(mask & ~(weights > 0), np.min(weights[weights > 0], initial=1.0) * 1e-6, weights)
    if nominal == "average":
        fit = nominal_average(models, omega, num_order, den_order, bands=bands, weights=weights)
        p0_tf, p0_delay = fit.to_control(), fit.delay
        p0 = fit.response(omega)
    elif nominal == "min-bound":
        i = nominal_min_bound(models, omega, bands)
        m = models[i]
        p0 = r[i]
        if isinstance(m, TransferFunctionFit):
            p0_tf, p0_delay = m.to_control(), m.delay
        elif isinstance(m, tuple):
            p0_tf, p0_delay = control.tf(m[0], m[1]), m[2]
        else:
            p0_tf, p0_delay = control.tf(m), 0.0
    else:
        raise ValueError(f"unknown nominal choice {nominal!r}; use 'average' or 'min-bound'")
    env = np.where(mask, relative_errors(r, p0), 0.0).max(axis=0)
    bound = None
    if measured is not None:
        h = np.asarray(measured, complex)
        e = np.asarray(measured_errors, float) if measured_errors is not None else np.zeros(h.shape)
        if h.shape != r.shape or e.shape != r.shape:
            raise ValueError(f"measured responses and errors must have shape {r.shape}, got {h.shape}, {e.shape}")
        h = np.where(mask, h, np.nan)
        comb, err = combine_measurements(h, e)
        ratio = comb / p0
        bound = np.abs(ratio - 1.0) + n_sigma * np.sqrt(2.0) * err * np.abs(ratio)
        if not np.all(np.isfinite(bound)):
            w = omega[~np.isfinite(bound)][0]
            raise FitError(f"no member has a measured response at {w:.3g} rad/s; narrow the band or add a member")
        env = np.maximum(env, bound)
    weight, mag = fit_multiplicative_weight(omega, env, weight_order, safety)
    poles = weight.poles()
    zeros = weight.zeros()
    stable = bool(np.all(np.real(poles) < 0))
    min_phase = bool(np.all(np.real(zeros) < 0))
    return UncertaintyModel(nominal=p0_tf, nominal_delay=float(p0_delay), weight=weight, omega=omega, envelope=env,
                            weight_magnitude=mag, stable=stable, minimum_phase=min_phase,
                            bounds=bool(np.all(mag >= env)), nominal_method=nominal, measured_bound=bound)
