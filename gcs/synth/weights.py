"""Performance and robustness weights from time-domain specifications (Franchek).

For the tracking loop e = G_R r − y, u = K e with a step reference of magnitude h̄
filtered by the reference dynamics G_R, Franchek's theorems (seed paper eq. 6–10) give

* control effort |u(t)| ≤ κ if ‖W2 T0‖∞ < 1 with
  |W2(jω)| ≥ |Ŵ2(jω)| + |h̄ G_R(jω) / (κ P0(jω))|            (eq. 7)
* tracking error |e(t)| ≤ δ if ‖ |W1 S0| + |W2 T0| ‖∞ < 1 with W1 = h̄ G_R / δ  (eq. 10)
* κ = ∞ (no effort limit): W2 depends on Ŵ2 alone (corollary).

The eq. 7 bound is a magnitude envelope, not a rational function: `fit_weight` fits a
stable, minimum-phase, proper rational weight to it on a grid and scales it so that it
bounds the envelope everywhere on that grid.

Units: h̄ and δ in the plant output's units, κ in the plant input's units, ω in rad/s.
"""

from dataclasses import dataclass

import numpy as np
import control as ct
from scipy.optimize import least_squares

from ._lti import as_tf, freqresp_mag, frequency_grid, siso_check
from .errors import SynthesisError

__all__ = ["FranchekWeights", "franchek_weights", "fit_weight", "minimum_phase",
           "check_weight", "relative_degree"]


@dataclass(frozen=True)
class FranchekWeights:
    """Weights built from time-domain specifications.

    Attributes
    ----------
    W1 : control.TransferFunction
        Tracking-error weight h̄ G_R / δ (exact).
    W2 : control.TransferFunction
        Fitted stable minimum-phase weight bounding ``envelope`` (κ = ∞: Ŵ2 made
        minimum phase, exact).
    omega : ndarray
        Grid (rad/s) the envelope was fitted and checked on.
    envelope : ndarray
        |Ŵ2| + |h̄ G_R / (κ P0)| on ``omega``.
    bound_ratio : float
        min over the grid of |W2| / envelope (≥ 1 means W2 bounds the envelope).
    kappa, delta, hbar : float
        The specification (κ may be inf).
    """

    W1: ct.TransferFunction
    W2: ct.TransferFunction
    omega: np.ndarray
    envelope: np.ndarray
    bound_ratio: float
    kappa: float
    delta: float
    hbar: float


def relative_degree(sys):
    """Denominator degree minus numerator degree of a SISO transfer function."""
    tf = as_tf(sys)
    num = np.trim_zeros(np.atleast_1d(tf.num[0][0]), "f")
    den = np.trim_zeros(np.atleast_1d(tf.den[0][0]), "f")
    if num.size == 0:
        return np.inf
    return len(den) - len(num)


def check_weight(W, name, allow_nonminimum_phase=False):
    """Raise `SynthesisError` unless ``W`` is a SISO, proper, stable continuous weight.

    Parameters
    ----------
    W : LTI
        The weight.
    name : str
        Used in the message ("W1", "W2hat", ...).
    allow_nonminimum_phase : bool
        Accept right-half-plane zeros (uncertainty weights may carry an all-pass factor).

    Returns
    -------
    control.TransferFunction
    """
    siso_check(W, name)
    if ct.isdtime(W, strict=True):
        raise SynthesisError(f"{name} must be a continuous-time weight")
    tf = as_tf(W, name)
    if relative_degree(tf) < 0:
        raise SynthesisError(f"{name} is improper (relative degree {relative_degree(tf)}); "
                             "add high-frequency poles to make it proper")
    poles = ct.poles(tf)
    if poles.size and np.any(poles.real >= 0):
        bad = ", ".join(f"{p:.4g}" for p in poles[poles.real >= 0])
        raise SynthesisError(f"{name} is unstable or marginally stable (poles {bad}); "
                             "weights must be stable")
    if not allow_nonminimum_phase:
        zeros = ct.zeros(tf)
        if zeros.size and np.any(zeros.real > 0):
            bad = ", ".join(f"{z:.4g}" for z in zeros[zeros.real > 0])
            raise SynthesisError(f"{name} is non-minimum phase (zeros {bad}); "
                                 "use minimum_phase() to reflect them")
    return tf


