"""H∞ mixed-sensitivity synthesis by the Glover–Doyle Riccati formulas (slycot sb10ad).

python-control's `hinfsyn` iterates to the optimal γ and can leave a controller pole
near −4e7 that later reduction destroys. Here γ_opt is found first (sb10ad job=1,
bisection), then the controller is computed at a suboptimal γ = factor·γ_opt
(job=4: "suboptimal controller only"), whose central controller has no spurious fast
pole.
"""

from dataclasses import dataclass, field

import numpy as np
import control as ct

from ._lti import hinf_norm, lft_lower, loop_functions
from .errors import SynthesisError
from .plant import GeneralizedPlant, tracking_plant

__all__ = ["HinfResult", "hinf_gamma_opt", "hinf_controller", "hinf_mixsyn",
           "closed_loop_norms"]

_SB10AD_INFO = {
    1: "the control channel (A − jωI, B2; C1, D12) loses column rank on the imaginary axis "
       "(a plant or weight pole/zero on jω, or z does not see u)",
    2: "the measurement channel (A − jωI, B1; C2, D21) loses row rank on the imaginary axis",
    3: "D12 is not of full column rank (weight the control: give W3 a feedthrough)",
    4: "D21 is not of full row rank (the measurement must see the exogenous input directly)",
    5: "an SVD did not converge",
    6: "the controller is not admissible: gamma is too small",
    7: "the X-Riccati equation could not be solved (gamma too small or ill-conditioned)",
    8: "the Y-Riccati equation could not be solved (gamma too small or ill-conditioned)",
    9: "the closed loop is ill-posed (Im2 + Tu D11HAT Ty D22 singular)",
    10: "numerical problems estimating condition numbers",
    11: "a linear system could not be solved",
    12: "the closed loop is unstable for the bisection's starting gamma",
}


@dataclass(frozen=True)
class HinfResult:
    """An H∞ design.

    Attributes
    ----------
    controller : control.StateSpace
        K with u = K e (e = r − y).
    gamma : float
        γ the controller was computed for.
    gamma_opt : float
        Optimal γ estimate (bisection).
    closed_loop : control.StateSpace
        w → z of the generalised plant closed by K.
    hinf_norm : float
        ‖closed_loop‖∞ (ab13dd), ≤ gamma for a valid design.
    channel_norms : dict
        ‖·‖∞ of each regulated output from the reference (``"W1S"``, ...).
    gplant : GeneralizedPlant
    """

    controller: ct.StateSpace
    gamma: float
    gamma_opt: float
    closed_loop: ct.StateSpace
    hinf_norm: float
    channel_norms: dict = field(default_factory=dict)
    gplant: GeneralizedPlant = None


def _regularised(gp, eps):
    """Generalised plant with ε·I added to B1 and C1 (extra w and z channels).

    Weight and plant states that no exogenous input excites make the Riccati solutions
    only semidefinite; sb10ad then refuses γ far above γ_opt (on the paper's P0 with an
    input disturbance it rejected every γ below 67 while γ_opt ≈ 0.83). An ε of 1e-7
    makes them definite and moves γ by far less than the bisection tolerance; all
    verification is done on the original plant.
    """
    P = gp.P
    n, nw, nz = P.nstates, gp.nw, gp.nz
    if eps == 0 or n == 0:
        return P.A, P.B, P.C, P.D, nw + gp.ncon, nz + gp.nmeas
    B = np.hstack([P.B[:, :nw], eps * np.eye(n), P.B[:, nw:]])
    C = np.vstack([P.C[:nz], eps * np.eye(n), P.C[nz:]])
    D = np.zeros((C.shape[0], B.shape[1]))
    D[:nz, :nw] = P.D[:nz, :nw]
    D[:nz, nw + n:] = P.D[:nz, nw:]
    D[nz + n:, :nw] = P.D[nz:, :nw]
    D[nz + n:, nw + n:] = P.D[nz:, nw:]
    return P.A, B, C, D, B.shape[1], C.shape[0]


def _sb10ad(gp, gamma, job, eps=1e-7):
    from slycot import sb10ad
    from slycot.exceptions import SlycotArithmeticError, SlycotParameterError
    A, B, C, D, m, p = _regularised(gp, eps)
    try:
        return sb10ad(A.shape[0], m, p, gp.ncon, gp.nmeas, gamma, A, B, C, D, job=job)
    except SlycotArithmeticError as exc:
        info = getattr(exc, "info", None)
        raise SynthesisError(f"H-infinity synthesis at gamma = {gamma:.6g} failed: "
                             f"{_SB10AD_INFO.get(info, str(exc).strip())}") from None
    except SlycotParameterError as exc:
        raise SynthesisError(f"H-infinity synthesis: bad problem dimensions ({exc})") from None


