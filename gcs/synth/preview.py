"""Discrete LQR with preview (seed paper Section VI).

Plant x(k+1) = A x + B u, y = C x; the next Np reference samples sit in a shift register
x_d = [y_d(k), …, y_d(k+Np−1)] with A_d the upper shift (nilpotent: its eigenvalues
are 0, so the augmented DARE is well posed), C_d = e₁ᵀ. Cost Σ eᵀQe + uᵀRu with
e = C x − C_d x_d. The DARE on the augmented system splits:

    K1 = (BᵀS11B + R)⁻¹ BᵀS11A          (plain LQR gain, S11 the plant DARE)
    S12 = Φcᵀ S12 A_d − CᵀQ C_d,  Φc = A − B K1
        ⇒ column i of S12 is  −(Φcᵀ)^(i−1) CᵀQ   (eq. 37; the sign comes from e = Cx − C_d x_d)
    K2 = (BᵀS11B + R)⁻¹ Bᵀ S12 A_d       ⇒ column i is (BᵀS11B+R)⁻¹ Bᵀ S12_(i−1), column 1 = 0

and u(k) = −K1 x(k) − K2 x_d(k). The recursion costs O(Np n²) instead of a DARE of
order n + Np.
"""

from dataclasses import dataclass

import numpy as np
import control as ct
from scipy.linalg import solve_discrete_are

from .errors import SynthesisError

__all__ = ["PreviewGains", "preview_gains", "preview_gains_dare", "augmented_preview_system",
           "truncate_preview"]


@dataclass(frozen=True)
class PreviewGains:
    """Preview LQR gains.

    Attributes
    ----------
    K1 : ndarray (m, n)
        State-feedback gain.
    K2 : ndarray (m, Np)
        Preview gains on y_d(k), …, y_d(k+Np−1).
    S11 : ndarray
        Plant DARE solution.
    closed_loop_poles : ndarray
        Eigenvalues of Φc = A − B K1.
    horizon : int
        Preview length kept (see `truncate_preview`).
    """

    K1: np.ndarray
    K2: np.ndarray
    S11: np.ndarray
    closed_loop_poles: np.ndarray
    horizon: int


def _matrices(sys):
    if not ct.isdtime(sys, strict=True):
        raise SynthesisError("preview design needs a discrete-time plant (discretise by ZOH first)")
    sys = ct.ss(sys)
    if sys.noutputs != 1:
        raise SynthesisError(f"preview design tracks one output; the plant has {sys.noutputs}")
    if np.any(sys.D != 0):
        raise SynthesisError("preview design assumes D = 0 (a strictly proper plant)")
    return sys.A, sys.B, sys.C


def preview_gains(sys, Np, Q, R, tol=None):
    """Preview gains by the recursion (eq. 37).

    Parameters
    ----------
    sys : StateSpace or TransferFunction, discrete
    Np : int
        Preview length (samples).
    Q, R : float or array
        Tracking-error and control weights (Q > 0, R > 0).
    tol : float, optional
        Truncate the horizon where |K2| falls below ``tol`` × its peak for good.

    Returns
    -------
    PreviewGains
    """
    A, B, C = _matrices(sys)
    if int(Np) != Np or Np < 1:
        raise SynthesisError(f"Np must be a positive integer, got {Np}")
    Np = int(Np)
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    if np.any(np.linalg.eigvalsh((Q + Q.T) / 2) <= 0) or np.any(np.linalg.eigvalsh((R + R.T) / 2) <= 0):
        raise SynthesisError("Q and R must be positive definite")
    try:
        S11 = solve_discrete_are(A, B, C.T @ Q @ C, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SynthesisError(f"plant DARE has no stabilising solution ({exc}); "
                             "is (A, B) stabilisable and (C, A) detectable?") from None
    G = B.T @ S11 @ B + R
    K1 = np.linalg.solve(G, B.T @ S11 @ A)
    Phi = A - B @ K1
    n, m = A.shape[0], B.shape[1]
    K2 = np.zeros((m, Np))
    col = -C.T @ Q                       # S12_1
    GinvBt = np.linalg.solve(G, B.T)
    for i in range(1, Np):
        K2[:, i] = (GinvBt @ col).ravel()
        col = Phi.T @ col                # S12_(i+1) = Φcᵀ S12_i
    horizon = truncate_preview(K2, tol) if tol else Np
    return PreviewGains(K1=K1, K2=K2[:, :horizon], S11=S11,
                        closed_loop_poles=np.linalg.eigvals(Phi), horizon=horizon)


def truncate_preview(K2, tol):
    """Number of preview samples to keep: up to the last |K2| ≥ tol × peak."""
    mag = np.max(np.abs(np.atleast_2d(K2)), axis=0)
    peak = mag.max()
    if peak == 0:
        return 1
    keep = np.nonzero(mag >= tol * peak)[0]
    return int(keep[-1] + 1)


def augmented_preview_system(sys, Np):
    """(A_a, B_a, C_a) of the plant plus the Np-sample shift register."""
    A, B, C = _matrices(sys)
    n, m = A.shape[0], B.shape[1]
    Ad = np.eye(Np, k=1)                 # upper shift: nilpotent
    Cd = np.eye(1, Np)
    Aa = np.block([[A, np.zeros((n, Np))], [np.zeros((Np, n)), Ad]])
    Ba = np.vstack([B, np.zeros((Np, m))])
    Ca = np.hstack([C, -Cd])
    return Aa, Ba, Ca


def preview_gains_dare(sys, Np, Q, R):
    """Brute-force reference: the DARE of the (n + Np)-state augmented system.

    Returns
    -------
    K1, K2 : ndarray
    """
    Aa, Ba, Ca = augmented_preview_system(sys, Np)
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    S = solve_discrete_are(Aa, Ba, Ca.T @ Q @ Ca, R)
    K = np.linalg.solve(Ba.T @ S @ Ba + R, Ba.T @ S @ Aa)
    n = Aa.shape[0] - Np
    return K[:, :n], K[:, n:]
