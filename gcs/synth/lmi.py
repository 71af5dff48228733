"""Mixed H2/H∞ output-feedback synthesis with pole-region constraints (LMIs).

Scherer, Gahinet & Chilali, "Multiobjective output-feedback control via LMI
optimization", IEEE TAC 42(7), 1997: with the change of variables

    Â = N Ak Mᵀ + N Bk Cy X + Y Bu Ck Mᵀ + Y (A + Bu Dk Cy) X,
    B̂ = N Bk + Y Bu Dk,   Ĉ = Ck Mᵀ + Dk Cy X,   D̂ = Dk,   M Nᵀ = I − X Y,

the closed-loop conditions (H∞ ≤ γ, H2² ≤ ν, poles in a Chilali–Gahinet region) with
one shared Lyapunov matrix become LMIs in (X, Y, Â, B̂, Ĉ, D̂). Solved by cvxpy with
Clarabel (SCS gives wrong answers on these problems and is never used).

Practice from the reference notes: strict inequalities get a margin ε; X and Y are
bounded; the H2 bound is minimised, then the problem is re-solved just above that
bound maximising a strictness slack (a well-conditioned, not a boundary, solution);
the controller is reconstructed and VERIFIED on the closed loop — poles in the region,
H∞ norm by ab13dd, H2 norm from the Gramian — because solver status is no proof.
"""

import time
from dataclasses import dataclass, field

import numpy as np
import control as ct

from ._lti import h2_norm, hinf_norm
from .errors import SynthesisError
from .plant import MixedPlant, mixed_plant
from .regions import PoleRegion

__all__ = ["MixedResult", "mixed_h2hinf", "mixed_synthesis", "lmi_gamma_min",
           "closed_loop_matrices"]

_SOLVER = "CLARABEL"


@dataclass(frozen=True)
class MixedResult:
    """A mixed H2/H∞ design and its verification.

    Attributes
    ----------
    controller : control.StateSpace
        K with u = K e.
    gamma : float
        Required H∞ bound.
    h2_bound : float
        √ν from the LMI (an upper bound on the H2 norm).
    hinf_norm, h2_norm : float
        Verified closed-loop norms (H∞ channel w∞ → z∞; H2 channel w2 → z2).
    poles : ndarray
        Poles of the weighted closed loop (plant, weights, controller).
    region : PoleRegion
    solve_time : float
        Wall time of the SDPs (s).
    status : list of str
        Solver status of each SDP.
    """

    controller: ct.StateSpace
    gamma: float
    h2_bound: float
    hinf_norm: float
    h2_norm: float
    poles: np.ndarray
    region: PoleRegion
    solve_time: float
    status: list = field(default_factory=list)
    mplant: MixedPlant = None


def closed_loop_matrices(mp, K):
    """Closed-loop (A, B∞, C∞, D∞, B2, C2, D2) of a MixedPlant with u = K y (Dyu = 0)."""
    K = ct.ss(K)
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    nk = Ak.shape[0]
    n = mp.A.shape[0]
    A = np.block([[mp.A + mp.Bu @ Dk @ mp.Cy, mp.Bu @ Ck], [Bk @ mp.Cy, Ak]]) if nk else \
        mp.A + mp.Bu @ Dk @ mp.Cy
    Bi = np.vstack([mp.Bi + mp.Bu @ Dk @ mp.Dyi, Bk @ mp.Dyi])
    Ci = np.hstack([mp.Ci + mp.Diu @ Dk @ mp.Cy, mp.Diu @ Ck])
    Di = mp.Dii + mp.Diu @ Dk @ mp.Dyi
    B2 = np.vstack([mp.B2w + mp.Bu @ Dk @ mp.Dy2, Bk @ mp.Dy2])
    C2 = np.hstack([mp.C2 + mp.D2u @ Dk @ mp.Cy, mp.D2u @ Ck])
    D2 = mp.D2w + mp.D2u @ Dk @ mp.Dy2
    if not nk:
        Bi, Ci, B2, C2 = Bi[:n], Ci[:, :n], B2[:n], C2[:, :n]
    return A, Bi, Ci, Di, B2, C2, D2


