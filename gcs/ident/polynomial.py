"""Discrete-time polynomial models: ARX, output error (OE) and Box–Jenkins (BJ).

Model family (MATLAB's orders ``nb nc nd nf nk``; polynomials in the delay operator q⁻¹)::

    BJ:   y(t) = B(q)/F(q) u(t − nk) + C(q)/D(q) e(t)
    OE:   y(t) = B(q)/F(q) u(t − nk) + e(t)                      (nc = nd = 0)
    ARX:  A(q) y(t) = B(q) u(t − nk) + e(t)

with ``B = b0 + b1 q⁻¹ + … (nb coefficients)``, ``C = 1 + c1 q⁻¹ + …``, likewise D, F, A.

ARX is linear least squares. OE and BJ minimise the one-step prediction errors
``ε = (D/C)(y − (B/F) u)`` (prediction-error method) with ``scipy.optimize.least_squares``
over all coefficients, all filtering by ``scipy.signal.lfilter``. Start: an instrumental-
variable estimate of B/F (instruments simulated from an ARX fit, which makes it
consistent under coloured noise), then C/D from the IV residuals by the Hannan–Rissanen
two-step (long AR for the innovations, then least squares). F and C are kept stable by
reflecting any root outside the unit circle to its inverse (same magnitude response) inside
the residual function, so the optimum is stable by construction.

Validation figures on separate data: ``fit % = 100 (1 − ‖y − ŷ‖/‖y − ȳ‖)`` and Theil's
``U = √mean((y − ŷ)²) / (√mean(y²) + √mean(ŷ²))``, with ŷ the simulated output.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import control
import numpy as np
import scipy.signal
from scipy.optimize import least_squares

from gcs.ident.errors import BadSamplesError, FitError, NoExcitationError, RecordTooShortError

__all__ = [
    "PolynomialModel",
    "arx",
    "oe",
    "bj",
    "fit_percent",
    "theil_u",
    "select_order",
    "OrderSelection",
    "reflect_stable",
]


@dataclass(frozen=True)
class PolynomialModel:
    """A fitted polynomial model (coefficients in powers of q⁻¹, leading 1 where monic).

    Attributes
    ----------
    kind : str
        ``"arx"``, ``"oe"`` or ``"bj"``.
    b : ndarray
        B coefficients b0…b_{nb−1}.
    f : ndarray
        F (for ARX: A) with F[0] = 1.
    c, d : ndarray
        Noise model C/D with leading 1 (``[1.]`` when absent).
    nk : int
        Input delay (samples).
    dt : float
        Sample interval (s).
    noise_variance : float
        Variance of the one-step prediction errors on the estimation data.
    cost_history : dict
        Diagnostics of the optimiser (``nfev``, ``status``, ``start``).
    """

    kind: str
    b: np.ndarray
    f: np.ndarray
    c: np.ndarray
    d: np.ndarray
    nk: int
    dt: float
    noise_variance: float
    cost_history: dict

    @property
    def orders(self) -> tuple:
        """``(nb, nc, nd, nf, nk)`` (for ARX ``nc = nd = 0`` and nf is na)."""
        return (self.b.size, self.c.size - 1, self.d.size - 1, self.f.size - 1, self.nk)

    def simulate(self, u) -> np.ndarray:
        """Noise-free output ``(B/F) u(t − nk)`` (for ARX ``(B/A) u``) from zero initial state."""
        return scipy.signal.lfilter(np.concatenate([np.zeros(self.nk), self.b]), self.f, np.asarray(u, float))

    def predict(self, u, y) -> np.ndarray:
        """One-step-ahead prediction ``ŷ(t|t−1)``."""
        u = np.asarray(u, float)
        y = np.asarray(y, float)
        if self.kind == "arx":
            bq = np.concatenate([np.zeros(self.nk), self.b])
            return scipy.signal.lfilter(bq, [1.0], u) - scipy.signal.lfilter(np.concatenate([[0.0], self.f[1:]]), [1.0], y)
        return y - _prediction_errors(self.b, self.c, self.d, self.f, self.nk, u, y)

    def to_control(self) -> control.TransferFunction:
        """Discrete ``G(z) = z^−nk B(z⁻¹)/F(z⁻¹)`` as a ``control.TransferFunction`` (dt set)."""
        num, den = _z_polynomials(np.concatenate([np.zeros(self.nk), self.b]), self.f)
        return control.tf(num, den, self.dt)

    def noise_to_control(self) -> control.TransferFunction:
        """Discrete noise model ``H(z) = C/D`` (for ARX ``1/A``)."""
        if self.kind == "arx":
            num, den = _z_polynomials(np.array([1.0]), self.f)
        else:
            num, den = _z_polynomials(self.c, self.d)
        return control.tf(num, den, self.dt)


def _z_polynomials(num_q, den_q):
    """Powers of q⁻¹ → descending powers of z, padded to one length."""
    n = max(num_q.size, den_q.size)
    return (np.concatenate([num_q, np.zeros(n - num_q.size)]), np.concatenate([den_q, np.zeros(n - den_q.size)]))


def reflect_stable(poly) -> np.ndarray:
    """Monic polynomial in q⁻¹ with roots outside the unit circle reflected inside.

    A root z outside becomes 1/z̄; the gain is rescaled so the magnitude response keeps its
    shape (the leading coefficient stays 1).
    """
    p = np.asarray(poly, float)
    if p.size <= 1:
        return p.copy()
    roots = np.roots(p)
    outside = np.abs(roots) >= 1.0
    if not outside.any():
        return p.copy()
    roots[outside] = 1.0 / np.conj(roots[outside])
    return np.real(np.poly(roots))


def _check_data(u, y, need):
    u = np.asarray(u, float).ravel()
    y = np.asarray(y, float).ravel()
    if u.size != y.size:
        raise ValueError(f"u and y differ in length ({u.size} vs {y.size})")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise BadSamplesError("estimation data hold NaN or infinite samples")
    if u.size < need:
        raise RecordTooShortError(f"{u.size} samples cannot determine a model needing at least {need}")
    if np.std(u) <= 1e-12 * max(1.0, np.abs(u).max()):
        raise NoExcitationError("the input is constant: no excitation to identify from")
    return u, y


def _lagged(x, lags, start):
    """Columns x(t − lag) for lag in ``lags``, rows t = start…n−1."""
    n = x.size
    return np.column_stack([x[start - k:n - k] for k in lags]) if lags else np.empty((n - start, 0))


def arx(u, y, na: int, nb: int, nk: int = 1, dt: float = 1.0) -> PolynomialModel:
    """ARX by linear least squares.

    Parameters
    ----------
    u, y : array (n,)
    na, nb, nk : int
        A order, number of B coefficients, input delay.
    dt : float

    Returns
    -------
    PolynomialModel
    """
    u, y = _check_data(u, y, 4 * (na + nb) + nk + 10)
    start = max(na, nb + nk - 1, 1)
    phi = np.column_stack([-_lagged(y, range(1, na + 1), start), _lagged(u, range(nk, nk + nb), start)])
    theta, *_ = np.linalg.lstsq(phi, y[start:], rcond=None)
    a = np.concatenate([[1.0], theta[:na]])
    b = theta[na:]
    resid = y[start:] - phi @ theta
    return PolynomialModel("arx", b, a, np.array([1.0]), np.array([1.0]), nk, dt, float(np.var(resid)),
                           {"start": "least squares"})


def _iv_bf(u, y, nb, nf, nk):
    """Instrumental-variable estimate of B/F with instruments simulated by an ARX model."""
    na = max(nf, 1)
    m0 = arx(u, y, na, nb, nk)
    x = m0.simulate(u)  # noise-free instrument for y
    start = max(nf, nb + nk - 1, 1)
    phi = np.column_stack([-_lagged(y, range(1, nf + 1), start), _lagged(u, range(nk, nk + nb), start)])
    zeta = np.column_stack([-_lagged(x, range(1, nf + 1), start), _lagged(u, range(nk, nk + nb), start)])
    theta, *_ = np.linalg.lstsq(zeta.T @ phi, zeta.T @ y[start:], rcond=None)
    f = reflect_stable(np.concatenate([[1.0], theta[:nf]]))
    return theta[nf:], f


def _hannan_rissanen(v, nc, nd):
    """ARMA C/D start for the disturbance v: long AR for the innovations, then LS."""
    if nc == 0 and nd == 0:
        return np.array([1.0]), np.array([1.0])
    p = min(max(20, 3 * (nc + nd)), max(1, v.size // 10))
    start = p
    phi = -_lagged(v, range(1, p + 1), start)
    a_long, *_ = np.linalg.lstsq(phi, v[start:], rcond=None)
    e = np.zeros_like(v)
    e[start:] = v[start:] - phi @ a_long
    s2 = max(p, nc, nd)
    reg = np.column_stack([-_lagged(v, range(1, nd + 1), s2), _lagged(e, range(1, nc + 1), s2)])
    theta, *_ = np.linalg.lstsq(reg, v[s2:] - e[s2:], rcond=None)
    d = reflect_stable(np.concatenate([[1.0], theta[:nd]]))
    c = reflect_stable(np.concatenate([[1.0], theta[nd:]]))
    return c, d


def _prediction_errors(b, c, d, f, nk, u, y):
    w = scipy.signal.lfilter(np.concatenate([np.zeros(nk), b]), f, u)
    return scipy.signal.lfilter(d, c, y - w)


def _pem(kind, u, y, nb, nc, nd, nf, nk, dt, max_nfev):
    u, y = _check_data(u, y, 4 * (nb + nc + nd + nf) + nk + 10)
    b0, f0 = _iv_bf(u, y, nb, nf, nk)
    v = y - scipy.signal.lfilter(np.concatenate([np.zeros(nk), b0]), f0, u)
    c0, d0 = _hannan_rissanen(v, nc, nd)
    x0 = np.concatenate([b0, c0[1:], d0[1:], f0[1:]])
    # Skip the first samples: the filters start from rest, not from the data's state.
    skip = min(u.size // 10, 5 * (nc + nd + nf + nb + nk))

    def split(x):
        b = x[:nb]
        c = np.concatenate([[1.0], x[nb:nb + nc]])
        d = np.concatenate([[1.0], x[nb + nc:nb + nc + nd]])
        f = np.concatenate([[1.0], x[nb + nc + nd:]])
        return b, c, d, f

    def residuals(x):
        b, c, d, f = split(x)
        # Reflection keeps the predictor stable wherever the optimiser steps.
        return _prediction_errors(b, reflect_stable(c), d, reflect_stable(f), nk, u, y)[skip:]

    try:
        sol = least_squares(residuals, x0, method="lm", max_nfev=max_nfev, x_scale="jac")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise FitError(f"{kind.upper()} prediction-error fit failed: {exc}") from None
    if not np.all(np.isfinite(sol.x)):
        raise FitError(f"{kind.upper()} prediction-error fit diverged")
    b, c, d, f = split(sol.x)
    c, f = reflect_stable(c), reflect_stable(f)
    e = _prediction_errors(b, c, d, f, nk, u, y)[skip:]
    return PolynomialModel(kind, b, f, c, d, nk, dt, float(np.var(e)),
                           {"nfev": int(sol.nfev), "status": int(sol.status), "start": "IV + Hannan-Rissanen"})


def oe(u, y, nb: int, nf: int, nk: int = 1, dt: float = 1.0, max_nfev: int = 200) -> PolynomialModel:
    """Output-error model ``y = B/F u(t − nk) + e`` by prediction-error minimisation.

    Parameters
    ----------
    u, y : array (n,)
    nb, nf, nk : int
    dt : float
    max_nfev : int

    Returns
    -------
    PolynomialModel
    """
    return _pem("oe", u, y, nb, 0, 0, nf, nk, dt, max_nfev)


def bj(u, y, nb: int, nc: int, nd: int, nf: int, nk: int = 1, dt: float = 1.0, max_nfev: int = 200) -> PolynomialModel:
    """Box–Jenkins model ``y = B/F u(t − nk) + C/D e`` (MATLAB ``bj(data, [nb nc nd nf nk])``).

    Parameters
    ----------
    u, y : array (n,)
    nb, nc, nd, nf, nk : int
    dt : float
    max_nfev : int

    Returns
    -------
    PolynomialModel

    Raises
    ------
    NoExcitationError, RecordTooShortError, FitError
    """
    return _pem("bj", u, y, nb, nc, nd, nf, nk, dt, max_nfev)


def fit_percent(y, y_hat) -> float:
    """Normalised fit 100 (1 − ‖y − ŷ‖/‖y − ȳ‖) (%)."""
    y = np.asarray(y, float)
    y_hat = np.asarray(y_hat, float)
    den = np.linalg.norm(y - y.mean())
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / den)) if den > 0 else float("nan")


def theil_u(y, y_hat) -> float:
    """Theil inequality coefficient √mean((y−ŷ)²)/(√mean(y²) + √mean(ŷ²)) (0 perfect, ≤ 0.25–0.3 good)."""
    y = np.asarray(y, float)
    y_hat = np.asarray(y_hat, float)
    den = np.sqrt(np.mean(y ** 2)) + np.sqrt(np.mean(y_hat ** 2))
    return float(np.sqrt(np.mean((y - y_hat) ** 2)) / den) if den > 0 else float("nan")


@dataclass(frozen=True)
class OrderSelection:
    """Result of an order search.

    Attributes
    ----------
    best : PolynomialModel
    orders : tuple
        The best ``(nb, nc, nd, nf, nk)``.
    table : list of tuple
        ``(orders, validation fit %, Theil U)`` for every candidate, best first.
    """

    best: PolynomialModel
    orders: tuple
    table: list


def select_order(u_est, y_est, u_val, y_val, *, kind: str = "bj", nb=(1, 2, 3), nc=(1, 2), nd=(1, 2),
                 nf=(1, 2, 3), nk=(1,), dt: float = 1.0, max_nfev: int = 100) -> OrderSelection:
    """Fit every order combination on estimation data, keep the best simulated fit on validation data.

    Ties within 0.5 % fit go to the fewer parameters (parsimony).

    Returns
    -------
    OrderSelection
    """
    rows = []
    for combo in itertools.product(nb, nc if kind == "bj" else (0,), nd if kind == "bj" else (0,), nf, nk):
        b_, c_, d_, f_, k_ = combo
        try:
            if kind == "bj":
                model = bj(u_est, y_est, b_, c_, d_, f_, k_, dt, max_nfev)
            elif kind == "oe":
                model = oe(u_est, y_est, b_, f_, k_, dt, max_nfev)
            else:
                model = arx(u_est, y_est, f_, b_, k_, dt)
        except FitError:
            continue
        y_hat = model.simulate(u_val)
        rows.append((combo, fit_percent(y_val, y_hat), theil_u(y_val, y_hat), model))
    if not rows:
        raise FitError("no candidate order could be fitted")
    top = max(r[1] for r in rows)
    near = [r for r in rows if r[1] >= top - 0.5]
    best = min(near, key=lambda r: (sum(r[0][:4]), -r[1]))
    table = sorted(((r[0], r[1], r[2]) for r in rows), key=lambda r: -r[1])
    return OrderSelection(best=best[3], orders=best[0], table=table)