def minimum_phase(W):
    """Reflect right-half-plane zeros of ``W`` into the left half-plane.

    |W(jω)| is unchanged (each factor (s − z) becomes (s + z̄)); the all-pass part is
    dropped, which is what a magnitude-only uncertainty bound means.
    """
    tf = as_tf(W)
    num = np.atleast_1d(tf.num[0][0]).astype(float)
    den = np.atleast_1d(tf.den[0][0]).astype(float)
    num = np.trim_zeros(num, "f")
    roots = np.roots(num)
    roots = np.where(roots.real > 0, -roots.conj(), roots)
    new = np.real(np.poly(roots)) * num[0] if roots.size else num
    return ct.tf(new, den)


def _shape(omega, zeros, poles):
    s = 1j * omega[:, None]
    num = np.prod(s + zeros[None, :], axis=1) if zeros.size else np.ones_like(omega, complex)
    den = np.prod(s + poles[None, :], axis=1)
    return np.abs(num / den)


def fit_weight(omega, envelope, order=3, relative_degree=0, margin=1.02, under_penalty=4.0):
    """Fit a stable, minimum-phase, proper rational weight that bounds a magnitude envelope.

    The weight is k Π(s + z_i) / Π(s + p_i) with real z_i, p_i > 0 (parametrised by
    their logarithms, so the fit cannot leave the left half-plane); log-magnitude
    residuals are fitted by least squares (points below the envelope penalised more),
    the gain is then raised so that |W| ≥ margin·envelope on every grid point.

    Parameters
    ----------
    omega : array_like
        Frequency grid (rad/s), positive, increasing.
    envelope : array_like
        Magnitudes to bound, positive and finite.
    order : int
        Number of poles.
    relative_degree : int
        Poles minus zeros (0: biproper).
    margin : float
        Final gain factor above the tightest grid point.
    under_penalty : float
        Weight of residuals where the fit lies below the envelope.

    Returns
    -------
    control.TransferFunction
    """
    omega = np.asarray(omega, dtype=float)
    env = np.asarray(envelope, dtype=float)
    if omega.ndim != 1 or omega.shape != env.shape or omega.size < 4:
        raise SynthesisError("fit_weight: omega and envelope must be 1-D arrays of equal length >= 4")
    if np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
        raise SynthesisError("fit_weight: omega must be positive and increasing")
    if not np.all(np.isfinite(env)) or np.any(env <= 0):
        raise SynthesisError("fit_weight: the envelope must be positive and finite on the grid "
                             "(a plant zero on the imaginary axis makes |1/P0| infinite)")
    if order < 1 or relative_degree < 0 or relative_degree > order:
        raise SynthesisError(f"fit_weight: need order >= 1 and 0 <= relative_degree <= order "
                             f"(got {order}, {relative_degree})")
    nz = order - relative_degree
    logenv = np.log10(env)
    lw0, lw1 = np.log(omega[0]), np.log(omega[-1])

    def unpack(theta):
        return np.exp(theta[:nz]), np.exp(theta[nz:])

    def residual(theta):
        zeros, poles = unpack(theta)
        lm = np.log10(_shape(omega, zeros, poles))
        lk = np.mean(logenv - lm)          # best gain in closed form (variable projection)
        r = lm + lk - logenv
        return np.where(r < 0, under_penalty * r, r)

    best = None
    # deterministic starts: zeros and poles log-spaced across the grid, in three orders
    grid = np.linspace(lw0 + 0.1 * (lw1 - lw0), lw1 - 0.1 * (lw1 - lw0), order + nz)
    starts = [np.concatenate([grid[::2][:nz], grid[1::2][:order]]) if nz else grid[:order],
              np.concatenate([grid[:nz], grid[nz:]]),
              np.concatenate([grid[order:], grid[:order]]) if nz else grid[:order]]
    for start in starts:
        start = np.asarray(start, dtype=float)[: nz + order]
        if start.size < nz + order:
            start = np.linspace(lw0, lw1, nz + order)
        sol = least_squares(residual, start, bounds=(lw0 - 4.6, lw1 + 4.6), method="trf",
                            x_scale=1.0, max_nfev=2000)
        if best is None or sol.cost < best.cost:
            best = sol
    zeros, poles = unpack(best.x)
    shape = _shape(omega, zeros, poles)
    k = margin * np.max(env / shape)       # scale to bound the envelope on the grid
    num = k * np.real(np.poly(-zeros)) if nz else np.array([k])
    den = np.real(np.poly(-poles))
    return ct.tf(num, den)


