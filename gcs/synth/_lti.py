"""Small LTI helpers shared by the synthesis modules (private).

Everything here takes and returns python-control objects or plain arrays.
"""

import numpy as np
import control as ct

from .errors import SynthesisError

__all__ = ["as_ss", "as_tf", "is_proper", "is_stable", "siso_check", "hinf_norm",
           "h2_norm", "lft_lower", "loop_functions", "frequency_grid", "freqresp_mag",
           "damping"]


def as_tf(sys, name="system"):
    """Return ``sys`` as a continuous or discrete `control.TransferFunction`."""
    if isinstance(sys, ct.TransferFunction):
        return sys
    if isinstance(sys, ct.StateSpace):
        return ct.ss2tf(sys)
    if np.isscalar(sys):
        return ct.tf([float(sys)], [1.0])
    raise SynthesisError(f"{name}: expected a python-control LTI object, got {type(sys).__name__}")


def as_ss(sys, name="system"):
    """Return ``sys`` as a `control.StateSpace` (minimal realisation of a SISO tf)."""
    if isinstance(sys, ct.StateSpace):
        return sys
    tf = as_tf(sys, name)
    if not is_proper(tf):
        raise SynthesisError(f"{name} is improper (numerator degree above denominator degree)")
    return ct.tf2ss(tf)


def is_proper(sys):
    """True if every channel of ``sys`` has numerator degree <= denominator degree."""
    if isinstance(sys, ct.StateSpace):
        return True
    tf = as_tf(sys)
    for i in range(tf.noutputs):
        for j in range(tf.ninputs):
            num = np.trim_zeros(np.atleast_1d(tf.num[i][j]), "f")
            den = np.trim_zeros(np.atleast_1d(tf.den[i][j]), "f")
            if len(num) > len(den):
                return False
    return True


def is_stable(sys, margin=0.0):
    """True if every pole satisfies Re(p) < -margin (continuous) or |p| < 1 (discrete)."""
    poles = ct.poles(sys)
    if poles.size == 0:
        return True
    if ct.isdtime(sys, strict=True):
        return bool(np.all(np.abs(poles) < 1.0))
    return bool(np.all(poles.real < -margin))


def siso_check(sys, name):
    """Raise `SynthesisError` unless ``sys`` is a single-input single-output LTI object."""
    if not isinstance(sys, (ct.TransferFunction, ct.StateSpace)):
        raise SynthesisError(f"{name}: expected a python-control LTI object, got {type(sys).__name__}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise SynthesisError(f"{name} must be SISO, got {sys.noutputs} outputs x {sys.ninputs} inputs")
    return sys


def frequency_grid(*systems, points=600, low=None, high=None):
    """A log-spaced grid covering every pole/zero of ``systems`` by two decades each side."""
    corners = []
    for sys in systems:
        if sys is None:
            continue
        for r in np.concatenate([np.atleast_1d(ct.poles(sys)), np.atleast_1d(ct.zeros(sys))]):
            if np.isfinite(r) and abs(r) > 0:
                corners.append(abs(r))
    lo = min(corners) / 100.0 if corners else 1e-3
    hi = max(corners) * 100.0 if corners else 1e3
    lo = low if low is not None else max(lo, 1e-6)
    hi = high if high is not None else hi
    return np.logspace(np.log10(lo), np.log10(hi), points)


def freqresp_mag(sys, omega):
    """|sys(jω)| on ``omega`` (rad/s) for a SISO system (z = e^{jω dt} if discrete)."""
    resp = ct.frequency_response(sys, omega)
    return np.abs(np.asarray(resp.complex).reshape(-1))


def hinf_norm(sys, tol=1e-8):
    """H∞ norm by slycot ab13dd (through `control.linfnorm`); inf if unstable."""
    if not is_stable(sys):
        return np.inf
    if np.size(ct.poles(sys)) == 0:
        return float(np.linalg.norm(np.atleast_2d(ct.ss(sys).D), 2))
    gpeak, _ = ct.linfnorm(ct.ss(sys), tol=tol)
    return float(gpeak)


def h2_norm(sys):
    """H2 norm from the controllability Gramian (inf if unstable or with feedthrough)."""
    sys = ct.ss(sys)
    if not is_stable(sys):
        return np.inf
    if ct.isdtime(sys, strict=True):
        wc = ct.dlyap(sys.A, sys.B @ sys.B.T)
        return float(np.sqrt(np.trace(sys.C @ wc @ sys.C.T + sys.D @ sys.D.T)))
    if np.any(np.abs(sys.D) > 0):
        return np.inf
    wc = ct.lyap(sys.A, sys.B @ sys.B.T)
    return float(np.sqrt(max(np.trace(sys.C @ wc @ sys.C.T), 0.0)))


def lft_lower(P, K, nmeas, ncon):
    """Lower LFT F_l(P, K) with u = K y (positive feedback, slycot/hinfsyn convention)."""
    P = ct.ss(P)
    K = ct.ss(K)
    n, m, p = P.nstates, P.ninputs, P.noutputs
    nw, nz = m - ncon, p - nmeas
    B1, B2 = P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz, :], P.C[nz:, :]
    D11, D12 = P.D[:nz, :nw], P.D[:nz, nw:]
    D21, D22 = P.D[nz:, :nw], P.D[nz:, nw:]
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    nk = Ak.shape[0]
    M = np.eye(ncon) - Dk @ D22
    if abs(np.linalg.det(M)) < 1e-12:
        raise SynthesisError("the interconnection is ill-posed (I - Dk D22 singular)")
    Mi = np.linalg.inv(M)
    # u = Mi (Ck xk + Dk C2 x + Dk D21 w); y = C2 x + D21 w + D22 u
    Cu = np.hstack([Mi @ Dk @ C2, Mi @ Ck])
    Du = Mi @ Dk @ D21
    Cy = np.hstack([C2, np.zeros((nmeas, nk))]) + D22 @ Cu
    Dy = D21 + D22 @ Du
    A = np.vstack([np.hstack([P.A, np.zeros((n, nk))]) + B2 @ Cu,
                   np.hstack([np.zeros((nk, n)), Ak]) + Bk @ Cy])
    B = np.vstack([B1 + B2 @ Du, Bk @ Dy])
    C = np.hstack([C1, np.zeros((nz, nk))]) + D12 @ Cu
    D = D11 + D12 @ Du
    return ct.ss(A, B, C, D, dt=P.dt)


def loop_functions(P, K):
    """Sensitivity functions of the negative-feedback loop e = r − y, u = K e, y = P u.

    Returns
    -------
    dict
        ``L`` = PK, ``S`` = 1/(1+L), ``T`` = L/(1+L), ``KS`` (r → u), ``PS`` (input
        disturbance → y), each a state-space object (non-minimal, exact).
    """
    P = ct.ss(P)
    K = ct.ss(K)
    L = ct.series(K, P)
    S = ct.feedback(ct.ss([], [], [], [[1.0]], dt=P.dt), L)
    T = ct.feedback(L, 1)
    KS = ct.feedback(K, P)
    PS = ct.feedback(P, K)
    return {"L": L, "S": S, "T": T, "KS": KS, "PS": PS}


def damping(poles, dt=None):
    """Damping ratio and natural frequency of continuous (or mapped discrete) poles."""
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if dt:
        p = np.log(p + 0j) / dt
    wn = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -p.real / wn, 1.0)
    return zeta, wn