def _admissible(gp, gamma):
    """True if sb10ad finds a stabilising controller with ‖F_l(P, K)‖∞ ≤ γ."""
    try:
        K = hinf_controller(gp, gamma)
    except SynthesisError:
        return False
    cl = lft_lower(gp.P, K, gp.nmeas, gp.ncon)
    return hinf_norm(cl) <= gamma * (1 + 1e-6)


def hinf_gamma_opt(gp, gamma_max=1e6, tol=1e-3):
    """Optimal γ of a generalised plant, by bisection on fixed-γ solves (sb10ad job=4).

    sb10ad's own bisection (job=1) stops where its Riccati tests first fail, which is
    not always the optimum, so every bisection step here is a job=4 solve whose closed
    loop on the unregularised plant is checked (stable, ‖·‖∞ ≤ γ).

    Parameters
    ----------
    gp : GeneralizedPlant
    gamma_max : float
        Upper end of the search; if it is not admissible the problem has no solution.
    tol : float
        Relative accuracy of γ.

    Returns
    -------
    float
    """
    if not _admissible(gp, gamma_max):
        # name the assumption that fails, if one does
        hinf_controller(gp, gamma_max)
        raise SynthesisError(f"no stabilising H-infinity controller with gamma <= {gamma_max:g}")
    # no controller beats the feedthrough w → z that K cannot touch, but that bound is
    # not tight; a tiny positive γ is a safe lower end on a log scale
    hi, lo = float(gamma_max), 1e-8
    # coarse decade search first, then bisection on log γ
    while hi / lo > 10.0:
        mid = np.sqrt(hi * lo)
        if _admissible(gp, mid):
            hi = mid
        else:
            lo = mid
    while hi / lo > 1.0 + tol:
        mid = np.sqrt(hi * lo)
        if _admissible(gp, mid):
            hi = mid
        else:
            lo = mid
    return float(hi)


def hinf_controller(gp, gamma):
    """Central H∞ controller at a fixed, suboptimal γ (sb10ad job=4).

    Raises
    ------
    SynthesisError
        If γ cannot be met (below γ_opt) or the problem violates an assumption.
    """
    if not np.isfinite(gamma) or gamma <= 0:
        raise SynthesisError(f"gamma must be positive and finite, got {gamma}")
    out = _sb10ad(gp, gamma, job=4)
    Ak, Bk, Ck, Dk = out[1:5]
    return ct.ss(Ak, Bk, Ck, Dk)


def closed_loop_norms(gp, K):
    """Closed loop w → z and the H∞ norm of each regulated output from r.

    Returns
    -------
    closed_loop : control.StateSpace
    total : float
        ‖closed_loop‖∞.
    channels : dict
        name → ‖z_i / r‖∞.
    """
    cl = lft_lower(gp.P, K, gp.nmeas, gp.ncon)
    total = hinf_norm(cl)
    channels = {}
    for i, name in enumerate(gp.z_names):
        channels[name] = hinf_norm(cl[i, 0])
    return cl, total, channels


def hinf_mixsyn(plant, W1=None, W2=None, W3=1e-3, rho=0.0, gamma=None, factor=1.1):
    """H∞ mixed-sensitivity design ‖[W1 S; W2 T; W3 KS] (; input disturbance)‖∞ ≤ γ.

    Parameters
    ----------
    plant : LTI
        SISO continuous plant.
    W1, W2, W3 : LTI or float, optional
        S, T and KS weights (W3's feedthrough makes D12 full rank; the default 1e-3
        is a small effort weight for that purpose).
    rho : float
        Input-disturbance gain (see `gcs.synth.plant`).
    gamma : float, optional
        Required γ; default ``factor`` × γ_opt. A γ below γ_opt raises.
    factor : float
        Suboptimality factor when ``gamma`` is not given (1.05–1.2 is safe).

    Returns
    -------
    HinfResult
    """
    gp = tracking_plant(plant, W1, W2, W3, rho)
    gopt = hinf_gamma_opt(gp)
    if gamma is None:
        if factor <= 1.0:
            raise SynthesisError(f"factor must be > 1 (suboptimal gamma), got {factor}")
        gamma = factor * gopt
    elif gamma < gopt * (1 + 1e-6):
        raise SynthesisError(f"gamma = {gamma:.6g} cannot be met: the optimal gamma for "
                             f"these weights is {gopt:.6g}")
    K = hinf_controller(gp, gamma)
    cl, total, channels = closed_loop_norms(gp, K)
    if not np.isfinite(total):
        raise SynthesisError("the H-infinity controller does not stabilise the generalised plant")
    if total > gamma * (1 + 1e-6):
        raise SynthesisError(f"verification failed: closed-loop H-infinity norm {total:.6g} "
                             f"exceeds gamma = {gamma:.6g}")
    return HinfResult(controller=K, gamma=float(gamma), gamma_opt=gopt, closed_loop=cl,
                      hinf_norm=total, channel_norms=channels, gplant=gp)