def franchek_weights(P0, W2hat, G_R, kappa, delta, hbar, omega=None, order=2,
                     margin=1.02, low_frequency_boost=1.0, boost_corner=None):
    """Franchek's weights W1, W2 for the tracking specifications |u| ≤ κ, |e| ≤ δ.

    Parameters
    ----------
    P0 : LTI
        Nominal plant (SISO, continuous).
    W2hat : LTI
        Multiplicative uncertainty bound (stable; an all-pass factor is allowed and
        dropped, only |Ŵ2| matters).
    G_R : LTI
        Reference dynamics, stable and strictly proper (RH2).
    kappa : float
        Control-effort limit (plant input units, > 0; ``inf`` for the corollary).
    delta : float
        Tracking-error limit (plant output units, > 0).
    hbar : float
        Scaled step magnitude h̄ = Λ h (plant output units, > 0).
    omega : array_like, optional
        Fit/check grid (default: two decades around every pole and zero involved).
    order : int
        Order of the fitted W2.
    margin : float
        Factor by which the fitted W2 exceeds the envelope at its tightest point.
    low_frequency_boost : float
        ≥ 1. W1 is multiplied by (s + ω_b)/(s + ω_b/boost): gain ``boost`` at DC, 1 above
        ω_b. Franchek's W1 is flat below G_R's bandwidth, so an H∞ design can meet it
        with almost no feedback (T(0) ≈ 0); the boost asks for tracking at low
        frequency while keeping |W1| ≥ h̄|G_R|/δ, so Theorem 2 still holds. Its pole
        −ω_b/boost is a fixed closed-loop mode of the weighted problem.
    boost_corner : float, optional
        ω_b (rad/s); required when ``low_frequency_boost`` > 1.

    Returns
    -------
    FranchekWeights
    """
    for name, value in (("kappa", kappa), ("delta", delta), ("hbar", hbar)):
        if not np.isscalar(value) or np.isnan(value):
            raise SynthesisError(f"{name} must be a number, got {value!r}")
    if kappa <= 0:
        raise SynthesisError(f"kappa (control limit) must be > 0, got {kappa}")
    if delta <= 0:
        raise SynthesisError(f"delta (tracking-error limit) must be > 0, got {delta}")
    if not np.isfinite(delta):
        raise SynthesisError("delta must be finite (W1 = hbar G_R / delta would vanish)")
    if hbar <= 0 or not np.isfinite(hbar):
        raise SynthesisError(f"hbar (scaled step magnitude) must be positive and finite, got {hbar}")
    siso_check(P0, "P0")
    P0 = as_tf(P0, "P0")
    W2hat = check_weight(W2hat, "W2hat", allow_nonminimum_phase=True)
    G_R = check_weight(G_R, "G_R", allow_nonminimum_phase=True)
    if relative_degree(G_R) < 1:
        raise SynthesisError("G_R must be strictly proper (Franchek's theorems need G_R in RH2)")
    if omega is None:
        omega = frequency_grid(P0, W2hat, G_R, points=500)
    omega = np.asarray(omega, dtype=float)
    W1 = ct.tf(hbar / delta * np.atleast_1d(G_R.num[0][0]), np.atleast_1d(G_R.den[0][0]))
    if not np.isfinite(low_frequency_boost) or low_frequency_boost < 1.0:
        raise SynthesisError(f"low_frequency_boost must be a finite number >= 1, got {low_frequency_boost}")
    if low_frequency_boost > 1.0:
        if boost_corner is None or not np.isfinite(boost_corner) or boost_corner <= 0:
            raise SynthesisError("boost_corner (rad/s, > 0) is required with low_frequency_boost > 1")
        W1 = W1 * ct.tf([1.0, boost_corner], [1.0, boost_corner / low_frequency_boost])
    w2hat_mag = freqresp_mag(W2hat, omega)
    if np.isinf(kappa):
        W2 = minimum_phase(W2hat)   # corollary: no effort term, W2 = |Ŵ2| exactly
        env = w2hat_mag
    else:
        excess = relative_degree(P0) - relative_degree(G_R)
        if excess > 0:
            raise SynthesisError(
                f"the effort envelope |hbar G_R/(kappa P0)| grows as omega^{excess} at high "
                "frequency: G_R must roll off at least as fast as P0 for a proper W2")
        p0 = freqresp_mag(P0, omega)
        if np.any(p0 == 0) or not np.all(np.isfinite(p0)):
            raise SynthesisError("P0 has a zero or pole on the fit grid; |1/P0| is not finite")
        env = w2hat_mag + hbar * freqresp_mag(G_R, omega) / (kappa * p0)
        W2 = fit_weight(omega, env, order=order, relative_degree=0, margin=margin)
    ratio = float(np.min(freqresp_mag(W2, omega) / env))
    return FranchekWeights(W1=W1, W2=as_tf(W2), omega=omega, envelope=env,
                           bound_ratio=ratio, kappa=float(kappa), delta=float(delta),
                           hbar=float(hbar))
