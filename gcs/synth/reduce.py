"""Controller order reduction: balanced truncation with DC matching, unstable part kept.

`control.balred` (slycot ab09nd for ``matchdc``) splits off the unstable modes, reduces
the stable part by singular perturbation (so the DC gain is preserved, which keeps
integral-like action) and adds the unstable part back unchanged.
"""

from dataclasses import dataclass

import numpy as np
import control as ct

from ._lti import hinf_norm
from .errors import SynthesisError

__all__ = ["ReductionResult", "reduce_controller", "hankel_order"]


@dataclass(frozen=True)
class ReductionResult:
    """Reduced controller and the size of what was removed.

    Attributes
    ----------
    controller : control.StateSpace
    order : int
    hankel : ndarray
        Hankel singular values of the stable part (descending).
    error_bound : float
        2 Σ (discarded Hankel values): the a-priori H∞ error bound.
    error : float
        Measured ‖K − Kr‖∞ (inf if K − Kr is unstable, e.g. unstable parts differ).
    """

    controller: ct.StateSpace
    order: int
    hankel: np.ndarray
    error_bound: float
    error: float


def _split(K):
    poles = ct.poles(K)
    return int(np.sum(poles.real >= 0))


def hankel_order(K, rel_tol=1e-3):
    """Smallest order keeping every Hankel value ≥ rel_tol × the largest (plus unstable modes)."""
    K = ct.ss(K)
    n_unst = _split(K)
    if n_unst == K.nstates:
        return K.nstates
    hsv = _hankel_stable(K)
    keep = int(np.sum(hsv >= rel_tol * hsv[0])) if hsv.size else 0
    return n_unst + keep


def _hankel_stable(K):
    K = ct.ss(K)
    poles = np.linalg.eigvals(K.A)
    if np.all(poles.real < 0):
        return np.sort(np.asarray(ct.hsvd(K)))[::-1]
    # stable part by a Schur split (what ab09nd does internally)
    from scipy.linalg import schur
    T, Z, sdim = schur(K.A, sort="lhp")
    n = sdim
    if n == 0:
        return np.array([])
    from scipy.linalg import solve_sylvester
    A11, A12, A22 = T[:n, :n], T[:n, n:], T[n:, n:]
    X = solve_sylvester(A11, -A22, -A12)        # decouple: A11 X − X A22 = −A12
    Bz, Cz = Z.T @ K.B, K.C @ Z
    Bs = Bz[:n] - X @ Bz[n:]
    Cs = Cz[:, :n]
    return np.sort(np.asarray(ct.hsvd(ct.ss(A11, Bs, Cs, 0 * K.D))))[::-1]


def reduce_controller(K, order=None, rel_tol=1e-3, method="matchdc", max_pole=None):
    """Reduce a controller by balanced truncation / singular perturbation.

    Parameters
    ----------
    K : LTI
        Continuous controller.
    order : int, optional
        Target order (default: `hankel_order` with ``rel_tol``).
    rel_tol : float
        Relative Hankel-value threshold when ``order`` is not given.
    method : {"matchdc", "truncate"}
    max_pole : float, optional
        Largest acceptable |pole| (rad/s) of the reduced controller. Singular
        perturbation can create a fast pole; if it does, the order is raised until the
        reduced controller respects the limit (or the full controller is returned).

    Returns
    -------
    ReductionResult
    """
    K = ct.ss(K)
    if ct.isdtime(K, strict=True):
        raise SynthesisError("reduce the continuous controller, then discretise it")
    n_unst = _split(K)
    if order is None:
        order = hankel_order(K, rel_tol)
    if order < n_unst:
        raise SynthesisError(f"cannot reduce to order {order}: the controller has {n_unst} "
                             "unstable (or integrating) modes, which are kept")
    hsv = _hankel_stable(K)
    while True:
        if order >= K.nstates:
            return ReductionResult(K, K.nstates, hsv, 0.0, 0.0)
        try:
            Kr = ct.balred(K, order, method=method)
        except Exception as exc:
            raise SynthesisError(f"balanced reduction to order {order} failed: "
                                 f"{str(exc).strip()}") from None
        poles = ct.poles(Kr)
        if max_pole is None or not poles.size or np.abs(poles).max() <= max_pole:
            break
        order += 1
    kept = order - n_unst
    bound = 2.0 * float(np.sum(hsv[kept:])) if hsv.size else 0.0
    err = hinf_norm(ct.ss(K) - ct.ss(Kr)) if n_unst == 0 else np.nan
    return ReductionResult(controller=ct.ss(Kr), order=int(order), hankel=hsv,
                           error_bound=bound, error=float(err))