def _problem(mp, region, gamma, nu, use_h2, use_hinf, eps, bound, strictly_proper,
             objective):
    import cvxpy as cp
    n = mp.A.shape[0]
    ny, nu_ = mp.Cy.shape[0], mp.Bu.shape[1]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, n), symmetric=True)
    Ah = cp.Variable((n, n))
    Bh = cp.Variable((n, ny))
    Ch = cp.Variable((nu_, n))
    Dh = np.zeros((nu_, ny)) if strictly_proper else cp.Variable((nu_, ny))
    t = cp.Variable()               # strictness slack (maximised in the centring solve)
    I = np.eye(n)
    A, Bu, Cy = mp.A, mp.Bu, mp.Cy
    AA = cp.bmat([[A @ X + Bu @ Ch, A + Bu @ Dh @ Cy], [Ah, Y @ A + Bh @ Cy]])
    PP = cp.bmat([[X, I], [I, Y]])
    sym = lambda M: (M + M.T) / 2   # the blocks are symmetric by construction
    cons = [sym(PP) >> (eps + t) * np.eye(2 * n), X << bound * I, Y << bound * I, t >= 0, t <= 1]
    gam = cp.Variable() if gamma is None else gamma
    if use_hinf:
        nwi, nzi = mp.Bi.shape[1], mp.Ci.shape[0]
        BB = cp.vstack([mp.Bi + Bu @ Dh @ mp.Dyi, Y @ mp.Bi + Bh @ mp.Dyi])
        CC = cp.hstack([mp.Ci @ X + mp.Diu @ Ch, mp.Ci + mp.Diu @ Dh @ Cy])
        DD = mp.Dii + mp.Diu @ Dh @ mp.Dyi
        H = cp.bmat([[AA + AA.T, BB, CC.T],
                     [BB.T, -gam * np.eye(nwi), DD.T],
                     [CC, DD, -gam * np.eye(nzi)]])
        cons.append(sym(H) << -(eps + t) * np.eye(2 * n + nwi + nzi))
    nuv = None
    if use_h2:
        nw2, nz2 = mp.B2w.shape[1], mp.C2.shape[0]
        if np.any(mp.D2w != 0) or (not strictly_proper and np.any(mp.D2u != 0) and np.any(mp.Dy2 != 0)):
            raise SynthesisError("the H2 channel has a direct feedthrough; its H2 norm would be "
                                 "infinite (make it strictly proper)")
        B2 = cp.vstack([mp.B2w + Bu @ Dh @ mp.Dy2, Y @ mp.B2w + Bh @ mp.Dy2])
        C2 = cp.hstack([mp.C2 @ X + mp.D2u @ Ch, mp.C2 + mp.D2u @ Dh @ Cy])
        Q = cp.Variable((nz2, nz2), symmetric=True)
        nuv = cp.Variable() if nu is None else nu
        cons += [sym(cp.bmat([[AA + AA.T, B2], [B2.T, -np.eye(nw2)]])) << -(eps + t) * np.eye(2 * n + nw2),
                 sym(cp.bmat([[PP, C2.T], [C2, Q]])) >> (eps + t) * np.eye(2 * n + nz2),
                 cp.trace(Q) <= nuv]
    for part in region.parts:
        F = part.lmi(PP, AA, cp)
        cons.append(sym(F) << -(eps + t) * np.eye(F.shape[0]))
    if objective == "nu":
        obj = cp.Minimize(nuv)
        cons.append(t == 0)
    elif objective == "gamma":
        obj = cp.Minimize(gam)
        cons.append(t == 0)
    else:
        obj = cp.Maximize(t)
    prob = cp.Problem(obj, cons)
    return prob, dict(X=X, Y=Y, Ah=Ah, Bh=Bh, Ch=Ch, Dh=Dh, nu=nuv, gamma=gam, t=t)


# Clarabel can stop with NumericalError a hair short of its tight default tolerances on
# these badly scaled problems (seen with near-integrator plants); the retry accepts such a
# near-optimal point as "optimal_inaccurate" — every design is verified on the closed loop.
_RELAXED = dict(reduced_tol_gap_rel=1e-3, reduced_tol_gap_abs=1e-3, reduced_tol_feas=1e-6)


def _solve(prob):
    import cvxpy as cp
    try:
        prob.solve(solver=_SOLVER)
    except cp.error.SolverError as exc:
        try:
            prob.solve(solver=_SOLVER, **_RELAXED)
        except cp.error.SolverError:
            return f"solver error: {exc}"
    return prob.status


def _value(v):
    return np.asarray(v.value if hasattr(v, "value") else v, dtype=float)


