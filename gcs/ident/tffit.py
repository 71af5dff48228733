"""Transfer-function fits to a frequency response by the CIFER cost.

Model ``T_c(s) = K(s) · N(s)/D(s) · e^(−sτ)``: numerator and denominator orders are given,
the denominator is monic, τ is optional and ``K(s)`` an optional known factor (a servo
model). The start comes from a linear least-squares fit (Levy's method with
Sanathanan–Koerner re-weighting, in the frequency variable scaled by the band's geometric
centre so the normal equations stay well conditioned); the CIFER cost J
(:mod:`gcs.ident.cifer`) is then minimised with ``scipy.optimize.least_squares``. A delay
start is read off the slope of the remaining phase error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import control
import numpy as np
from scipy.optimize import least_squares

from gcs.ident.cifer import FitPoints, cifer_cost, cifer_residuals, select_fit_points
from gcs.ident.errors import FitError
from gcs.ident.frequency import FrequencyResponse

__all__ = ["TransferFunctionFit", "fit_transfer_function", "tf_response"]


@dataclass(frozen=True)
class TransferFunctionFit:
    """A fitted transfer function.

    Attributes
    ----------
    num, den : ndarray
        Coefficients in descending powers of s (``den[0] == 1``).
    delay : float
        Pure time delay (s).
    cost : float
        CIFER cost J on the fit points.
    points : FitPoints
        The fit points.
    input_name, output_name, input_unit, output_unit : str
    """

    num: np.ndarray
    den: np.ndarray
    delay: float
    cost: float
    points: FitPoints
    input_name: str = "u"
    output_name: str = "y"
    input_unit: str = ""
    output_unit: str = ""

    def response(self, omega) -> np.ndarray:
        """Response at ``omega`` (rad/s), the delay included (no known factor)."""
        return tf_response(self.num, self.den, self.delay, omega)

    def to_control(self) -> control.TransferFunction:
        """``control.TransferFunction`` without the delay."""
        return control.tf(self.num, self.den)

    @property
    def poles(self) -> np.ndarray:
        """Roots of the denominator."""
        return np.roots(self.den)


def tf_response(num, den, delay, omega) -> np.ndarray:
    """``N(jω)/D(jω) e^(−jωτ)``."""
    s = 1j * np.asarray(omega, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay)


def _levy(s, h, nb, na, iterations=8):
    """Linear fit N/D ≈ h with D monic, re-weighted by 1/|D_prev| (Sanathanan–Koerner)."""
    wgt = np.ones(s.size)
    b = a = None
    for _ in range(iterations):
        # Unknowns: b_nb..b_0, a_{na-1}..a_0; equation N(s) − h (D(s) − s^na) = h s^na.
        cols = [s ** k for k in range(nb, -1, -1)] + [-h * s ** k for k in range(na - 1, -1, -1)]
        m = np.column_stack(cols) * wgt[:, None]
        rhs = h * s ** na * wgt
        big = np.concatenate([m.real, m.imag])
        r = np.concatenate([rhs.real, rhs.imag])
        sol, *_ = np.linalg.lstsq(big, r, rcond=None)
        b = sol[:nb + 1]
        a = np.concatenate([[1.0], sol[nb + 1:]])
        d = np.abs(np.polyval(a, s))
        wgt = 1.0 / np.maximum(d, 1e-12 * d.max())
    return b, a


def fit_transfer_function(fr: FrequencyResponse, num_order: int, den_order: int, *, delay: bool | float = False,
                          band=None, n_points: int = 20, min_coherence: float = 0.6,
                          known_factor: Callable | None = None) -> TransferFunctionFit:
    """Fit ``N/D e^(−sτ)`` to ``fr`` by minimising the CIFER cost.

    Parameters
    ----------
    fr : FrequencyResponse
    num_order, den_order : int
        Polynomial orders (``num_order ≤ den_order + 1`` is not enforced: improper fits
        are allowed over a band).
    delay : bool or float
        False: no delay; True: fit one; a float: fix it at that value (s).
    band : tuple of float, optional
        Fit band (rad/s).
    n_points : int
        n_ω.
    min_coherence : float
    known_factor : callable, optional
        ``known_factor(omega) -> complex array`` multiplying the model (e.g. a servo).

    Returns
    -------
    TransferFunctionFit
        With num/den of ``N/D`` (the known factor is not folded in).

    Raises
    ------
    LowCoherenceError
        if too few points are coherent.
    FitError
        if the optimiser fails.
    """
    if num_order < 0 or den_order < 0:
        raise ValueError("orders must be >= 0")
    pts = select_fit_points(fr, n_points, band, min_coherence)
    w = pts.omega
    wc = float(np.sqrt(w[0] * w[-1]))
    sn = 1j * w / wc
    kf = np.ones(w.size, complex) if known_factor is None else np.asarray(known_factor(w), complex)
    target = pts.response / kf
    fixed_delay = None if isinstance(delay, bool) else float(delay)
    fit_delay = delay is True
    tau0 = fixed_delay or 0.0
    b, a = _levy(sn, target * np.exp(1j * w * tau0), num_order, den_order)
    if fit_delay:
        # Phase slope of what the rational part leaves over → delay start (never negative).
        resid = np.unwrap(np.angle(target / (np.polyval(b, sn) / np.polyval(a, sn))))
        slope = np.polyfit(w, resid, 1)[0]
        tau0 = max(0.0, -slope)
        b, a = _levy(sn, target * np.exp(1j * w * tau0), num_order, den_order)

    nb = num_order + 1

    def unpack(x):
        bb = x[:nb]
        aa = np.concatenate([[1.0], x[nb:nb + den_order]])
        tau = x[-1] if fit_delay else (fixed_delay or 0.0)
        return bb, aa, tau

    def model(x):
        bb, aa, tau = unpack(x)
        return kf * np.polyval(bb, sn) / np.polyval(aa, sn) * np.exp(-1j * w * tau)

    x0 = np.concatenate([b, a[1:], [tau0] if fit_delay else []])
    lo = np.full(x0.size, -np.inf)
    hi = np.full(x0.size, np.inf)
    if fit_delay:
        lo[-1], hi[-1] = 0.0, max(1.0, 10 * tau0)
        x0[-1] = min(max(x0[-1], 1e-9), hi[-1] - 1e-9)
    try:
        sol = least_squares(lambda x: cifer_residuals(model(x), pts), x0, bounds=(lo, hi), x_scale="jac",
                            max_nfev=2000)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise FitError(f"transfer-function fit of {pts.name} failed: {exc}") from None
    if not np.all(np.isfinite(sol.x)):
        raise FitError(f"transfer-function fit of {pts.name} diverged")
    bb, aa, tau = unpack(sol.x)
    # Undo the frequency scaling s_n = s/wc: coefficient of s^k gets wc^−k.
    num = bb * wc ** -np.arange(num_order, -1, -1.0)
    den = aa * wc ** -np.arange(den_order, -1, -1.0)
    num, den = num / den[0], den / den[0]
    return TransferFunctionFit(num=num, den=den, delay=float(tau), cost=cifer_cost(model(sol.x), pts), points=pts,
                               input_name=fr.input_name, output_name=fr.output_name, input_unit=fr.input_unit,
                               output_unit=fr.output_unit)
