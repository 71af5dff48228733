"""A family of identified models → nominal plant and multiplicative uncertainty weight.

Seed paper, eq. 3–5: ``P = P0 (1 + W2hat Δ)``, ``‖Δ‖∞ ≤ 1``, which holds on a grid when
``|W2hat(jω)| ≥ max_i |P_i(jω)/P0(jω) − 1|``. Delays seen in the responses stay in the
members' responses and are folded into W2hat (no Padé term in P0).

Nominal choices: the average of the members' frequency responses, fitted by a transfer
function of given orders (CIFER cost, coherence 1), or the member that gives the smallest
peak relative error to the others.

Members identified from band-limited excitations (one chirp band each, as the seed
paper's family) are only supported by data inside their band; outside it a fitted model
is an extrapolation. Given ``bands``, a member takes part in the average and in the
envelope only at the grid frequencies inside its band (every grid frequency must be
inside at least one band).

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
        ``max_i |P_i/P0 − 1|`` on the grid (plus the members' errors when given).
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
                    n_points: int = 30, bands=None) -> TransferFunctionFit:
    """Fit ``num_order/den_order`` to the average of the members' responses.

    With ``bands`` (one ``(lo, hi)`` per member, rad/s) each frequency averages only
    the members whose band holds it.

    Returns
    -------
    TransferFunctionFit
    """
    omega = np.asarray(omega, float)
    r = family_responses(models, omega)
    mask = band_mask(bands, omega, r.shape[0])
    avg = np.sum(np.where(mask, r, 0.0), axis=0) / mask.sum(axis=0)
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


def uncertainty_from_family(models, omega, *, nominal="average", num_order: int = 0, den_order: int = 2,
                            weight_order: int = 2, safety: float = 1.05, bands=None, member_errors=None,
                            n_sigma: float = 2.0) -> UncertaintyModel:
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
    member_errors : array (n_models, n_w), optional
        1σ relative error of each member's response on the grid (e.g. the random error
        ε_r of the frequency response it was fitted to): the envelope becomes
        ``max_i (|P_i/P0 − 1| + n_sigma·ε_i)``, so the weight covers what the data
        cannot tell apart, not only the spread of the fitted members.
    n_sigma : float
        Multiple of ``member_errors`` added.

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
    if nominal == "average":
        fit = nominal_average(models, omega, num_order, den_order, bands=bands)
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
    rel = relative_errors(r, p0)
    if member_errors is not None:
        extra = np.asarray(member_errors, float)
        if extra.shape != rel.shape:
            raise ValueError(f"member_errors has shape {extra.shape}, expected {rel.shape}")
        rel = rel + n_sigma * np.where(np.isfinite(extra), extra, 0.0)
    env = np.where(mask, rel, 0.0).max(axis=0)
    weight, mag = fit_multiplicative_weight(omega, env, weight_order, safety)
    poles = weight.poles()
    zeros = weight.zeros()
    stable = bool(np.all(np.real(poles) < 0))
    min_phase = bool(np.all(np.real(zeros) < 0))
    return UncertaintyModel(nominal=p0_tf, nominal_delay=float(p0_delay), weight=weight, omega=omega, envelope=env,
                            weight_magnitude=mag, stable=stable, minimum_phase=min_phase,
                            bounds=bool(np.all(mag >= env)), nominal_method=nominal)