def _reconstruct(mp, var):
    X, Y = _value(var["X"]), _value(var["Y"])
    Ah, Bh, Ch, Dk = (_value(var[k]) for k in ("Ah", "Bh", "Ch", "Dh"))
    A, Bu, Cy = mp.A, mp.Bu, mp.Cy
    # M Nᵀ = I − X Y split by SVD so that M and N are equally well conditioned
    U, s, Vt = np.linalg.svd(np.eye(A.shape[0]) - X @ Y)
    if s.min() < 1e-12 * s.max():
        raise SynthesisError("controller reconstruction failed: I - XY is singular "
                             "(the LMI solution is on the boundary; loosen gamma or the region)")
    M = U * np.sqrt(s)
    N = Vt.T * np.sqrt(s)
    Mt_inv = np.linalg.inv(M.T)
    N_inv = np.linalg.inv(N)
    Ck = (Ch - Dk @ Cy @ X) @ Mt_inv
    Bk = N_inv @ (Bh - Y @ Bu @ Dk)
    Ak = N_inv @ (Ah - N @ Bk @ Cy @ X - Y @ Bu @ Ck @ M.T - Y @ (A + Bu @ Dk @ Cy) @ X) @ Mt_inv
    return ct.ss(Ak, Bk, Ck, Dk)


def _check_fixed_modes(mp, region):
    """Weight poles are uncontrollable closed-loop modes: they must lie in the region."""
    hin = mp.hinf
    for key in ("W1", "W2", "W3"):
        W = hin.weights.get(key)
        if W is None or W.nstates == 0:
            continue
        poles = ct.poles(W)
        bad = poles[~region.contains(poles)]
        if bad.size:
            raise SynthesisError(
                f"weight {key} has poles {', '.join(f'{p:.4g}' for p in bad)} outside the region "
                f"{region.describe()}; weight poles are fixed closed-loop modes, so the region "
                "cannot be reached (move the weight poles or enlarge the region)")


def _balanced(mp):
    """Mixed plant in balanced coordinates (with its transformation).

    The weighted plant mixes modes from −0.003 to −50 rad/s with very different
    input/output scales; Clarabel returned "inaccurate" or "infeasible" on the raw
    realisation. A square-root balancing of (A, all inputs, all outputs) is a state
    similarity, so the LMIs and the controller are unchanged in meaning.
    """
    import dataclasses
    from scipy.linalg import cholesky, svd, solve_continuous_lyapunov
    B = np.hstack([mp.Bi, mp.B2w, mp.Bu])
    C = np.vstack([mp.Ci, mp.C2, mp.Cy])
    n = mp.A.shape[0]
    try:
        Wc = solve_continuous_lyapunov(mp.A, -B @ B.T)
        Wo = solve_continuous_lyapunov(mp.A.T, -C.T @ C)
        Lc = cholesky(Wc + 1e-12 * np.trace(Wc) / n * np.eye(n), lower=True)
        Lo = cholesky(Wo + 1e-12 * np.trace(Wo) / n * np.eye(n), lower=True)
        U, s, Vt = svd(Lo.T @ Lc)
        T = Lc @ Vt.T / np.sqrt(s)         # x = T x̃
        Ti = (U / np.sqrt(s)).T @ Lo.T
    except (np.linalg.LinAlgError, ValueError):
        return mp
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > 1e10:
        return mp
    return dataclasses.replace(mp, A=Ti @ mp.A @ T, Bi=Ti @ mp.Bi, B2w=Ti @ mp.B2w,
                               Bu=Ti @ mp.Bu, Ci=mp.Ci @ T, C2=mp.C2 @ T, Cy=mp.Cy @ T)


def lmi_gamma_min(mp, region, eps=1e-7, bound=1e5, strictly_proper=False):
    """Smallest H∞ bound the LMIs reach with the pole region (one SDP; no H2 term).

    Returns
    -------
    float
        inf if even the region alone is infeasible.
    """
    prob, var = _problem(_balanced(mp), region, None, None, False, True, eps, bound,
                         strictly_proper, "gamma")
    status = _solve(prob)
    if status not in ("optimal", "optimal_inaccurate"):
        return np.inf
    return float(_value(var["gamma"]))


def _diagnose(mp, region, gamma, eps, bound, strictly_proper):
    """Name the constraint that makes the LMIs infeasible."""
    prob, _ = _problem(mp, region, None, None, False, False, eps, bound, strictly_proper, "slack")
    if _solve(prob) not in ("optimal", "optimal_inaccurate"):
        return (f"the pole region {region.describe()} cannot be reached by any controller "
                "(with a common Lyapunov matrix); enlarge it")
    gmin = lmi_gamma_min(mp, region, eps, bound, strictly_proper)
    if not np.isfinite(gmin) or gamma < gmin * (1 + 1e-4):
        return (f"gamma = {gamma:.6g} cannot be met with the region {region.describe()}: "
                f"the smallest H-infinity bound the LMIs reach there is {gmin:.6g}")
    return ("the H2 and H-infinity constraints together are infeasible "
            f"(gamma = {gamma:.6g}, LMI minimum {gmin:.6g}); raise gamma")


def mixed_h2hinf(mp, gamma, region=None, eps=1e-7, bound=1e5, backoff=0.02,
                 strictly_proper=False, tol=1e-3):
    """Minimise the H2 bound of ``mp`` subject to H∞ ≤ γ and poles in ``region``.

    Parameters
    ----------
    mp : MixedPlant
    gamma : float
        H∞ bound on the w∞ → z∞ channel.
    region : PoleRegion, optional
        Pole region for the whole weighted closed loop (default: stability only).
    eps : float
        Margin turning strict LMIs into non-strict ones.
    bound : float
        X, Y ⪯ bound·I.
    backoff : float
        Relative increase of the optimal H2 bound allowed in the centring solve.
    strictly_proper : bool
        Force Dk = 0.
    tol : float
        Relative tolerance of the verification (H∞ ≤ γ(1 + tol), poles in region).

    Returns
    -------
    MixedResult

    Raises
    ------
    SynthesisError
        Infeasible LMIs (with the reason), or a controller that fails verification.
    """
    if not np.isfinite(gamma) or gamma <= 0:
        raise SynthesisError(f"gamma must be positive and finite, got {gamma}")
    region = region or PoleRegion(())
    if np.any(np.abs(mp.Dyu) > 0):
        raise SynthesisError("the LMI method needs a strictly proper plant (D22 = 0)")
    _check_fixed_modes(mp, region)
    mp_orig, mp = mp, _balanced(mp)
    start = time.perf_counter()
    statuses = []
    prob, var = _problem(mp, region, gamma, None, True, True, eps, bound, strictly_proper, "nu")
    status = _solve(prob)
    statuses.append(status)
    if status not in ("optimal", "optimal_inaccurate"):
        raise SynthesisError("mixed H2/H-infinity LMIs are infeasible: " +
                             _diagnose(mp, region, gamma, eps, bound, strictly_proper))
    nu_opt = float(_value(var["nu"]))
    # centring: stay within (1 + backoff) of the optimum, maximise strictness
    prob2, var2 = _problem(mp, region, gamma, nu_opt * (1 + backoff) + eps, True, True, eps,
                           bound, strictly_proper, "slack")
    status2 = _solve(prob2)
    statuses.append(status2)
    if status2 in ("optimal", "optimal_inaccurate"):
        var, nu_used = var2, nu_opt * (1 + backoff) + eps
    else:
        nu_used = nu_opt
    solve_time = time.perf_counter() - start
    K = _reconstruct(mp, var)
    mp = mp_orig                     # verify on the plant as given
    A, Bi, Ci, Di, B2, C2, D2 = closed_loop_matrices(mp, K)
    poles = np.linalg.eigvals(A)
    if not np.all(poles.real < 0):
        raise SynthesisError("verification failed: the reconstructed controller does not "
                             f"stabilise the loop (max Re = {poles.real.max():.4g})")
    inside = region.contains(poles, tol=tol * max(1.0, np.abs(poles).max()))
    if not np.all(inside):
        raise SynthesisError("verification failed: closed-loop poles "
                             f"{', '.join(f'{p:.4g}' for p in poles[~inside])} are outside "
                             f"{region.describe()}")
    hn = hinf_norm(ct.ss(A, Bi, Ci, Di))
    h2 = h2_norm(ct.ss(A, B2, C2, D2))
    if hn > gamma * (1 + tol):
        raise SynthesisError(f"verification failed: closed-loop H-infinity norm {hn:.6g} "
                             f"exceeds gamma = {gamma:.6g}")
    if h2 > np.sqrt(nu_used) * (1 + tol):
        raise SynthesisError(f"verification failed: closed-loop H2 norm {h2:.6g} exceeds "
                             f"the LMI bound {np.sqrt(nu_used):.6g}")
    return MixedResult(controller=K, gamma=float(gamma), h2_bound=float(np.sqrt(nu_used)),
                       hinf_norm=hn, h2_norm=h2, poles=poles, region=region,
                       solve_time=solve_time, status=statuses, mplant=mp)


def mixed_synthesis(plant, gamma, W1=None, W2=None, W3=1e-2, rho=0.0, region=None,
                    h2_disturbance=1.0, h2_noise=0.0, **options):
    """Build the mixed plant (see `gcs.synth.plant.mixed_plant`) and call `mixed_h2hinf`."""
    mp = mixed_plant(plant, W1, W2, W3, rho, h2_disturbance=h2_disturbance, h2_noise=h2_noise)
    return mixed_h2hinf(mp, gamma, region, **options)
